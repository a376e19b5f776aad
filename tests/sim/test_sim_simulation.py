"""The simulated Panda under impedance control: holding, tracking, stiffness, pushes, limits."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from app.robot import (
    ARM_JOINT_NAMES,
    COMPLIANT_K_P,
    DEFAULT_K_P,
    HOME_Q,
    STACK_GOAL_P,
    STACK_GOAL_Q,
    STACK_START_JOINTS,
    PandaSim,
    load_visual_urdf,
    orientation_error,
)
from sdsrm.manifolds import quat_conjugate, quat_exp, quat_log, quat_multiply, quat_to_matrix


@pytest.fixture(scope="module")
def sim() -> PandaSim:
    return PandaSim("stack")


@pytest.mark.parametrize("q0", [HOME_Q, STACK_START_JOINTS])
def test_holds_the_pose_under_gravity(sim: PandaSim, q0: np.ndarray) -> None:
    sim.reset(q0)
    p0, quat0 = sim.ee_pose()
    sim.step(2000)
    p, quat = sim.ee_pose()
    assert sim.time == pytest.approx(2.0)
    assert np.linalg.norm(p - p0) < 1e-3
    assert np.linalg.norm(orientation_error(quat0, quat)) < 1e-3
    assert np.linalg.norm(sim.qpos - q0) < 1e-2


def test_holds_against_gravity_with_gravity_compensation_only_active(sim: PandaSim) -> None:
    """Without the bias compensation the arm would sag; with it, stiffness barely works."""
    sim.reset(STACK_START_JOINTS)
    p0, q0 = sim.ee_pose()
    sim.set_target(p0, q0, K_p=50.0, K_o=5.0)
    sim.step(2000)
    assert np.linalg.norm(sim.ee_pose()[0] - p0) < 1e-3


def test_tracks_a_moving_target_with_feed_forward(sim: PandaSim) -> None:
    sim.reset()
    p0, q0 = sim.ee_pose()
    radius, speed = 0.05, 0.1
    om = speed / radius
    centre = p0 - np.array([0.0, radius, 0.0])
    errors = []
    for k in range(1500):
        t = k * 1e-3
        c, s = np.cos(om * t), np.sin(om * t)
        p_d = centre + radius * np.array([0.0, c, s])
        sim.set_target(p_d, q0, v_d=speed * np.array([0.0, -s, c]))
        sim.step()
        errors.append(np.linalg.norm(sim.ee_pose()[0] - p_d))
    rms = float(np.sqrt(np.mean(np.square(errors[200:]))))
    assert rms < 3e-3
    v, w = sim.ee_velocity()
    assert np.linalg.norm(v) == pytest.approx(speed, rel=0.2)
    assert np.linalg.norm(w) < 0.05


def test_reaches_the_stacking_goal(sim: PandaSim) -> None:
    sim.reset(STACK_START_JOINTS)
    p0, q0 = sim.ee_pose()
    if q0 @ STACK_GOAL_Q < 0:
        q0 = -q0
    log = quat_log(quat_multiply(STACK_GOAL_Q, quat_conjugate(q0)))
    n = 1500
    for k in range(0, n, 10):
        s = (k + 10) / n
        s = 3 * s**2 - 2 * s**3
        sim.set_target(p0 + s * (STACK_GOAL_P - p0), quat_multiply(quat_exp(s * log), q0))
        sim.step(10)
    sim.step(1000)
    p, q = sim.ee_pose()
    assert np.linalg.norm(p - STACK_GOAL_P) < 1e-3
    assert np.linalg.norm(orientation_error(STACK_GOAL_Q, q)) < 1e-2


def test_variable_stiffness_every_step(sim: PandaSim) -> None:
    sim.reset()
    p0, q0 = sim.ee_pose()
    rng = np.random.default_rng(0)
    for _ in range(300):
        a = rng.normal(size=(3, 3))
        k_p = 300.0 * np.eye(3) + 100.0 * a @ a.T
        sim.set_target(p0, q0, K_p=k_p, K_o=np.diag(rng.uniform(20.0, 150.0, 3)))
        sim.step()
    np.testing.assert_allclose(sim.controller.K_p, k_p)
    assert np.linalg.norm(sim.ee_pose()[0] - p0) < 1e-3


@pytest.mark.parametrize(
    ("k_p", "force"), [(1000.0, [20.0, 0.0, 0.0]), (np.diag([1500.0, 500.0, 1000.0]), [0.0, 10.0, -15.0])]
)
def test_push_deflects_by_force_over_stiffness_then_recovers(
    sim: PandaSim, k_p: float | np.ndarray, force: list[float]
) -> None:
    sim.reset()
    p0, q0 = sim.ee_pose()
    k = k_p * np.eye(3) if np.ndim(k_p) == 0 else np.asarray(k_p)
    sim.set_target(p0, q0, K_p=k)
    sim.apply_push(force, 1.5)
    assert sim.pushing
    sim.step(1500)
    expected = np.linalg.solve(k, force)
    deflection = sim.ee_pose()[0] - p0
    np.testing.assert_allclose(deflection, expected, atol=0.05 * float(np.linalg.norm(expected)))
    sim.step(1)
    assert not sim.pushing
    np.testing.assert_array_equal(sim.data.xfrc_applied, 0.0)
    sim.step(1000)
    assert np.linalg.norm(sim.ee_pose()[0] - p0) < 1e-3


def test_compliant_mode_is_soft(sim: PandaSim) -> None:
    sim.reset()
    p0, q0 = sim.ee_pose()
    sim.set_compliant_target(p0, q0)
    np.testing.assert_allclose(sim.controller.K_p, COMPLIANT_K_P * np.eye(3))
    assert COMPLIANT_K_P < 0.6 * DEFAULT_K_P
    sim.apply_push([0.0, 0.0, 6.0], 2.0)
    sim.step(2000)
    assert sim.ee_pose()[0][2] - p0[2] == pytest.approx(6.0 / COMPLIANT_K_P, rel=0.05)
    # Following a dragged handle: it gets there, with lag (critically damped at ~6 rad/s).
    sim.step(1000)
    target = p0 + np.array([0.05, 0.05, 0.0])
    lag = []
    for _ in range(200):
        sim.follow_handle(target, q0)
        sim.step(10)
        lag.append(np.linalg.norm(sim.ee_pose()[0] - target))
    assert lag[20] > 0.02  # still well behind after 0.2 s: soft
    assert lag[-1] < 2e-3


def test_torque_limits_hold_for_a_far_stiff_target(sim: PandaSim) -> None:
    sim.reset()
    _, q0 = sim.ee_pose()
    sim.set_target(np.array([0.8, 0.6, 0.2]), q0, K_p=5000.0, K_o=500.0)
    lim = sim.model.actuator_ctrlrange[:7]
    hit = np.zeros(7, bool)
    for _ in range(300):
        sim.step()
        tau = sim.tau
        assert np.all(tau >= lim[:, 0] - 1e-12) and np.all(tau <= lim[:, 1] + 1e-12)
        np.testing.assert_array_equal(sim.data.ctrl[:7], tau)
        hit |= np.isclose(np.abs(tau), lim[:, 1])
    assert hit.any()
    assert np.all(np.isfinite(sim.data.qpos))


def test_joint_cfg_drives_the_visual_urdf(sim: PandaSim) -> None:
    sim.reset(STACK_START_JOINTS)
    sim.step(50)
    cfg = sim.joint_cfg()
    urdf = load_visual_urdf()
    assert list(cfg) == list(urdf.actuated_joint_names)
    assert list(cfg)[:7] == list(ARM_JOINT_NAMES)
    np.testing.assert_array_equal(sim.joint_positions(), list(cfg.values()))
    for config in (cfg, sim.joint_positions()):
        urdf.update_cfg(config)
        t = urdf.get_transform("panda_hand_tcp", "panda_link0")
        np.testing.assert_allclose(t[:3, 3], sim.ee_pose()[0], atol=1e-9)


def test_reset_and_bad_input(sim: PandaSim) -> None:
    sim.reset(STACK_START_JOINTS)
    sim.step(10)
    sim.reset()
    assert sim.time == 0.0
    np.testing.assert_allclose(sim.qpos, HOME_Q)
    p, q = sim.ee_pose()
    with pytest.raises(ValueError, match=r"p_d must have shape \(3,\)"):
        sim.set_target(p[:2], q)
    with pytest.raises(ValueError, match="K_p must be positive definite"):
        sim.set_target(p, q, K_p=np.diag([1.0, -1.0, 1.0]))
    with pytest.raises(ValueError, match="force must have shape"):
        sim.apply_push([1.0, 2.0], 0.1)
    with pytest.raises(ValueError, match="duration_s"):
        sim.apply_push([1.0, 2.0, 3.0], -0.1)
    with pytest.raises(ValueError, match=r"q must have shape \(7,\)"):
        sim.reset(np.zeros(6))
    with pytest.raises(ValueError, match="n must be >= 0"):
        sim.step(-1)


def test_targets_from_another_thread(sim: PandaSim) -> None:
    """GUI callbacks set targets while the loop steps: no torn state, no error."""
    sim.reset()
    p0, q0 = sim.ee_pose()
    stop = threading.Event()
    errors: list[Exception] = []

    def gui() -> None:
        try:
            k = 0
            while not stop.is_set():
                k += 1
                sim.set_target(p0 + [0.0, 0.01 * np.sin(k), 0.0], q0, K_p=800.0 + k % 400)
        except Exception as err:  # noqa: BLE001 - any error in the thread fails the test below
            errors.append(err)

    thread = threading.Thread(target=gui)
    thread.start()
    for _ in range(50):
        sim.step(10)
    stop.set()
    thread.join()
    assert not errors
    assert np.all(np.isfinite(sim.qpos))


def test_ee_orientation_is_sign_continuous(sim: PandaSim) -> None:
    """At the home pose w = 0: a 'w >= 0' rule would flip the quaternion as the hand moves."""
    sim.reset()
    p0, q0 = sim.ee_pose()
    assert abs(q0[0]) < 1e-9
    prev = q0
    for k in range(40):
        sim.set_target(p0, quat_multiply(quat_exp([0.02 * np.sin(k / 3), 0.0, 0.0]), q0))
        sim.step(20)
        _, q = sim.ee_pose()
        assert q @ prev > 0.9
        prev = q


def test_link_poses_are_the_urdf_link_frames():
    """The browser draws each link where the simulation has its body: the URDF's own kinematics agree."""
    urdf = load_visual_urdf()
    sim = PandaSim(scene="empty")
    links = [name for name, link in urdf.link_map.items() if link.visuals]
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = HOME_Q + rng.uniform(-0.4, 0.4, size=7)
        sim.reset(q=q)
        p, quat = sim.link_poses(links)
        urdf.update_cfg(sim.joint_positions())
        for name, pi, qi in zip(links, p, quat):
            T = urdf.get_transform(name)
            np.testing.assert_allclose(pi, T[:3, 3], atol=1e-6)
            R = quat_to_matrix(qi)
            np.testing.assert_allclose(R, T[:3, :3], atol=1e-6)
    with pytest.raises(KeyError, match="no link 'elbow'"):
        sim.link_poses(["elbow"])
