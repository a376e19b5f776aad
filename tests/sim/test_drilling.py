"""The drilling experiment in simulation (``sdsrm-sim drill``, a short slice)."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from app.experiments.drilling import DrillingResults, drilling_to_json, record_drilling_demos, run_drilling
from app.robot import PandaSim
from app.robot.panda import (
    CONTAINER_CENTER,
    DRILL_DIRECTION,
    DRILL_GOAL_JOINTS,
    DRILL_GOAL_P,
    DRILL_GOAL_Q,
    DRILL_START_JOINTS,
    DRILL_START_P,
    DRILL_START_Q,
    build_mujoco_model,
    drill_axis,
    scene_objects,
)
from sdsrm.manifolds import quat_angle, quat_to_matrix

LOAD_S = 1.5


@pytest.fixture(scope="module")
def results() -> DrillingResults:
    return run_drilling(load_duration_s=LOAD_S, after_load_s=1.5)


def _angle_deg(q: np.ndarray, g: np.ndarray) -> float:
    return float(np.degrees(quat_angle(q, g)))


def test_drill_scene_and_its_poses() -> None:
    objects = {o.name: o for o in scene_objects("drill")}
    assert {"table_top", "container_bottom", "container_wall_front", "plate", "drill_bit"} <= set(objects)
    assert objects["plate"].parent == "panda_hand_tcp" and objects["container_bottom"].parent == "world"
    model = build_mujoco_model("drill")
    for obj in objects.values():
        np.testing.assert_allclose(model.geom_pos[model.geom(obj.name).id], obj.pos, atol=1e-12)
    # The stored configurations put the TCP at the grasp and at the drilling pose.
    sim = PandaSim("drill")
    for joints, p, q in (
        (DRILL_START_JOINTS, DRILL_START_P, DRILL_START_Q),
        (DRILL_GOAL_JOINTS, DRILL_GOAL_P, DRILL_GOAL_Q),
    ):
        sim.reset(joints)
        p_sim, q_sim = sim.ee_pose()
        assert np.linalg.norm(p_sim - p) < 1e-3 and _angle_deg(q_sim, q) < 0.1
    # At the grasp the plate stands on the container's floor; at the goal its normal is the drill axis.
    plate = objects["plate"]
    pos, quat = plate.world_pose(DRILL_START_P, DRILL_START_Q)
    bottom = pos[2] - plate.size[2]
    assert bottom == pytest.approx(objects["container_bottom"].pos[2] + objects["container_bottom"].size[2], abs=1e-9)
    assert np.linalg.norm(pos[:2] - CONTAINER_CENTER[:2]) < 1e-9
    hole, direction = drill_axis(DRILL_GOAL_P, DRILL_GOAL_Q)
    np.testing.assert_allclose(direction, DRILL_DIRECTION, atol=1e-12)
    normal = quat_to_matrix(plate.world_pose(DRILL_GOAL_P, DRILL_GOAL_Q)[1])[:, 1]
    assert abs(normal @ direction) == pytest.approx(1.0)
    assert hole[2] < DRILL_GOAL_P[2] - 0.03  # below the fingers
    bit = objects["drill_bit"]
    assert (bit.pos - hole) @ direction < 0  # on the co-worker's side of the plate


def test_demos_vary_at_the_container_and_agree_at_the_drilling_pose(results: DrillingResults) -> None:
    demos = results.demos
    assert len(demos.positions) == 3
    starts = np.array([p[0] for p in demos.positions])
    ends = np.array([p[-1] for p in demos.positions])
    assert np.max(np.linalg.norm(starts - starts.mean(axis=0), axis=1)) > 0.04
    assert np.max(np.linalg.norm(ends - DRILL_GOAL_P, axis=1)) < 3e-3
    for p, q in zip(demos.positions, demos.orientations):
        assert p[:, 2].max() > DRILL_START_P[2] + 0.12  # lifted out of the container
        assert _angle_deg(q[0], DRILL_GOAL_Q) > 70.0 and _angle_deg(q[-1], DRILL_GOAL_Q) < 0.5
    again = record_drilling_demos(1, seed=0)
    np.testing.assert_array_equal(again.positions[0], demos.positions[0])  # deterministic


def test_json_holds_the_figures_and_the_settings(results: DrillingResults) -> None:
    data = json.loads(json.dumps(drilling_to_json(results)))
    for key in (
        "max_pos_dev_m",
        "reaction_force_n",
        "max_ori_dev_deg",
        "reaction_torque_nm",
        "final_pos_err_m",
        "settings",
        "paper",
    ):
        assert key in data
    assert data["settings"]["force_n"] == 31.0 and data["settings"]["load_duration_s"] == LOAD_S
    assert data["paper"]["max_pos_dev_m"] == 0.031


def test_deviations_are_the_load_over_the_stiffness(results: DrillingResults) -> None:
    f, s = results.figures, results.settings
    assert f["reach_time_s"] is not None and f["reach_time_s"] < f["load_start_s"]
    # Along the drill axis: deviation = F / K_p and the spring force = F (static equilibrium).
    assert f["max_pos_dev_m"] == pytest.approx(s["force_n"] / f["K_p_along_at_load"], rel=0.03)
    assert f["reaction_force_n"] == pytest.approx(s["force_n"], rel=0.03)
    assert f["max_ori_dev_deg"] == pytest.approx(np.degrees(s["torque_nm"] / f["K_o_about_at_load"]), rel=0.05)
    assert f["reaction_torque_nm"] == pytest.approx(s["torque_nm"], rel=0.05)
    # The skill kept its goal while the drill pushed.
    assert f["desired_max_off_goal_during_load_m"] < 1e-3


def test_the_robot_returns_to_the_goal_after_the_release(results: DrillingResults) -> None:
    f = results.figures
    assert f["final_pos_err_m"] < 1e-3 and f["final_ori_err_deg"] < 0.2
    assert f["back_within_1mm_s"] is not None and f["back_within_1mm_s"] < 1.5
    run = results.run
    released = run.t >= f["load_end_s"] + 1.0
    assert np.max(np.linalg.norm(run.p[released] - run.spec.goal_p, axis=1)) < 2e-3
    assert results.passed() == {k: True for k in results.passed()}


def test_stiffness_is_maximal_at_the_goal(results: DrillingResults) -> None:
    skill, f = results.skill, results.figures
    # Eq. 24 from the demonstrations: never above k_goal, k_goal where they agree (the goal).
    for profile, k_goal in ((skill.stiffness_profile_p_, 1000.0), (skill.stiffness_profile_o_, 150.0)):
        eig = np.linalg.eigvalsh(profile)
        assert eig.max() <= k_goal * (1 + 1e-9)
        np.testing.assert_allclose(eig[-1], k_goal, rtol=1e-3)
        assert eig[0].min() < 0.5 * k_goal  # compliant where the demonstrations differ
    # Commanded on the robot: k_goal I at the load, and (up to the learned system's overshoot) the largest of the run.
    np.testing.assert_allclose(f["K_p_eig_at_load"], 1000.0, rtol=0.01)
    np.testing.assert_allclose(f["K_o_eig_at_load"], 150.0, rtol=0.01)
    assert f["K_p_eig_max_over_run"] <= 1000.0 * 1.05 and f["K_o_eig_max_over_run"] <= 150.0 * 1.05
    assert f["K_p_eig_min_over_run"] < 500.0 and f["K_o_eig_min_over_run"] < 75.0


def test_cli_passes_its_options_and_writes_the_json(results: DrillingResults, monkeypatch, tmp_path, capsys) -> None:
    import app.experiments.drilling as drilling
    from app.experiments.cli import main

    seen = {}

    def fake(**kwargs):
        seen.update(kwargs)
        return results

    monkeypatch.setattr(drilling, "run_drilling", fake)
    out = tmp_path / "drill.json"
    with pytest.raises(SystemExit) as done:
        main(
            [
                "drill",
                "--json",
                str(out),
                "--force",
                "20",
                "--torque",
                "3",
                "--load-duration",
                "2",
                "--closed-loop-load",
                "--quiet",
            ]
        )
    assert done.value.code == 0
    assert (
        seen["force_n"] == 20.0
        and seen["torque_nm"] == 3.0
        and seen["load_duration_s"] == 2.0
        and seen["hold_plan"] is False
    )
    assert json.loads(out.read_text())["max_pos_dev_m"] == results.figures["max_pos_dev_m"]
    assert "paper" in capsys.readouterr().out
    monkeypatch.undo()  # the real one rejects a bad duration before simulating anything
    with pytest.raises(SystemExit) as done:
        main(["drill", "--load-duration", "-1"])
    assert done.value.code == 2


def test_mujoco_applies_the_drill_torque() -> None:
    sim = PandaSim("drill")
    sim.reset(DRILL_GOAL_JOINTS)
    sim.apply_push(np.zeros(3), 0.5, torque=np.array([0.0, 0.0, 3.0]))
    sim.step(1)
    hand = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_BODY, "panda_hand")
    np.testing.assert_allclose(sim.data.xfrc_applied[hand], [0, 0, 0, 0, 0, 3.0], atol=1e-12)
    sim.step(600)
    np.testing.assert_allclose(sim.data.xfrc_applied[hand], 0.0)


def test_plots_are_written_with_the_agg_backend(results: DrillingResults, tmp_path) -> None:
    import matplotlib

    from app.experiments.drilling import save_drilling_plots

    written = save_drilling_plots(results, tmp_path)
    assert written and all(p.is_file() and p.stat().st_size > 0 for p in written)
    assert matplotlib.get_backend().lower() == "agg"
