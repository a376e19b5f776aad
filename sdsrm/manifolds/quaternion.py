"""Unit quaternions, scalar first ``(w, x, y, z)``, as the manifold S^3.

Tangent coordinates at ``g`` are 3-vectors ``omega`` with (the authors' convention)

``Exp_g(omega) = exp(omega) * g`` and ``Log_g(q) = log(q * conj(g))``,

where ``exp(omega) = (cos|omega|, sin|omega| omega/|omega|)``: the **half angle**, so the
rotation angle of ``exp(omega)`` is ``2 |omega|``. The ambient tangent vector of ``omega``
at ``g`` is the 4-vector ``(0, omega) * g``; with it, every map agrees with :class:`Sphere`
(3) and the distance is ``arccos(q . g)``. ``q`` and ``-q`` are different points here (the
same rotation): make demonstrations sign-continuous first
(:func:`sdsrm.preprocess.make_quaternions_continuous`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .base import Array
from .sphere import Sphere


def quat_multiply(p: ArrayLike, q: ArrayLike) -> Array:
    """Hamilton product ``p * q`` of quaternions ``(w, x, y, z)``; shape ``(..., 4)``."""
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    pw, px, py, pz = np.moveaxis(p, -1, 0)
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ],
        axis=-1,
    )


def quat_conjugate(q: ArrayLike) -> Array:
    """Conjugate ``(w, -x, -y, -z)``; shape ``(..., 4)``."""
    q = np.array(q, dtype=float, copy=True)
    q[..., 1:] *= -1.0
    return q


def quat_exp(omega: ArrayLike) -> Array:
    """``exp((0, omega))`` as a unit quaternion; ``omega`` shape ``(..., 3)`` -> ``(..., 4)``."""
    omega = np.asarray(omega, dtype=float)
    t = np.linalg.norm(omega, axis=-1, keepdims=True)
    return np.concatenate([np.cos(t), omega * np.sinc(t / np.pi)], axis=-1)


def quat_log(q: ArrayLike) -> Array:
    """Logarithm of a unit quaternion, ``arccos(w) v/|v|``; shape ``(..., 4)`` -> ``(..., 3)``.

    Uses ``atan2(|v|, w)``, which equals ``arccos(w)`` on unit quaternions and is accurate near
    the identity. Returns zero for ``|v| = 0`` (also at ``-1``, where the log is undefined).
    """
    q = np.asarray(q, dtype=float)
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    t = np.arctan2(s, q[..., :1])
    scale = np.where(s > 1e-300, t / np.where(s > 1e-300, s, 1.0), 1.0)
    return v * scale


def quat_from_matrix(rot: ArrayLike) -> Array:
    """Rotation matrices to unit quaternions ``(w, x, y, z)`` with ``w >= 0``.

    Parameters
    ----------
    rot : array, shape (..., 3, 3)

    Returns
    -------
    array, shape (..., 4)
    """
    from scipy.spatial.transform import Rotation

    rot = np.asarray(rot, dtype=float)
    xyzw = Rotation.from_matrix(rot.reshape(-1, 3, 3)).as_quat()
    q = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=-1)
    q = np.where(q[:, :1] < 0.0, -q, q)
    return q.reshape(*rot.shape[:-2], 4)


def quat_to_matrix(q: ArrayLike) -> Array:
    """Unit quaternions ``(w, x, y, z)`` to rotation matrices; shape ``(..., 4)`` -> ``(..., 3, 3)``."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = np.moveaxis(q / np.linalg.norm(q, axis=-1, keepdims=True), -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=-2,
    )


class UnitQuaternion(Sphere):
    """Unit quaternions ``(w, x, y, z)``; points ``(..., 4)``, coordinates ``(..., 3)``.

    See the module docstring for the tangent-space convention (half angle, right
    trivialisation ``Log_g(q) = log(q * conj(g))``).
    """

    def __init__(self) -> None:
        super().__init__(3)

    def basis(self, x: ArrayLike) -> Array:
        """Orthonormal basis ``(0, e_i) * x`` of ``T_x S^3``; shape ``(..., 4, 3)``."""
        x = np.asarray(x, dtype=float)
        pure = np.concatenate([np.zeros((3, 1)), np.eye(3)], axis=1)  # (3, 4)
        cols = quat_multiply(pure, x[..., None, :])  # (..., 3, 4)
        return np.swapaxes(cols, -1, -2)

    def to_coords(self, base: ArrayLike, v: ArrayLike) -> Array:
        return quat_multiply(v, quat_conjugate(base))[..., 1:]

    def from_coords(self, base: ArrayLike, c: ArrayLike) -> Array:
        c = np.asarray(c, dtype=float)
        pure = np.concatenate([np.zeros((*c.shape[:-1], 1)), c], axis=-1)
        return quat_multiply(pure, base)

    def log_coords(self, base: ArrayLike, x: ArrayLike) -> Array:
        return quat_log(quat_multiply(x, quat_conjugate(base)))

    def exp_coords(self, base: ArrayLike, c: ArrayLike) -> Array:
        q = quat_multiply(quat_exp(c), base)
        return q / np.linalg.norm(q, axis=-1, keepdims=True)

    def identity(self) -> Array:
        return np.array([1.0, 0.0, 0.0, 0.0])

    def __repr__(self) -> str:
        return "UnitQuaternion()"
