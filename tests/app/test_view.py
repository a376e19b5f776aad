"""The session's read-only view and its start choices, without a browser."""

import dataclasses

import numpy as np
import pytest
from test_session import make_session, record, wait_mode

from app.teaching.modes import FIRST_DEMO_START, HAND_START, StartChoice


def test_the_view_is_a_frozen_snapshot(tmp_path):
    s = make_session(tmp_path)
    v = s.view()
    assert v.mode == "idle" and v.demos == () and v.skill is None and v.goal is None
    assert v.start_options == (HAND_START, FIRST_DEMO_START) and v.start_choice == FIRST_DEMO_START
    with pytest.raises(dataclasses.FrozenInstanceError):
        v.mode = "playing"
    record(s)
    assert v.demos == () and len(s.view().demos) == 1  # the old view did not change
    v.handle_p[:] = 99.0
    assert not np.allclose(s.view().handle_p, 99.0)  # arrays are copies


def test_the_view_follows_training_and_playing(tmp_path):
    s = make_session(tmp_path)
    record(s)
    s.train()
    assert wait_mode(s, "playing")
    v = s.view()
    assert v.skill is not None and v.goal is not None and v.learned_goal is not None
    assert v.report and v.skill_record is not None and v.start_pose is not None
    assert v.train_params["n_components"] == s.train_params["n_components"]
    s.pause()
    assert s.view().paused and s.view().mode == "playing"


def test_a_start_is_a_demo_uid_not_its_name(tmp_path):
    s = make_session(tmp_path)
    record(s)
    record(s, delta=(0.0, 0.1, -0.05))
    first, second = s.demos
    choice = StartChoice("demo", second.uid)
    assert choice in s.start_options()
    s.rename_demo(second.uid, "start of first demo")  # a name that reads like another start
    np.testing.assert_allclose(s.start_pose(choice)[0], second.p[0])
    s.set_hidden(second.uid, True)
    assert choice not in s.start_options()
    assert s.play("start of nothing").text.startswith("Cannot start from")
