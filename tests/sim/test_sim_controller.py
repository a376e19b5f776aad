"""The Cartesian impedance controller: orientation error, stiffness checks, damping design."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.robot import (
    HOME_Q,
    STACK_START_JOINTS,
    CartesianImpedanceController,
    build_mujoco_model,
)
from app.robot.controller import check_stiffness, orientation_error
from sdsrm.manifolds import (
    quat_conjugate,
    quat_exp,
    quat_log,
    quat_multiply,
    quat_to_matrix,
)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


quats = (
    st.lists(st.floats(-1, 1), min_size=4, max_size=4)
    .map(np.array)
    .filter(lambda v: np.linalg.norm(v) > 0.1)
    .map(_unit)
)


@settings(max_examples=200, deadline=None)
@given(quats, quats)
def test_orientation_error_is_twice_the_half_angle_log_the_short_way(q_d: np.ndarray, q: np.ndarray) -> None:
    s = 1.0 if q_d @ q >= 0 else -1.0
    expected = 2.0 * quat_log(quat_multiply(s * q_d, quat_conjugate(q)))
    e = orientation_error(q_d, q)
    np.testing.assert_allclose(e, expected, atol=1e-10)
    assert np.linalg.norm(e) <= np.pi + 1e-12
    # Sign of either quaternion does not matter (same rotations).
    np.testing.assert_allclose(orientation_error(-q_d, q), e, atol=1e-10)


def test_orientation_error_is_the_rotation_vector() -> None:
    rng = np.random.default_rng(1)
    q = _unit(rng.normal(size=4))
    r = np.array([0.3, -0.2, 0.5])  # rotation vector (rad), applied in the world frame
    q_d = quat_multiply(quat_exp(r / 2), q)
    np.testing.assert_allclose(orientation_error(q_d, q), r, atol=1e-12)
    np.testing.assert_allclose(orientation_error(q, q), 0.0, atol=1e-15)
    # Consistent with rotation matrices: R_d = exp([r]x) R.
    np.testing.assert_allclose(quat_to_matrix(q_d) @ quat_to_matrix(q).T, quat_to_matrix(quat_exp(r / 2)), atol=1e-12)


@pytest.mark.parametrize(
    ("k", "match"),
    [
        (-1.0, "must be positive"),
        (np.nan, "must be positive"),
        (np.ones((2, 2)), r"shape \(3, 3\)"),
        (np.ones(3), r"shape \(3, 3\)"),
        (np.array([[1.0, 0.5, 0], [0, 1, 0], [0, 0, 1]]), "symmetric"),
        (np.diag([1.0, -1.0, 1.0]), "positive definite, got eigenvalues"),
        (np.diag([1.0, 0.0, 1.0]), "positive definite"),
        (np.diag([1.0, np.inf, 1.0]), "finite"),
    ],
)
def test_check_stiffness_rejects(k: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        check_stiffness(k, "K_p")  # type: ignore[arg-type]


def test_check_stiffness_accepts() -> None:
    np.testing.assert_array_equal(check_stiffness(500.0, "K"), 500.0 * np.eye(3))
    a = np.array([[900.0, 100, 0], [100, 1000, 50], [0, 50, 800]])
    np.testing.assert_array_equal(check_stiffness(a, "K"), a)


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return build_mujoco_model("empty")


@pytest.mark.parametrize("q", [HOME_Q, STACK_START_JOINTS])
@pytest.mark.parametrize("zeta", [0.7, 1.0])
def test_damping_by_double_diagonalisation(model: mujoco.MjModel, q: np.ndarray, zeta: float) -> None:
    """D = Q 2 zeta sqrt(K0) Q^T with Lambda = Q Q^T, K = Q K0 Q^T  <=>  D Lambda^-1 D = 4 zeta^2 K."""
    data = mujoco.MjData(model)
    data.qpos[:7] = q
    mujoco.mj_forward(model, data)
    ctrl = CartesianImpedanceController(model, damping_ratio=zeta, min_inverse_inertia=0.0)
    k_p = np.array([[1500.0, 200, 0], [200, 800, 100], [0, 100, 1200]])
    k_o = np.diag([150.0, 60.0, 100.0])
    ctrl.set_target(np.zeros(3), np.array([1.0, 0, 0, 0]), K_p=k_p, K_o=k_o)
    ctrl.compute(data)
    jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jp, jr, model.site("panda_hand_tcp").id)
    J = np.vstack([jp, jr])
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)  # MuJoCo 4 signature
    lam_inv = J @ np.linalg.solve(M, J.T)
    D = ctrl.damping
    K = np.zeros((6, 6))
    K[:3, :3], K[3:, 3:] = k_p, k_o
    np.testing.assert_allclose(D, D.T, atol=1e-9 * np.abs(D).max())
    assert np.linalg.eigvalsh(D).min() > 0
    np.testing.assert_allclose(D @ lam_inv @ D, 4 * zeta**2 * K, rtol=1e-7, atol=1e-7 * np.abs(K).max())


def test_torque_is_clipped_and_written_to_ctrl(model: mujoco.MjModel) -> None:
    data = mujoco.MjData(model)
    data.qpos[:7] = HOME_Q
    mujoco.mj_forward(model, data)
    ctrl = CartesianImpedanceController(model)
    ctrl.set_target(np.array([1.5, 1.0, 1.0]), np.array([0.0, 0.0, 1.0, 0.0]), K_p=5000.0, K_o=500.0)
    tau = ctrl.compute(data)
    lim = model.actuator_ctrlrange[:7]
    assert np.all(tau >= lim[:, 0]) and np.all(tau <= lim[:, 1])
    assert np.any(np.isclose(np.abs(tau), lim[:, 1]))  # this far target saturates some joint
    np.testing.assert_array_equal(data.ctrl[:7], tau)


def test_bad_targets_leave_the_old_one(model: mujoco.MjModel) -> None:
    ctrl = CartesianImpedanceController(model)
    ctrl.set_target([0.3, 0.0, 0.5], [0.0, 1.0, 0.0, 0.0], K_p=800.0)
    before = (ctrl.p_d.copy(), ctrl.q_d.copy(), ctrl.K_p)
    bad = [
        {"p_d": [0.0, 0.0], "q_d": [1.0, 0, 0, 0]},
        {"p_d": [0.0, 0.0, 0.0], "q_d": [2.0, 0, 0, 0]},
        {"p_d": [0.0, 0.0, np.nan], "q_d": [1.0, 0, 0, 0]},
        {"p_d": [0.0, 0.0, 0.0], "q_d": [1.0, 0, 0, 0], "v_d": [1.0]},
        {"p_d": [0.0, 0.0, 0.0], "q_d": [1.0, 0, 0, 0], "K_p": -np.eye(3)},
        {"p_d": [0.0, 0.0, 0.0], "q_d": [1.0, 0, 0, 0], "K_o": np.ones((3, 3))},
    ]
    for kw in bad:
        with pytest.raises(ValueError):
            ctrl.set_target(**kw)  # type: ignore[arg-type]
    np.testing.assert_array_equal(ctrl.p_d, before[0])
    np.testing.assert_array_equal(ctrl.q_d, before[1])
    np.testing.assert_array_equal(ctrl.K_p, before[2])
    with pytest.raises(ValueError, match="site 'nope' not found; available"):
        CartesianImpedanceController(model, site="nope")
