"""The robot runtime's defaults, in one frozen configuration (:data:`RUNTIME`).

Every module of the runtime (the MuJoCo model, the impedance controller, the simulation, the
demonstration recorder, the skill runner, the experiments) and the teaching app's loop, playback
and the ranges of :mod:`app.teaching.config` read their default numbers here, so a number is changed in one
place. The library :mod:`sdsrm` keeps its own defaults (it does not import the app).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["RUNTIME", "RuntimeDefaults"]


@dataclass(frozen=True)
class RuntimeDefaults:
    """Default numbers of the robot runtime.

    Attributes
    ----------
    physics_dt_s : float
        MuJoCo's time step, also the controller's period and the rate of the demonstration
        references (s).
    goal_stiffness : (float, float)
        Translational (N/m) and rotational (Nm/rad) stiffness of the paper: at the goal of a
        learned skill, when the simulation holds the hand after a reset, and of the firm hand
        that records the simulated kinesthetic demonstrations.
    hand_guiding_stiffness : (float, float)
        Stiffness (N/m, Nm/rad) with which the hand follows the dragged gizmo while the user
        records a demonstration (soft, like a gravity-compensated robot moved by a hand).
    hand_guiding_time_constant_s : float
        Low-pass filter (s) between the dragged gizmo and the pose the hand is commanded to, so
        the hand moves smoothly however the browser's drag events arrive.
    hold_stiffness : (float, float)
        Stiffness (N/m, Nm/rad) with which the app holds the hand when no skill runs.
    approach_stiffness : (float, float)
        Stiffness (N/m, Nm/rad) of the playback's approach to a demonstration's start.
    app_control_dt_s : float
        Period (s of simulated time) at which the app's playback steps the skill.
    experiment_skill_rate_hz : float
        Rate (Hz) at which the paper's experiments (``sdsrm-sim stack``, ``drill``) step the skill.
    demo_rate_hz : float
        Rate (Hz) at which simulated kinesthetic demonstrations are recorded.
    loop_rate_hz : float
        Frames per second of the app's real-time loop (physics, then the listeners).
    unit_norm_tolerance : float
        How far from 1 the norm of a quaternion given to the runtime (a target, a goal, a scene
        pose) may be; it is renormalised. Values from a browser or a file are checked against
        the looser :data:`app.teaching.config.UNIT_QUATERNION_TOLERANCE` first.
    """

    physics_dt_s: float = 1e-3
    goal_stiffness: tuple[float, float] = (1000.0, 150.0)
    hand_guiding_stiffness: tuple[float, float] = (500.0, 40.0)
    hand_guiding_time_constant_s: float = 0.05
    hold_stiffness: tuple[float, float] = (1000.0, 100.0)
    approach_stiffness: tuple[float, float] = (1500.0, 100.0)
    app_control_dt_s: float = 0.01
    experiment_skill_rate_hz: float = 50.0
    demo_rate_hz: float = 50.0
    loop_rate_hz: float = 45.0
    unit_norm_tolerance: float = 1e-3


RUNTIME = RuntimeDefaults()
"""The defaults in use."""
