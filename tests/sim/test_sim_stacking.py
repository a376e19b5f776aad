"""Bottle stacking in simulation: recorded demonstrations, skill execution, goal switching, stiffness."""

from __future__ import annotations

import numpy as np
import pytest

from app.experiments.experiment import RUNS, RunSpec, execute
from app.experiments.stacking import StackingDemos, make_stacking_demos, record_stacking_demos
from app.robot import STACK_GOAL_P, STACK_GOAL_Q, PandaSim
from sdsrm.manifolds import quat_angle
from sdsrm.skill import PoseSkill


@pytest.fixture(scope="module")
def sim() -> PandaSim:
    return PandaSim("stack")


@pytest.fixture(scope="module")
def demos(sim: PandaSim) -> StackingDemos:
    return record_stacking_demos(3, seed=0, rate_hz=50, sim=sim)


@pytest.fixture(scope="module")
def skill(demos: StackingDemos) -> PoseSkill:
    return PoseSkill(n_components=10).fit(demos.positions, demos.orientations, demos.dt)


def _angle_deg(q: np.ndarray, g: np.ndarray) -> float:
    return float(np.degrees(quat_angle(q, g)))


def test_demos_are_valid(demos: StackingDemos) -> None:
    assert demos.dt == pytest.approx(0.02)
    assert len(demos.positions) == len(demos.orientations) == len(demos.joints) == 3
    for p, q, j in zip(demos.positions, demos.orientations, demos.joints):
        assert p.ndim == 2 and p.shape[1] == 3 and q.shape == (len(p), 4) and j.shape == (len(p), 7)
        assert len(p) > 100
        assert np.all(np.isfinite(p)) and np.all(np.isfinite(q))
        assert np.max(np.abs(np.linalg.norm(q, axis=1) - 1.0)) < 1e-12
        assert np.min(np.sum(q[1:] * q[:-1], axis=1)) > 0.99  # sign-continuous, no jumps
        # Ends at rest at the paper's stacking pose.
        assert np.linalg.norm(p[-1] - STACK_GOAL_P) < 3e-3
        assert _angle_deg(q[-1], STACK_GOAL_Q) < 0.5
        assert np.linalg.norm(p[-1] - p[-2]) < 1e-4
        # Curved: far from the straight line start-goal, and lifted over the rack.
        u = (p[-1] - p[0]) / np.linalg.norm(p[-1] - p[0])
        off_line = (p - p[0]) - np.outer((p - p[0]) @ u, u)
        assert np.max(np.linalg.norm(off_line, axis=1)) > 0.03
        assert p[:, 2].max() > STACK_GOAL_P[2] + 0.15
        # The last part is a descent from above: the TCP is over the goal 5 cm up.
        above = np.linalg.norm(p[:, :2] - STACK_GOAL_P[:2], axis=1) < 0.01
        assert np.any(above & (p[:, 2] > STACK_GOAL_P[2] + 0.05))
    starts_p = np.array([p[0] for p in demos.positions])
    starts_q = np.array([q[0] for q in demos.orientations])
    for i in range(3):
        for k in range(i + 1, 3):
            assert np.linalg.norm(starts_p[i] - starts_p[k]) > 0.05
            assert _angle_deg(starts_q[i], starts_q[k]) > 5.0
    # Different speeds: different durations.
    assert len({len(p) for p in demos.positions}) == 3


def test_demos_are_deterministic(demos: StackingDemos) -> None:
    positions, orientations, dt = make_stacking_demos(n_demos=1, seed=0)
    assert dt == demos.dt
    np.testing.assert_array_equal(positions[0], demos.positions[0])
    np.testing.assert_array_equal(orientations[0], demos.orientations[0])


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="n_demos"):
        record_stacking_demos(0)
    with pytest.raises(ValueError, match="divide"):
        record_stacking_demos(1, rate_hz=30)


def test_stacking_run_reaches_the_goal(sim: PandaSim, skill: PoseSkill, demos: StackingDemos) -> None:
    run = execute(sim, skill, RUNS["original"], demos.joints[0][0], duration_s=6.0)
    m = run.metrics
    assert m["final_pos_err_m"] < 5e-3
    assert m["final_ori_err_deg"] < 1.0
    assert m["unit_norm_dev"] <= 1e-12
    assert m["rms_tracking_err_m"] < 0.01
    assert m["reach_time_s"] is not None and m["reach_time_s"] < 6.0
    # The commanded stiffness: positive eigenvalues throughout, ~k I at the goal.
    assert run.K_p_eig.min() > 0 and run.K_o_eig.min() > 0
    np.testing.assert_allclose(run.K_p_eig[-1], 1000.0, rtol=0.01)
    np.testing.assert_allclose(run.K_o_eig[-1], 150.0, rtol=0.01)
    assert run.K_p_eig[0].min() < 500.0  # compliant where the demonstrations differ


def test_goal_switched_run_converges_to_the_new_goal(sim: PandaSim, skill: PoseSkill, demos: StackingDemos) -> None:
    spec: RunSpec = RUNS["rotated"]
    try:
        run = execute(sim, skill, spec, demos.joints[0][0], duration_s=7.0)
    finally:
        skill.goal_position, skill.goal_orientation = STACK_GOAL_P, STACK_GOAL_Q
    m = run.metrics
    assert m["final_pos_err_m"] < 5e-3
    assert m["final_ori_err_deg"] < 1.0
    assert np.linalg.norm(run.p[-1] - STACK_GOAL_P) > 0.01  # really elsewhere
    assert _angle_deg(run.q[-1], STACK_GOAL_Q) > 10.0


def test_stiffness_is_spd_along_the_motion_and_k_identity_at_the_goal(skill: PoseSkill, demos: StackingDemos) -> None:
    poses = skill.rollout(demos.positions[1][0], demos.orientations[1][0], 400)
    for d in poses[::10]:
        for K in (d.K_p, d.K_o):
            np.testing.assert_allclose(K, K.T, atol=1e-9 * np.abs(K).max())
            assert np.linalg.eigvalsh(K).min() > 0
    np.testing.assert_allclose(poses[-1].K_p, 1000.0 * np.eye(3), atol=10.0)
    np.testing.assert_allclose(poses[-1].K_o, 150.0 * np.eye(3), atol=1.5)


def test_plots_of_a_short_run_are_written(sim: PandaSim, skill: PoseSkill, demos: StackingDemos, tmp_path) -> None:
    from app.experiments.experiment import StackingResults, save_plots

    run = execute(sim, skill, RUNS["original"], demos.joints[0][0], duration_s=0.5)
    written = save_plots(StackingResults(demos=demos, skill=skill, runs={"original": run}, settings={}), tmp_path)
    assert sorted(p.name for p in written) == ["stack_original.png", "stack_paths_3d.png"]
    assert all(p.stat().st_size > 0 for p in written)
