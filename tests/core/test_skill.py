"""Stiffness from demonstrations (eqs. 22-24) and the full-pose skill."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sdsrm import DemoError
from sdsrm.manifolds import SPD, UnitQuaternion
from sdsrm.skill import PoseSkill
from sdsrm.stiffness import stiffness_from_demos

GOAL_P = np.array([0.474, 0.185, 0.155])
GOAL_Q = np.array([-0.520, 0.542, 0.442, 0.491]) / np.linalg.norm([-0.520, 0.542, 0.442, 0.491])


def pose_demos(n: int = 3, length: int = 120, seed: int = 0) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Curved pose demonstrations from different starts to the stacking goal."""
    rng = np.random.default_rng(seed)
    s = np.linspace(0, 1, length)[:, None]
    fade = 1 - (3 * s**2 - 2 * s**3)
    m = UnitQuaternion()
    ps, qs = [], []
    for i in range(n):
        start = np.array([0.25, -0.2 + 0.2 * i, 0.45]) - GOAL_P + 0.02 * rng.normal(size=3)
        arc = 0.12 * np.sin(np.pi * s) * np.array([0.0, 0.3, 1.0])
        ps.append(GOAL_P + start * fade + arc)
        w0 = np.array([0.3, -0.2 + 0.1 * i, 0.25])
        qs.append(m.exp_coords(GOAL_Q, w0 * fade + 0.1 * np.sin(np.pi * s) * np.array([1.0, 0, 0])))
    return ps, qs


def test_stiffness_is_spd_and_k_at_the_goal() -> None:
    rng = np.random.default_rng(0)
    s = np.linspace(0, 1, 50)[None, :, None]
    demos = (1 - s) * rng.normal(size=(4, 1, 3)) * 0.1  # spread shrinking to 0 at the end
    k = stiffness_from_demos(demos, 1000.0)
    assert k.shape == (50, 3, 3)
    assert np.all(np.linalg.eigvalsh(k) > 0)
    assert np.allclose(k[-1], 1000.0 * np.eye(3))
    # compliant where the demonstrations vary: the first sample is softer than the goal
    assert np.linalg.eigvalsh(k[0]).min() < 1000.0
    # direction: variance along x only lowers the stiffness along x only
    only_x = np.zeros((2, 1, 3))
    only_x[0, 0, 0], only_x[1, 0, 0] = -0.05, 0.05
    kx = stiffness_from_demos(only_x, 1000.0)[0]
    assert np.isclose(kx[0, 0], 1.0 / (0.05**2 + 1e-3)) and np.isclose(kx[1, 1], 1000.0)
    assert np.all(np.linalg.eigvalsh(stiffness_from_demos(demos, 1000.0, k_min=200.0)) >= 200.0 - 1e-9)
    with pytest.raises(ValueError, match="shape"):
        stiffness_from_demos(np.zeros((3, 4)), 1000.0)
    with pytest.raises(ValueError, match="k_min"):
        stiffness_from_demos(demos, 1000.0, k_min=2000.0)


def test_pose_skill_reproduces_converges_and_switches_goals(tmp_path: Path) -> None:
    ps, qs = pose_demos()
    skill = PoseSkill(n_components=10).fit(ps, qs, dt=0.02)
    rep = skill.fit_report
    # (~13 mm without MOTION_OPTIONS, which trade a little accuracy for smooth goal switching)
    assert rep["rmse_position_m"] < 0.025 and rep["rmse_orientation_rad"] < 0.05
    assert rep["train_time_s"] > 0
    poses = skill.rollout(ps[0][0], qs[0][0], 1500)
    assert np.allclose(poses[0].p, ps[0][0]) and np.allclose(poses[0].q, qs[0][0])
    end = poses[-1]
    assert np.linalg.norm(end.p - GOAL_P) < 1e-4
    assert UnitQuaternion().dist(end.q, GOAL_Q) < 1e-4
    assert np.allclose(end.K_p, 1000.0 * np.eye(3), rtol=1e-3)
    assert np.allclose(end.K_o, 150.0 * np.eye(3), rtol=1e-3)
    for pose in poses[::50]:
        assert abs(np.linalg.norm(pose.q) - 1.0) < 1e-12
        assert np.all(np.linalg.eigvalsh(pose.K_p) > 0) and np.all(np.linalg.eigvalsh(pose.K_o) > 0)
    # the start is compliant where the demonstrations differ
    assert np.linalg.eigvalsh(poses[0].K_p).min() < 1000.0
    # the angular velocity feed-forward matches the motion of the desired orientation
    mid = skill.rollout(ps[1][0], qs[1][0], 40)
    w_fd = 2 * UnitQuaternion().log_coords(mid[20].q, mid[21].q) / 0.02
    assert np.allclose(mid[21].w, w_fd, atol=0.05 * np.linalg.norm(w_fd) + 1e-3)

    # goal switching: the moved and the rotated rack of the paper
    skill.goal_position = [0.385, 0.143, 0.172]
    q_new = np.array([-0.58, 0.37, 0.63, 0.35])
    skill.goal_orientation = q_new / np.linalg.norm(q_new)
    switched = skill.rollout(ps[2][0], qs[2][0], 1500)
    end = switched[-1]
    # smooth beside the demonstrations: no jump in the desired path (118 mm without MOTION_OPTIONS)
    steps = np.linalg.norm(np.diff([d.p for d in switched], axis=0), axis=1)
    assert steps.max() < 0.02
    assert np.linalg.norm(end.p - [0.385, 0.143, 0.172]) < 1e-4
    assert UnitQuaternion().dist(end.q, q_new / np.linalg.norm(q_new)) < 1e-4

    path = tmp_path / "skill.npz"
    skill.save(path)
    loaded = PoseSkill.load(path)
    a = skill.rollout(ps[1][0], qs[1][0], 200)
    b = loaded.rollout(ps[1][0], qs[1][0], 200)
    assert all(
        np.array_equal(x.p, y.p) and np.array_equal(x.q, y.q) and np.array_equal(x.K_p, y.K_p) for x, y in zip(a, b)
    )
    assert loaded.fit_report == skill.fit_report


