"""The Panda model: one URDF, two views that agree; the scene geometry shared with the browser."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from app.robot import (
    ARM_JOINT_NAMES,
    HOME_Q,
    STACK_GOAL_JOINTS,
    STACK_GOAL_P,
    STACK_GOAL_Q,
    STACK_START_JOINTS,
    STACK_START_P,
    TCP_SITE,
    TORQUE_LIMITS,
    build_mujoco_model,
    load_visual_urdf,
    panda_urdf_path,
    scene_objects,
)
from app.robot.controller import orientation_error
from sdsrm.manifolds import quat_from_matrix, quat_to_matrix

FRAMES = ["panda_link4", "panda_link7", "panda_hand", TCP_SITE, "panda_leftfinger", "panda_rightfinger"]


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return build_mujoco_model("stack")


def _mj_pose(model: mujoco.MjModel, data: mujoco.MjData, body: str) -> np.ndarray:
    t = np.eye(4)
    b = model.body(body).id
    t[:3, :3] = data.xmat[b].reshape(3, 3)
    t[:3, 3] = data.xpos[b]
    return t


def test_urdf_is_the_installed_one() -> None:
    path = panda_urdf_path()
    assert path.is_file() and path.name == "panda.urdf"
    assert "example-robot-data" in str(path)


def test_model_structure(model: mujoco.MjModel) -> None:
    assert (model.nq, model.nv, model.nu) == (9, 9, 8)
    assert model.opt.timestep == pytest.approx(1e-3)
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert [model.joint(i).name for i in range(7)] == list(ARM_JOINT_NAMES)
    assert [model.actuator(i).name for i in range(7)] == list(ARM_JOINT_NAMES)
    np.testing.assert_array_equal(model.actuator_ctrlrange[:7, 1], TORQUE_LIMITS)
    np.testing.assert_array_equal(model.actuator_ctrlrange[:7, 0], -TORQUE_LIMITS)
    assert np.all(model.dof_damping[:7] > 0) and np.all(model.dof_armature[:7] > 0)
    assert model.site(TCP_SITE).id >= 0
    assert model.neq == 1 and model.eq_type[0] == mujoco.mjtEq.mjEQ_JOINT
    assert model.ngeom > build_mujoco_model("empty").ngeom


def test_kinematics_agree_with_yourdfpy(model: mujoco.MjModel) -> None:
    urdf = load_visual_urdf()
    assert tuple(urdf.actuated_joint_names[:7]) == ARM_JOINT_NAMES
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    lo, hi = model.jnt_range[:7, 0], model.jnt_range[:7, 1]
    for _ in range(6):
        q = rng.uniform(lo, hi)
        finger = rng.uniform(0.0, 0.04)
        data.qpos[:7] = q
        data.qpos[7:9] = finger
        mujoco.mj_kinematics(model, data)
        urdf.update_cfg({**dict(zip(ARM_JOINT_NAMES, q)), "panda_finger_joint1": finger})
        for frame in FRAMES:
            t_urdf = urdf.get_transform(frame, "panda_link0")
            np.testing.assert_allclose(_mj_pose(model, data, frame), t_urdf, atol=1e-9, err_msg=frame)
        # The site sits exactly on the TCP frame.
        t_tcp = urdf.get_transform(TCP_SITE, "panda_link0")
        sid = model.site(TCP_SITE).id
        np.testing.assert_allclose(data.site_xpos[sid], t_tcp[:3, 3], atol=1e-9)
        np.testing.assert_allclose(data.site_xmat[sid].reshape(3, 3), t_tcp[:3, :3], atol=1e-9)


def test_stack_configurations_reach_their_poses(model: mujoco.MjModel) -> None:
    data = mujoco.MjData(model)
    sid = model.site(TCP_SITE).id
    lo, hi = model.jnt_range[:7, 0], model.jnt_range[:7, 1]
    for q, p in [(STACK_GOAL_JOINTS, STACK_GOAL_P), (STACK_START_JOINTS, STACK_START_P)]:
        assert np.all(q > lo + 0.3) and np.all(q < hi - 0.3)
        data.qpos[:7] = q
        mujoco.mj_kinematics(model, data)
        assert np.linalg.norm(data.site_xpos[sid] - p) < 1e-3
        quat = quat_from_matrix(data.site_xmat[sid].reshape(3, 3))
        assert np.linalg.norm(orientation_error(STACK_GOAL_Q, quat)) < 1e-3


def test_home_pose_hand_down(model: mujoco.MjModel) -> None:
    data = mujoco.MjData(model)
    data.qpos[:7] = HOME_Q
    mujoco.mj_kinematics(model, data)
    z = data.site_xmat[model.site(TCP_SITE).id].reshape(3, 3)[:, 2]
    np.testing.assert_allclose(z, [0, 0, -1], atol=1e-9)


def test_scene_objects_fit_the_stacking_goal() -> None:
    objs = {o.name: o for o in scene_objects("stack")}
    assert {"floor", "table_top", "rack_base", "rack_back", "bottle"} <= set(objs)
    assert objs["table_top"].pos[2] + objs["table_top"].size[2] == pytest.approx(0.0)  # robot on the table
    bottle, base = objs["bottle"], objs["rack_base"]
    assert bottle.parent == TCP_SITE and bottle.kind == "cylinder"
    # At the goal the held bottle stands on the rack's shelf, centred on the goal.
    shelf_top = base.pos[2] + base.size[2]
    assert shelf_top == pytest.approx(STACK_GOAL_P[2] - bottle.size[1])
    np.testing.assert_allclose(base.pos[:2], STACK_GOAL_P[:2], atol=1e-12)
    assert not any(o.collides for o in objs.values() if o.name.startswith(("rack", "bottle")))
    assert [o.name for o in scene_objects("empty")] == ["floor"]
    for o in objs.values():
        assert o.full_size == tuple(2 * s for s in o.size)
        assert np.linalg.norm(o.quat) == pytest.approx(1.0)


def test_rack_follows_another_goal() -> None:
    gp = np.array([0.469, 0.200, 0.165])
    gq = np.array([-0.58, 0.37, 0.63, 0.35]) / np.linalg.norm([-0.58, 0.37, 0.63, 0.35])
    base = {o.name: o for o in scene_objects("stack", gp, gq)}["rack_base"]
    np.testing.assert_allclose(base.pos[:2], gp[:2])
    assert abs(base.quat[0]) < 0.999  # turned with the approach direction


def test_mujoco_geoms_are_the_scene_objects(model: mujoco.MjModel) -> None:
    for obj in scene_objects("stack"):
        g = model.geom(obj.name)
        np.testing.assert_allclose(model.geom_pos[g.id], obj.pos, atol=1e-12)
        n = len(obj.size) if obj.kind != "plane" else 2
        np.testing.assert_allclose(model.geom_size[g.id][:n], obj.size[:n], atol=1e-12)
        assert model.body(int(model.geom_bodyid[g.id])).name == obj.parent


def test_bad_scene_names() -> None:
    with pytest.raises(ValueError, match="available: 'stack', 'drill', 'empty'"):
        build_mujoco_model("kitchen")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="goal_q must be a unit quaternion"):
        scene_objects("stack", goal_q=np.array([1.0, 1.0, 0.0, 0.0]))


def test_held_bottle_world_pose_matches_mujoco(model: mujoco.MjModel) -> None:
    data = mujoco.MjData(model)
    data.qpos[:7] = STACK_GOAL_JOINTS
    mujoco.mj_kinematics(model, data)
    sid = model.site(TCP_SITE).id
    bottle = {o.name: o for o in scene_objects("stack")}["bottle"]
    pos, quat = bottle.world_pose(data.site_xpos[sid], quat_from_matrix(data.site_xmat[sid].reshape(3, 3)))
    g = model.geom("bottle").id
    np.testing.assert_allclose(pos, data.geom_xpos[g], atol=1e-12)
    axis = quat_to_matrix(quat)[:, 2]
    np.testing.assert_allclose(axis, data.geom_xmat[g].reshape(3, 3)[:, 2], atol=1e-12)
    assert axis[2] > 0.98  # upright at the goal
    with pytest.raises(ValueError, match="pass that frame's pose"):
        bottle.world_pose()
