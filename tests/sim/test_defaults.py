"""The runtime's defaults come from one frozen configuration."""

from __future__ import annotations

import dataclasses
import inspect

import pytest

from app.robot import COMPLIANT_K_O, COMPLIANT_K_P, DEFAULT_K_O, DEFAULT_K_P, TIMESTEP, PandaSim
from app.robot.defaults import RUNTIME, RuntimeDefaults
from app.robot.kinesthetic import PHYSICS_DT
from app.teaching import config
from app.teaching.playback import Playback


def test_defaults_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        RUNTIME.physics_dt_s = 2e-3  # type: ignore[misc]
    assert RuntimeDefaults() == RUNTIME


def test_every_layer_reads_the_one_configuration():
    assert TIMESTEP == PHYSICS_DT == RUNTIME.physics_dt_s
    assert (DEFAULT_K_P, DEFAULT_K_O) == RUNTIME.goal_stiffness
    assert (config.GOAL_STIFFNESS.default, config.GOAL_ROTATIONAL_STIFFNESS.default) == RUNTIME.goal_stiffness
    assert (COMPLIANT_K_P, COMPLIANT_K_O) == RUNTIME.hand_guiding_stiffness
    params = inspect.signature(Playback).parameters
    assert params["control_dt"].default == RUNTIME.app_control_dt_s
    assert params["approach_stiffness"].default == RUNTIME.approach_stiffness


def test_the_simulation_starts_with_the_goal_stiffness():
    sim = PandaSim()
    assert sim.dt == RUNTIME.physics_dt_s
    assert sim.controller.K_p[0, 0] == RUNTIME.goal_stiffness[0]
    assert sim.controller.K_o[0, 0] == RUNTIME.goal_stiffness[1]
