"""The one skill runner's stepping: its rate, its extrapolation, feedback on and off, the hold window."""

from __future__ import annotations

import numpy as np
import pytest

from app.robot.runner import SkillStepper
from sdsrm.manifolds import quat_exp, quat_multiply
from sdsrm.skill import DesiredPose

DT = 1e-3  # the physics step the loops tick at


class RecordingRep:
    """A reproduction that moves at a constant twist and remembers how it was stepped."""

    def __init__(self) -> None:
        self.calls: list[tuple[float, bool]] = []  # (dt, given a measured pose)
        self.current = self._pose(0)

    @staticmethod
    def _pose(n: int) -> DesiredPose:
        q = quat_exp(np.array([0.0, 0.0, 0.05 * n]))
        return DesiredPose(
            p=np.array([0.1 * n, 0.0, 0.5]),
            q=q,
            v=np.array([0.2, -0.1, 0.05]),
            w=np.array([0.3, -0.2, 0.4]),
            K_p=np.eye(3) * (100.0 + n),
            K_o=np.eye(3) * 10.0,
        )

    def step(self, dt=None, measured_p=None, measured_q=None) -> DesiredPose:
        self.calls.append((dt, measured_p is not None and measured_q is not None))
        self.current = self._pose(len(self.calls))
        return self.current


def run(stepper: SkillStepper, n_ticks: int) -> list[bool]:
    """Tick the stepper like the 1 kHz loops do; whether each tick stepped the skill."""
    p, q = np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
    t, stepped = 0.0, []
    for _ in range(n_ticks):
        stepped.append(stepper.tick(t, p, q).stepped)
        t += DT  # summed like the simulator's clock, not exact multiples
    return stepped


def test_steps_at_the_control_rate_with_the_control_period():
    rep = RecordingRep()
    stepper = SkillStepper(rep, 0.02, start_time=0.0, desired=rep.current)
    stepped = run(stepper, 1000)
    assert np.flatnonzero(stepped).tolist() == list(range(20, 1000, 20))
    assert all(dt == 0.02 for dt, _ in rep.calls)


def test_first_step_due_at_once_needs_no_desired_pose():
    rep = RecordingRep()
    stepper = SkillStepper(rep, 0.01, start_time=0.0, first_step_at=0.0)
    assert np.flatnonzero(run(stepper, 35)).tolist() == [0, 10, 20, 30]
    with pytest.raises(ValueError, match="needs the desired pose"):
        SkillStepper(rep, 0.01, start_time=0.0)


def test_falling_behind_steps_once_and_restarts_the_clock():
    rep = RecordingRep()
    stepper = SkillStepper(rep, 0.01, start_time=0.0, desired=rep.current)
    assert stepper.tick(0.055).stepped
    assert len(rep.calls) == 1
    assert not stepper.tick(0.064).stepped
    assert stepper.tick(0.065).stepped


@pytest.mark.parametrize("h", [0.0, 1e-3, 7e-3, 0.019])
def test_extrapolation_is_the_closed_form(h):
    rep = RecordingRep()
    stepper = SkillStepper(rep, 0.02, start_time=0.0, first_step_at=0.0)
    d = stepper.tick(0.0).desired
    cmd = stepper.tick(h)
    assert not cmd.stepped or h == 0.0
    np.testing.assert_allclose(cmd.p, d.p + h * d.v, rtol=0, atol=1e-15)
    np.testing.assert_allclose(cmd.q, quat_multiply(quat_exp(0.5 * h * d.w), d.q), rtol=0, atol=1e-15)
    assert abs(np.linalg.norm(cmd.q) - 1.0) < 1e-15
    if h == 0.0:
        assert np.array_equal(cmd.q, d.q) and np.array_equal(cmd.p, d.p)


def test_extrapolated_rotation_turns_at_the_full_angle_rate():
    rep = RecordingRep()
    stepper = SkillStepper(rep, 0.02, start_time=0.0, first_step_at=0.0)
    d = stepper.tick(0.0).desired
    h = 0.01
    q = stepper.tick(h).q
    rel = quat_multiply(q, d.q * np.array([1.0, -1.0, -1.0, -1.0]))
    angle = 2.0 * np.arctan2(np.linalg.norm(rel[1:]), abs(rel[0]))
    assert angle == pytest.approx(np.linalg.norm(d.w) * h, rel=1e-12)


@pytest.mark.parametrize("feedback", [True, False])
def test_feedback_on_and_off(feedback):
    rep = RecordingRep()
    stepper = SkillStepper(rep, 0.02, start_time=0.0, desired=rep.current, feedback=feedback)
    run(stepper, 200)
    assert len(rep.calls) == 9
    assert all(measured is feedback for _, measured in rep.calls)


def test_hold_window_steps_without_the_measured_pose():
    rep = RecordingRep()
    stepper = SkillStepper(rep, 0.02, start_time=0.0, desired=rep.current)
    stepper.hold_plan(0.06, 0.12)
    run(stepper, 200)
    step_times = [0.02 * (i + 1) for i in range(len(rep.calls))]
    held = [t for t, (_, measured) in zip(step_times, rep.calls) if not measured]
    np.testing.assert_allclose(held, [0.06, 0.08, 0.10])


def test_bad_period_is_refused():
    with pytest.raises(ValueError, match="control_dt"):
        SkillStepper(RecordingRep(), 0.0, start_time=0.0)


def test_a_skipped_pause_leaves_the_extrapolation_where_it_stopped():
    rep = RecordingRep()
    stepper = SkillStepper(rep, 0.02, start_time=0.0, first_step_at=0.0)
    d = stepper.tick(0.0).desired
    np.testing.assert_allclose(stepper.tick(0.005).p, d.p + 0.005 * d.v)
    stepper.skip_pause(1.0, 1.005)  # held from 0.005 s to 1.005 s
    p_after, _ = stepper.extrapolate(1.005 - stepper.desired_time)
    np.testing.assert_allclose(p_after, d.p + 0.005 * d.v)  # where the pause stopped it
    assert stepper.tick(1.005).stepped and len(rep.calls) == 2  # the next step is due at once


def test_speed_scales_the_step_and_the_twist():
    rep = RecordingRep()
    stepper = SkillStepper(rep, 0.02, start_time=0.0, desired=rep.current, speed=0.5)
    run(stepper, 100)
    assert rep.calls and all(dt == pytest.approx(0.01) for dt, _ in rep.calls)  # half the skill time
    np.testing.assert_allclose(stepper.desired.v, 0.5 * rep.current.v)
    np.testing.assert_allclose(stepper.desired.w, 0.5 * rep.current.w)
    np.testing.assert_array_equal(stepper.desired.p, rep.current.p)  # the path itself is the skill's
    stepper.speed = 2.0
    run(stepper, 300)  # the clock starts again at 0: the next step is due after 0.1 s
    assert rep.calls[-1][0] == pytest.approx(0.04)
    with pytest.raises(ValueError, match="speed"):
        SkillStepper(rep, 0.02, start_time=0.0, desired=rep.current, speed=0.0)
