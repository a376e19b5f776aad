"""Cartesian impedance control of the simulated Panda (the paper's eqs. 20-21).

With the TCP pose ``(p, q)``, its twist ``(v, w)`` (world frame) and a desired pose and twist,

``F_p = K_p (p_d - p) + D_p (v_d - v)``,  ``F_o = K_o e_o + D_o (w_d - w)``,

``tau = J^T [F_p; F_o] + tau_null + c(q, qdot) + g(q)``, clipped to the actuator limits.

Conventions
-----------
* Orientation error: the **full-angle rotation vector** (rad, world frame) of the rotation from
  ``q`` to ``q_d``, ``e_o = 2 log(q_d * conj(q))`` with the project's half-angle
  :func:`sdsrm.manifolds.quat_log`. So ``K_o`` is in Nm per radian of physical rotation (the
  paper's ``Log`` is the half angle; using it would halve the effective ``K_o``). ``q_d`` is
  sign-flipped when ``q_d . q < 0`` so the error takes the short way (``|e_o| <= pi``).
* Damping by double diagonalisation (Albu-Schaeffer et al. 2003): with the Cartesian inertia
  ``Lambda = (J M^-1 J^T)^-1``, the 6x6 stiffness ``K = blkdiag(K_p, K_o)`` and the factorisation
  ``Lambda = Q Q^T``, ``K = Q K0 Q^T`` (``K0`` diagonal; a generalised eigenproblem
  ``K x = k Lambda x``), ``D = Q diag(2 zeta sqrt(k)) Q^T``: every Cartesian mode is damped
  with ratio ``zeta``, whatever the (coupled) inertia and stiffness.
* Null space: ``tau_null = (I - J^T Jbar^T) (K_n (q_null - q) - D_n qdot)`` with the dynamically
  consistent inverse ``Jbar = M^-1 J^T Lambda``; it never produces a force at the TCP.
* Gravity and Coriolis/centrifugal torques are compensated with MuJoCo's ``qfrc_bias``.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg.lapack import dpotrf as _dpotrf
from scipy.linalg.lapack import dsyev as _dsyev
from scipy.linalg.lapack import dtrtri as _dtrtri

from sdsrm.manifolds import quat_rotation_vector

from .defaults import RUNTIME
from .panda import ARM_JOINT_NAMES, HOME_Q, TCP_SITE

__all__ = ["CartesianImpedanceController", "check_stiffness", "orientation_error"]

Array = NDArray[np.float64]


def check_stiffness(k: ArrayLike, name: str) -> Array:
    """Validate a stiffness: a positive scalar (``k I``) or an SPD matrix.

    Parameters
    ----------
    k : float or array, shape (3, 3)
    name : str
        Argument name used in error messages.

    Returns
    -------
    array, shape (3, 3)
        A symmetric copy.

    Raises
    ------
    ValueError
        Wrong shape, non-finite, non-symmetric or not positive definite.
    """
    a = np.asarray(k, dtype=float)
    if a.ndim == 0:
        if not a > 0.0 or not np.isfinite(a):
            raise ValueError(f"{name} must be positive, got {float(a)}")
        return float(a) * np.eye(3)
    if a.shape != (3, 3):
        raise ValueError(f"{name} must be a positive scalar or an SPD matrix of shape (3, 3), got shape {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"{name} must be finite, got {a.tolist()}")
    a = a.copy()
    asym = a - a.T
    if np.abs(asym).max() > 1e-9 * max(np.abs(a).max(), 1.0):
        raise ValueError(f"{name} must be symmetric, got {a.tolist()}")
    a -= 0.5 * asym
    if _dpotrf(a, lower=1)[1] != 0:  # Cholesky: the cheapest test of positive definiteness
        eig = np.linalg.eigvalsh(a)
        raise ValueError(f"{name} must be positive definite, got eigenvalues {eig.tolist()}")
    return a


def orientation_error(q_d: ArrayLike, q: ArrayLike) -> Array:
    """Full-angle rotation vector from ``q`` to ``q_d`` (world frame), the short way.

    :func:`sdsrm.manifolds.quat_rotation_vector`: ``2 log(s q_d * conj(q))`` with
    ``s = sign(q_d . q)``.

    Parameters
    ----------
    q_d, q : array, shape (4,)
        Unit quaternions ``(w, x, y, z)``.

    Returns
    -------
    array, shape (3,)
        Rotation vector (rad); its norm is at most pi.
    """
    q_d = _check_vec(q_d, 4, "q_d")
    q = _check_vec(q, 4, "q")
    return quat_rotation_vector(q_d, q)


class CartesianImpedanceController:
    """Cartesian impedance controller of the TCP with variable stiffness.

    Parameters
    ----------
    model : mujoco.MjModel
        A model from :func:`app.robot.panda.build_mujoco_model` (or any model with the same joint,
        actuator and site names).
    site : str
        The controlled site.
    damping_ratio : float
        ``zeta`` of the double-diagonalisation damping (1 = critical).
    null_stiffness : float
        ``K_n`` (Nm/rad) of the posture term towards ``q_null``.
    null_damping : float, optional
        ``D_n`` (Nm s/rad); default ``2 sqrt(K_n * 0.1)`` (critical for the 0.1 kg m^2 armature).
    q_null : array, shape (7,)
        Posture of the null-space term; default :data:`app.robot.panda.HOME_Q`.
    min_inverse_inertia : float
        Added to the diagonal of ``J M^-1 J^T`` (1/kg, 1/(kg m^2)): bounds the Cartesian inertia
        (and so the damping) near singularities.

    Notes
    -----
    :meth:`compute` needs the position- and velocity-dependent quantities of ``data``
    (``mj_step1`` or ``mj_forward`` just before). One call costs a Cholesky factorisation, a
    triangular inverse and one symmetric eigendecomposition of 6x6 matrices (LAPACK called
    directly) and a few small products: about 35 us on this machine.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        *,
        site: str = TCP_SITE,
        damping_ratio: float = 1.0,
        null_stiffness: float = 10.0,
        null_damping: float | None = None,
        q_null: ArrayLike = HOME_Q,
        min_inverse_inertia: float = 1e-6,
    ) -> None:
        self.model = model
        self.site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
        if self.site_id < 0:
            names = [model.site(i).name for i in range(model.nsite)]
            raise ValueError(f"site {site!r} not found; available: {names}")
        dofs, qposs, acts = [], [], []
        for name in ARM_JOINT_NAMES:
            jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            aid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
            if jid < 0 or aid < 0:
                raise ValueError(f"model lacks joint or actuator {name!r} (needs {list(ARM_JOINT_NAMES)})")
            dofs.append(int(model.jnt_dofadr[jid]))
            qposs.append(int(model.jnt_qposadr[jid]))
            acts.append(aid)
        self.dof_ids = np.array(dofs)
        self.qpos_ids = np.array(qposs)
        self.actuator_ids = np.array(acts)
        self._dof_slice = _as_slice(self.dof_ids)
        self._qpos_slice = _as_slice(self.qpos_ids)
        self._act_slice = _as_slice(self.actuator_ids)
        rng = model.actuator_ctrlrange[self.actuator_ids]
        self.tau_min: Array = rng[:, 0].copy()
        self.tau_max: Array = rng[:, 1].copy()

        if damping_ratio <= 0.0:
            raise ValueError(f"damping_ratio must be positive, got {damping_ratio}")
        if null_stiffness < 0.0:
            raise ValueError(f"null_stiffness must be >= 0, got {null_stiffness}")
        self.damping_ratio = float(damping_ratio)
        self.null_stiffness = float(null_stiffness)
        self.null_damping = float(2.0 * np.sqrt(null_stiffness * 0.1) if null_damping is None else null_damping)
        self.min_inverse_inertia = float(min_inverse_inertia)
        self.q_null: Array = _check_vec(q_null, 7, "q_null").copy()

        nv = model.nv
        self._J = np.zeros((6, nv))
        self._jacp = self._J[:3]  # row views: contiguous, so mj_jacSite writes into _J directly
        self._jacr = self._J[3:]
        self._MinvJt = np.zeros((6, nv))  # rows: M^-1 J_i^T
        self._quat = np.zeros(4)
        self._K = np.zeros((6, 6))
        self._e = np.zeros(6)
        self._xdot_d = np.zeros(6)
        self.tau: Array = np.zeros(7)
        """Last commanded arm torque (Nm), shape (7,), after clipping."""
        self.error: Array = np.zeros(6)
        """Last pose error ``[p_d - p, e_o]`` (m, rad), shape (6,)."""
        self.damping: Array = np.zeros((6, 6))
        """Last Cartesian damping ``D`` (N s/m, Nm s/rad), shape (6, 6)."""

        self.p_d: Array = np.zeros(3)
        self.q_d: Array = np.array([1.0, 0.0, 0.0, 0.0])
        self.v_d: Array = self._xdot_d[:3]
        self.w_d: Array = self._xdot_d[3:]
        self.set_stiffness(*RUNTIME.goal_stiffness)

    # ------------------------------------------------------------------ configuration
    def set_target(
        self,
        p_d: ArrayLike,
        q_d: ArrayLike,
        v_d: ArrayLike | None = None,
        w_d: ArrayLike | None = None,
        K_p: ArrayLike | None = None,
        K_o: ArrayLike | None = None,
    ) -> None:
        """Set the desired TCP pose and twist (world frame), and optionally the stiffness.

        Everything is validated before anything changes: on ValueError the previous target and
        stiffness stay active.

        Parameters
        ----------
        p_d : array, shape (3,)
            Position (m).
        q_d : array, shape (4,)
            Unit quaternion ``(w, x, y, z)`` (norm within ``RUNTIME.unit_norm_tolerance`` of 1,
            :mod:`app.robot.defaults`); renormalised.
        v_d, w_d : array, shape (3,), optional
            Linear (m/s) and angular (rad/s) velocity feed-forward; default zero.
        K_p, K_o : float or array, shape (3, 3), optional
            See :meth:`set_stiffness`; ``None`` keeps the current value.
        """
        p = _check_vec(p_d, 3, "p_d")
        q = _check_vec(q_d, 4, "q_d")
        n = math.sqrt(float(q @ q))
        if abs(n - 1.0) > RUNTIME.unit_norm_tolerance:
            raise ValueError(f"q_d must be a unit quaternion (w, x, y, z), got norm {n:.6g}")
        v = None if v_d is None else _check_vec(v_d, 3, "v_d")
        w = None if w_d is None else _check_vec(w_d, 3, "w_d")
        kp = None if K_p is None else check_stiffness(K_p, "K_p")
        ko = None if K_o is None else check_stiffness(K_o, "K_o")
        self.p_d[:] = p
        self.q_d[:] = q / n
        self.v_d[:] = 0.0 if v is None else v
        self.w_d[:] = 0.0 if w is None else w
        if kp is not None:
            self._K[:3, :3] = kp
        if ko is not None:
            self._K[3:, 3:] = ko

    def set_stiffness(self, K_p: ArrayLike, K_o: ArrayLike) -> None:
        """Set the stiffness; may be called every control step (variable impedance).

        Parameters
        ----------
        K_p : float or array, shape (3, 3)
            Translational stiffness (N/m), SPD.
        K_o : float or array, shape (3, 3)
            Rotational stiffness (Nm/rad of the full rotation angle), SPD.
        """
        kp = check_stiffness(K_p, "K_p")
        self._K[3:, 3:] = check_stiffness(K_o, "K_o")
        self._K[:3, :3] = kp

    @property
    def K_p(self) -> Array:
        """Current translational stiffness (N/m), shape (3, 3) (a copy)."""
        return self._K[:3, :3].copy()

    @property
    def K_o(self) -> Array:
        """Current rotational stiffness (Nm/rad), shape (3, 3) (a copy)."""
        return self._K[3:, 3:].copy()

    def set_null_posture(self, q_null: ArrayLike) -> None:
        """Set the posture of the null-space term, shape (7,) (rad)."""
        self.q_null[:] = _check_vec(q_null, 7, "q_null")

    # ------------------------------------------------------------------ control law
    def compute(self, data: mujoco.MjData) -> Array:
        """Arm torques for the current state; also writes them to ``data.ctrl``.

        Parameters
        ----------
        data : mujoco.MjData
            State after ``mj_step1`` (or ``mj_forward``).

        Returns
        -------
        array, shape (7,)
            Clipped joint torques (Nm); the same array as :attr:`tau` (overwritten next call).
        """
        m = self.model
        J, X = self._J, self._MinvJt
        mujoco.mj_jacSite(m, data, self._jacp, self._jacr, self.site_id)
        mujoco.mj_solveM(m, data, X, J)
        lam_inv = J @ X.T  # J M^-1 J^T, (6, 6)
        lam_inv.flat[::7] += self.min_inverse_inertia  # bounds Lambda at singularities

        # Lambda^-1 = C C^T, so Lambda = L L^T with L = C^-T (LAPACK directly: numpy's wrappers
        # cost more than the 6x6 maths).
        C, info = _dpotrf(lam_inv, lower=1)
        if info != 0:
            raise FloatingPointError(f"J M^-1 J^T is not positive definite (LAPACK info {info})")
        Ci, _ = _dtrtri(C, lower=1)
        # K = Q K0 Q^T and Lambda = Q Q^T with Q = L V, V the eigenvectors of L^-1 K L^-T.
        k0, V, _ = _dsyev(C.T @ self._K @ C)
        np.maximum(k0, 0.0, out=k0)
        Q = Ci.T @ V
        D = (Q * (2.0 * self.damping_ratio * np.sqrt(k0))) @ Q.T

        # Pose error and twist of the site.
        e = self._e
        e[:3] = self.p_d - data.site_xpos[self.site_id]
        mujoco.mju_mat2Quat(self._quat, data.site_xmat[self.site_id])
        e[3:] = quat_rotation_vector(self.q_d, self._quat)
        qvel = data.qvel
        F = self._K @ e + D @ (self._xdot_d - J @ qvel)

        dofs = self._dof_slice
        Ja = J[:, dofs]
        tau0 = self.null_stiffness * (self.q_null - data.qpos[self._qpos_slice]) - self.null_damping * qvel[dofs]
        Lam = Ci.T @ Ci
        tau_null = tau0 - Ja.T @ (Lam @ (X[:, dofs] @ tau0))
        tau = Ja.T @ F + tau_null + data.qfrc_bias[dofs]
        np.minimum(tau, self.tau_max, out=tau)
        np.maximum(tau, self.tau_min, out=self.tau)
        data.ctrl[self._act_slice] = self.tau
        self.error[:] = e
        self.damping[:] = D
        return self.tau


def _as_slice(ids: NDArray[np.int_]) -> slice | NDArray[np.int_]:
    """A slice for contiguous ids (a view, no copy in the loop), else the index array."""
    if np.all(np.diff(ids) == 1):
        return slice(int(ids[0]), int(ids[-1]) + 1)
    return ids


def _check_vec(v: ArrayLike, n: int, name: str) -> Array:
    a = np.asarray(v, dtype=float)
    if a.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"{name} must be finite, got {a.tolist()}")
    return a
