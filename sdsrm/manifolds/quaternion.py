"""Unit quaternions, scalar first ``(w, x, y, z)``, as the manifold S^3.

Tangent coordinates at ``g`` are 3-vectors ``omega`` with (the authors' convention)

``Exp_g(omega) = exp(omega) * g`` and ``Log_g(q) = log(q * conj(g))``,

where ``exp(omega) = (cos|omega|, sin|omega| omega/|omega|)``: the **half angle**, so the
rotation angle of ``exp(omega)`` is ``2 |omega|``. The ambient tangent vector of ``omega``
at ``g`` is the 4-vector ``(0, omega) * g``; with it, every map agrees with :class:`Sphere`
(3) and the distance is ``arccos(q . g)``.

``q`` and ``-q`` are one rotation but different points of S^3: ``Log_g(-q)`` is the long way
round. The rule, applied by :class:`sdsrm.SDSRM` and :class:`sdsrm.skill.PoseSkill` wherever a
quaternion enters the model: the representative nearest the goal
(:meth:`UnitQuaternion.canonical`, ``q . g >= 0``) for starts, measured orientations, the
points of :meth:`~sdsrm.SDSRM.velocity` and :meth:`~sdsrm.SDSRM.step`, and a new goal (on the
side of the training goal); a start at ``-g`` is the goal. Demonstrations are made
sign-continuous (:func:`quat_continuous`, :meth:`UnitQuaternion.make_continuous`) and each is taken, as a
whole, in the hemisphere of the goal, so a demonstration that turns further than 180 degrees
keeps its way round; reproductions always take the short way (at most 180 degrees).

Speed: the reproduction loop calls these maps on one point at a time, where each numpy call
costs about a microsecond. So :func:`quat_multiply`, :func:`quat_exp`, :func:`quat_log` and
:meth:`UnitQuaternion.log_coords` / :meth:`~UnitQuaternion.exp_coords` compute single points
(1-D arrays) with Python floats (the ``_*_1`` helpers, the same formulas), and batches with a
few whole-array numpy calls.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Sequence
from typing import TypeGuard

import numpy as np
from numpy.typing import ArrayLike

from .base import Array, Manifold
from .sphere import Sphere, _norm, _sinc

Floats = Sequence[float]  # one point as Python floats (``ndarray.tolist()``)
Quat = tuple[float, float, float, float]
Vec3 = tuple[float, float, float]


def _hamilton_tensor() -> Array:
    """``T`` of shape (4, 4, 4) with ``(p * q)_k = sum_ij T[k, i, j] p_i q_j``."""
    t = np.zeros((4, 4, 4))
    # (k, i, j, sign) of each term of the Hamilton product
    terms = [
        (0, 0, 0, 1), (0, 1, 1, -1), (0, 2, 2, -1), (0, 3, 3, -1),
        (1, 0, 1, 1), (1, 1, 0, 1), (1, 2, 3, 1), (1, 3, 2, -1),
        (2, 0, 2, 1), (2, 1, 3, -1), (2, 2, 0, 1), (2, 3, 1, 1),
        (3, 0, 3, 1), (3, 1, 2, 1), (3, 2, 1, -1), (3, 3, 0, 1),
    ]  # fmt: skip
    for k, i, j, sign in terms:
        t[k, i, j] = sign
    return t


#: ``p @ _LEFT`` is the matrix ``L(p)`` (flattened, row-major) with ``p * q = L(p) q``; (4, 16).
_LEFT = np.ascontiguousarray(np.transpose(_hamilton_tensor(), (1, 0, 2)).reshape(4, 16))
#: Up to this many input numbers, :func:`quat_multiply` goes through ``L(p)`` (few numpy calls);
#: above, through the component formulas (fewer flops). Both cost the same around here.
_SMALL_BATCH = 12288
_CONJ = np.array([1.0, -1.0, -1.0, -1.0])
#: The pure quaternions ``(0, e_i)``, shape (3, 4).
_PURE = np.eye(4)[1:]
#: Below this ``|v|`` the log uses its limit ``v`` (``t/s`` could overflow for denormal ``s``).
_TINY = 1e-300


def _is_single(a: object, size: int) -> TypeGuard[Array]:
    """Whether ``a`` is one float array of shape ``(size,)`` (the Python-float fast path)."""
    return type(a) is np.ndarray and a.shape == (size,) and a.dtype == np.float64


# ------------------------------------------------------------- single points, Python floats
def _mul_1(p: Floats, q: Floats) -> Quat:
    """Hamilton product of two quaternions given as Python floats."""
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    return (
        pw * qw - px * qx - py * qy - pz * qz,
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
    )


def _exp_1(omega: Floats) -> Quat:
    """:func:`quat_exp` of one 3-vector given as floats."""
    a, b, c = omega
    t = math.sqrt(a * a + b * b + c * c)
    if not t < math.inf:  # NaN or inf: NaN like numpy (math.sin(inf) would raise)
        return (math.nan,) * 4
    k = math.sin(t) / t if t > 0.0 else 1.0
    return (math.cos(t), a * k, b * k, c * k)


def _log_1(q: Floats) -> Vec3:
    """:func:`quat_log` of one quaternion given as floats."""
    w, a, b, c = q
    s = math.sqrt(a * a + b * b + c * c)
    k = math.atan2(s, w) / s if s > _TINY else 1.0
    return (a * k, b * k, c * k)


def _normalized_1(q: Floats) -> Quat:
    """``q / |q|`` for one quaternion as Python floats (NaN for zero, like numpy)."""
    w, a, b, c = q
    n = math.sqrt(w * w + a * a + b * b + c * c)
    k = 1.0 / n if n > 0.0 else math.nan
    return (w * k, a * k, b * k, c * k)


# --------------------------------------------------------------------- batched, numpy
def quat_multiply(p: ArrayLike, q: ArrayLike) -> Array:
    """Hamilton product ``p * q`` of quaternions ``(w, x, y, z)``; shape ``(..., 4)``.

    ``p`` and ``q`` broadcast against each other.
    """
    if _is_single(p, 4) and _is_single(q, 4):
        return np.array(_mul_1(p.tolist(), q.tolist()))
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    if p.size + q.size <= _SMALL_BATCH:
        left = (p @ _LEFT).reshape(*p.shape[:-1], 4, 4)
        return np.einsum("...kj,...j->...k", left, q)
    pw, px, py, pz = np.ascontiguousarray(np.moveaxis(p, -1, 0))
    qw, qx, qy, qz = np.ascontiguousarray(np.moveaxis(q, -1, 0))
    out = np.empty(np.broadcast_shapes(p.shape, q.shape))
    out[..., 0] = pw * qw - px * qx - py * qy - pz * qz
    out[..., 1] = pw * qx + px * qw + py * qz - pz * qy
    out[..., 2] = pw * qy - px * qz + py * qw + pz * qx
    out[..., 3] = pw * qz + px * qy - py * qx + pz * qw
    return out


def quat_conjugate(q: ArrayLike) -> Array:
    """Conjugate ``(w, -x, -y, -z)``; shape ``(..., 4)`` (a new array)."""
    return np.asarray(q, dtype=float) * _CONJ


def quat_exp(omega: ArrayLike) -> Array:
    """``exp((0, omega))`` as a unit quaternion; ``omega`` shape ``(..., 3)`` -> ``(..., 4)``."""
    if _is_single(omega, 3):
        return np.array(_exp_1(omega.tolist()))
    omega = np.asarray(omega, dtype=float)
    t = _norm(omega)
    return np.concatenate([np.cos(t), omega * _sinc(t)], axis=-1)


def quat_log(q: ArrayLike) -> Array:
    """Logarithm of a unit quaternion, ``arccos(w) v/|v|``; shape ``(..., 4)`` -> ``(..., 3)``.

    Uses ``atan2(|v|, w)``, which equals ``arccos(w)`` on unit quaternions and is accurate near
    the identity. Returns zero for ``|v| = 0`` (also at ``-1``, where the log is undefined).
    """
    if _is_single(q, 4):
        return np.array(_log_1(q.tolist()))
    q = np.asarray(q, dtype=float)
    v = q[..., 1:]
    s = _norm(v)
    t = np.arctan2(s, q[..., :1])
    return v * np.divide(t, s, out=np.ones_like(s), where=s > _TINY)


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


def quat_continuous(q: ArrayLike, previous: ArrayLike | None = None) -> Array:
    """A quaternion sequence made sign-continuous: ``q_t . q_{t+1} >= 0``.

    Parameters
    ----------
    q : array, shape (L, 4) or (4,)
        Quaternions ``(w, x, y, z)`` in time order; one quaternion as shape ``(4,)``.
    previous : array, shape (4,), optional
        The sample before ``q_0`` (a stream's last one): ``q_0`` is then taken nearest it;
        without it ``q_0`` is kept.

    Returns
    -------
    array, same shape as ``q``
        A copy in which every ``q_{t+1}`` with ``q_t . q_{t+1} < 0`` is negated (relative to the
        already-corrected ``q_t``).
    """
    q = np.array(q, dtype=float, copy=True)
    if q.ndim not in (1, 2) or q.shape[-1] != 4:
        raise ValueError(f"quaternions must have shape (L, 4) or (4,), got {q.shape}")
    seq = q.reshape(-1, 4)
    dots = np.sum(seq[1:] * seq[:-1], axis=1)
    first = -1.0 if previous is not None and float(np.dot(seq[0], np.asarray(previous, dtype=float))) < 0.0 else 1.0
    # The sign of sample t relative to sample 0 is the parity of the sign changes before it.
    flips = first * np.concatenate([[1.0], np.cumprod(np.where(dots < 0.0, -1.0, 1.0))])
    return (seq * flips[:, None]).reshape(q.shape)


class UnitQuaternion(Sphere):
    """Unit quaternions ``(w, x, y, z)``; points ``(..., 4)``, coordinates ``(..., 3)``.

    See the module docstring for the tangent-space convention (half angle, right
    trivialisation ``Log_g(q) = log(q * conj(g))``).
    """

    spec_type = "UnitQuaternion"

    def __init__(self) -> None:
        super().__init__(3)

    def to_spec(self) -> dict[str, object]:
        return {"type": self.spec_type}

    @classmethod
    def _from_spec_fields(cls, spec: dict[str, object]) -> Manifold:
        return cls()

    def basis(self, x: ArrayLike) -> Array:
        """Orthonormal basis ``(0, e_i) * x`` of ``T_x S^3``; shape ``(..., 4, 3)``."""
        x = np.asarray(x, dtype=float)
        cols = quat_multiply(_PURE, x[..., None, :])  # (..., 3, 4)
        return np.swapaxes(cols, -1, -2)

    def to_coords(self, base: ArrayLike, v: ArrayLike) -> Array:
        return quat_multiply(v, quat_conjugate(base))[..., 1:]

    def from_coords(self, base: ArrayLike, c: ArrayLike) -> Array:
        c = np.asarray(c, dtype=float)
        pure = np.concatenate([np.zeros((*c.shape[:-1], 1)), c], axis=-1)
        return quat_multiply(pure, base)

    def log_coords(self, base: ArrayLike, x: ArrayLike) -> Array:
        """``log(x * conj(base))``; shape ``(..., 3)``."""
        if _is_single(base, 4) and _is_single(x, 4):
            gw, gx, gy, gz = base.tolist()
            return np.array(_log_1(_mul_1(x.tolist(), (gw, -gx, -gy, -gz))))
        return quat_log(quat_multiply(x, quat_conjugate(base)))

    def exp_coords(self, base: ArrayLike, c: ArrayLike) -> Array:
        """``exp(c) * base``, renormalised; shape ``(..., 4)``."""
        if _is_single(base, 4) and _is_single(c, 3):
            return np.array(_normalized_1(_mul_1(_exp_1(c.tolist()), base.tolist())))
        q = quat_multiply(quat_exp(c), base)
        return q / _norm(q)

    def canonical(self, base: ArrayLike, x: ArrayLike) -> Array:
        """``x`` or ``-x``, whichever is nearer ``base`` (``x . base >= 0``): the same rotation."""
        if type(x) is np.ndarray and type(base) is np.ndarray and x.ndim == 1 and base.ndim == 1 and x.size == 4:
            return -x if sum(map(operator.mul, x.tolist(), base.tolist())) < 0.0 else x
        x = np.asarray(x, dtype=float)
        dot = np.einsum("...i,...i->...", x, np.asarray(base, dtype=float))
        return np.where((dot < 0.0)[..., None], -x, x)

    def make_continuous(self, X: ArrayLike, reference: ArrayLike | None = None) -> Array:
        """:func:`quat_continuous` of ``X`` (shape ``(L, 4)``), then negated as a whole if its
        last sample is on the far side of ``reference`` (``q_L . reference < 0``)."""
        q = quat_continuous(X)
        if q.ndim != 2:
            raise ValueError(f"a quaternion trajectory must have shape (L, 4), got {q.shape}")
        if reference is not None and float(np.dot(q[-1], np.asarray(reference, dtype=float))) < 0.0:
            q = -q
        return q

    def identity(self) -> Array:
        return np.array([1.0, 0.0, 0.0, 0.0])

    def __repr__(self) -> str:
        return "UnitQuaternion()"


# ------------------------------------------------------- rotations built on the maps above
def quat_from_rotvec(rotvec: ArrayLike) -> Array:
    """Unit quaternions of full-angle rotation vectors (``angle * axis``, rad).

    ``exp(rotvec / 2)``: the half angle of the module's convention.

    Parameters
    ----------
    rotvec : array, shape (..., 3)

    Returns
    -------
    array, shape (..., 4)
    """
    return quat_exp(0.5 * np.asarray(rotvec, dtype=float))


def quat_from_axis_angle(axis: ArrayLike, angle: ArrayLike) -> Array:
    """Unit quaternions ``(cos(angle / 2), sin(angle / 2) axis / |axis|)``.

    Parameters
    ----------
    axis : array, shape (..., 3)
        Rotation axes, any non-zero length.
    angle : float or array, shape (...)
        Rotation angles (rad), broadcast against the axes.

    Returns
    -------
    array, shape (..., 4)

    Raises
    ------
    ValueError
        If an axis has zero length (or is not finite).
    """
    axis = np.asarray(axis, dtype=float)
    if axis.shape[-1:] != (3,):
        raise ValueError(f"axis must have shape (..., 3), got {axis.shape}")
    length = np.linalg.norm(axis, axis=-1, keepdims=True)
    if not np.all(np.isfinite(length) & (length > 0.0)):
        raise ValueError("axis must be a finite, non-zero 3-vector")
    half = 0.5 * np.asarray(angle, dtype=float)[..., None]
    shape = np.broadcast_shapes(half.shape[:-1], axis.shape[:-1])
    w = np.broadcast_to(np.cos(half), (*shape, 1))
    xyz = np.broadcast_to(np.sin(half) * (axis / length), (*shape, 3))
    return np.concatenate([w, xyz], axis=-1)


def quat_angle(a: ArrayLike, b: ArrayLike) -> Array:
    """Rotation angle (rad, in ``[0, pi]``) between the orientations ``a`` and ``b``.

    ``2 atan2(|vec(conj(a) b)|, |w(conj(a) b)|)``: accurate for tiny and large angles alike
    (``2 arccos(|a . b|)`` loses half the digits near zero), the same for ``q`` and ``-q``, and
    independent of the inputs' norms.

    Parameters
    ----------
    a, b : array, shape (..., 4)
        Quaternions ``(w, x, y, z)``, broadcast against each other.

    Returns
    -------
    array, shape (...)
    """
    if _is_single(a, 4) and _is_single(b, 4):
        aw, ax, ay, az = a.tolist()
        w, x, y, z = _mul_1((aw, -ax, -ay, -az), b.tolist())
        return np.asarray(2.0 * math.atan2(math.sqrt(x * x + y * y + z * z), abs(w)))
    rel = quat_multiply(quat_conjugate(a), b)
    return 2.0 * np.arctan2(np.linalg.norm(rel[..., 1:], axis=-1), np.abs(rel[..., 0]))


def quat_rotation_vector(a: ArrayLike, b: ArrayLike) -> Array:
    """Full-angle rotation vector (rad, base frame) of the rotation from ``b`` to ``a``, the short way.

    ``2 log(s a * conj(b))`` with ``s = ±1`` making the scalar part non-negative, so its norm
    is :func:`quat_angle` ``(a, b)``, at most pi.

    Parameters
    ----------
    a, b : array, shape (..., 4)
        Unit quaternions ``(w, x, y, z)``, broadcast against each other.

    Returns
    -------
    array, shape (..., 3)
    """
    if _is_single(a, 4) and _is_single(b, 4):
        bw, bx, by, bz = b.tolist()
        w, x, y, z = _mul_1(a.tolist(), (bw, -bx, -by, -bz))
        if w < 0.0:  # -a is the same rotation, nearer b
            w, x, y, z = -w, -x, -y, -z
        lx, ly, lz = _log_1((w, x, y, z))
        return np.array((2.0 * lx, 2.0 * ly, 2.0 * lz))
    rel = quat_multiply(a, quat_conjugate(b))
    rel = np.where(rel[..., :1] < 0.0, -rel, rel)
    return 2.0 * quat_log(rel)


def quat_slerp(a: ArrayLike, b: ArrayLike, s: ArrayLike) -> Array:
    """Spherical interpolation from ``a`` (``s = 0``) to ``b`` (``s = 1``) along the short arc.

    ``exp(s log(b' * conj(a))) * a`` with ``b' = ±b`` on the side of ``a``, renormalised; the
    inputs are normalised first.

    Parameters
    ----------
    a, b : array, shape (..., 4)
        Quaternions ``(w, x, y, z)``.
    s : float or array, shape (...)
        Fraction of the way, usually in ``[0, 1]``.

    Returns
    -------
    array, shape (..., 4)
        ``a`` (normalised) at ``s = 0``; the rotation of ``b`` at ``s = 1``.
    """
    a_arr: Array = np.asarray(a, dtype=float)
    b_arr: Array = np.asarray(b, dtype=float)
    a_unit: Array = a_arr / np.linalg.norm(a_arr, axis=-1, keepdims=True)
    b_unit: Array = b_arr / np.linalg.norm(b_arr, axis=-1, keepdims=True)
    b_near = np.where((np.einsum("...i,...i->...", a_unit, b_unit) < 0.0)[..., None], -b_unit, b_unit)
    step = np.asarray(s, dtype=float)[..., None] * quat_log(quat_multiply(b_near, quat_conjugate(a_unit)))
    q = quat_multiply(quat_exp(step), a_unit)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)