def test_pose_skill_closed_loop_follows_a_push() -> None:
    ps, qs = pose_demos()
    skill = PoseSkill(n_components=8).fit(ps, qs, dt=0.02)
    rep = skill.start(ps[0][0], qs[0][0])
    for _ in range(30):
        d = rep.step()
    pushed = d.p + np.array([0.0, 0.08, 0.0])
    after = rep.step(measured_p=pushed, measured_q=d.q)
    assert np.linalg.norm(after.p - pushed) < 0.02  # continues from where the robot is
    small = rep.step(measured_p=after.p + 0.001, measured_q=after.q)  # within tolerance: plan runs on
    for _ in range(2000):
        d = rep.step()
    assert np.linalg.norm(d.p - GOAL_P) < 1e-4
    assert small.p.shape == (3,)


def test_pose_skill_bad_input() -> None:
    ps, qs = pose_demos()
    with pytest.raises(DemoError, match="demo 1 has 120 positions but 100 orientations"):
        PoseSkill().fit(ps, [qs[0], qs[1][:100], qs[2]], 0.02)
    with pytest.raises(DemoError, match="3 position demos but 2 orientation demos"):
        PoseSkill().fit(ps, qs[:2], 0.02)
    with pytest.raises(ValueError, match="not fitted"):
        PoseSkill().start(ps[0][0], qs[0][0])
    skill = PoseSkill(n_components=5).fit(ps, qs, 0.02)
    with pytest.raises(ValueError, match="unit quaternion"):
        skill.goal_orientation = [1.0, 1.0, 0.0, 0.0]
    with pytest.raises(ValueError, match="not an sdsrm pose-skill file"):
        np.savez("/tmp/not_a_skill.npz", x=np.zeros(1))
        PoseSkill.load("/tmp/not_a_skill.npz")


def test_a_system_that_never_moves_holds_its_goal() -> None:
    ps, _ = pose_demos()
    still_q = [np.tile(GOAL_Q, (len(p), 1)) for p in ps]  # the teacher only moved the position
    skill = PoseSkill(n_components=6).fit(ps, still_q, 0.02)
    m = UnitQuaternion()
    q0 = m.exp_coords(GOAL_Q, np.array([0.2, -0.1, 0.0]))
    end = skill.rollout(ps[0][0], q0, 1500)[-1]
    assert np.linalg.norm(end.p - GOAL_P) < 1e-4 and m.dist(end.q, GOAL_Q) < 1e-6
    assert skill.fit_report["rmse_orientation_rad"] < 1e-9
    still_p = [np.tile(p[-1], (len(p), 1)) for p in ps]
    with pytest.raises(DemoError, match="neither the position nor the orientation changes"):
        PoseSkill().fit(still_p, still_q, 0.02)


def test_base_only_model_is_the_base_ds() -> None:
    from sdsrm import SDSRM

    m = SPD(2)
    goal = np.diag([2.0, 1.0])
    model = SDSRM.base_only(m, goal, dt=0.01, gain=2.0)
    x0 = np.diag([1.0, 3.0])
    path = model.rollout(x0, 101)
    # psi = identity: the goal-chart coordinates decay exactly as exp(-k t)
    c = model.to_chart(path)
    assert np.allclose(c, c[0] * np.exp(-2.0 * 0.01 * np.arange(101))[:, None], atol=1e-12)
    assert np.all(np.linalg.eigvalsh(path) > 0)


def test_pose_skill_speed_limit_is_saved_and_old_files_have_none(tmp_path: Path) -> None:
    ps, qs = pose_demos()
    skill = PoseSkill(n_components=6).fit(ps, qs, dt=0.02)
    assert skill.speed_limit_factor == 2.0
    speed_p = skill.position_model.max_demo_speed_
    assert speed_p == pytest.approx(max(np.max(np.linalg.norm(np.diff(p, axis=0), axis=1)) for p in ps) / 0.02)
    # A start far beside the demonstrations: the desired pose never outruns 2x the fastest demo.
    poses = skill.rollout(ps[0][0] + np.array([0.0, 0.5, -0.3]), qs[0][0], 800)
    p = np.array([d.p for d in poses])
    assert np.max(np.linalg.norm(np.diff(p, axis=0), axis=1)) / 0.02 <= 2.0 * speed_p * (1 + 1e-9)
    assert np.max(np.linalg.norm([d.v for d in poses], axis=1)) <= 2.0 * speed_p * (1 + 1e-9)
    assert np.linalg.norm(p[-1] - GOAL_P) < 1e-3
    path = tmp_path / "skill.npz"
    skill.save(path)
    assert PoseSkill.load(path).speed_limit_factor == 2.0
    with pytest.raises(ValueError, match="speed_limit_factor"):
        PoseSkill(speed_limit_factor=0.0)
    assert PoseSkill(speed_limit_factor=None).speed_limit_factor is None
