"""The unit sphere S^n embedded in R^(n+1).

Tangent vectors at ``x`` are ambient vectors orthogonal to ``x``. Coordinates use the
orthonormal basis given by the columns of a reflection that maps the north pole
``e_n = (0, ..., 0, 1)`` to ``x`` (see :meth:`Sphere.basis`).
"""

from __future__ import annotations

import math
import operator

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .base import Array, Manifold


def _sinc(t: Array) -> Array:
    """``sin(t) / t`` with the limit 1 at 0 (NaN stays NaN)."""
    return np.divide(np.sin(t), t, out=np.ones_like(t), where=t != 0.0)


def _norm(v: Array) -> Array:
    """Euclidean norm over the last axis, keepdims (``np.linalg.norm`` is slower)."""
    return np.sqrt(np.einsum("...i,...i->...", v, v))[..., None]


class Sphere(Manifold):
    """The unit sphere ``S^n`` embedded in ``R^(n+1)``; points have shape ``(..., n+1)``.

    ``Log_x`` is undefined at the antipode ``-x``; there it returns the zero vector (callers
    that may meet antipodal points check for them; :class:`sdsrm.SDSRM` raises).
    """

    default_atol = 1e-6  # unit norm to 1e-6: round-off of data from elsewhere passes
    #: Samples of demonstrations and goals whose norm is within this of 1 are renormalised
    #: (:meth:`input_problem`); sensors and files round more coarsely than computations.
    input_atol = 1e-3
    spec_type = "Sphere"

    def __init__(self, n: int) -> None:
        if int(n) < 1:
            raise ValueError(f"sphere dimension must be >= 1, got {n}")
        self.n = int(n)
        self.dim = self.n
        self.point_shape = (self.n + 1,)

    # ---------------------------------------------------------------------------- maps
    def exp(self, base: ArrayLike, v: ArrayLike) -> Array:
        x = np.asarray(base, dtype=float)
        v = np.asarray(v, dtype=float)
        t = _norm(v)
        out = x * np.cos(t) + v * _sinc(t)
        # Renormalise to remove round-off; exact points stay unit norm to 1e-16.
        return out / _norm(out)

    def log(self, base: ArrayLike, x: ArrayLike) -> Array:
        b = np.asarray(base, dtype=float)
        x = np.asarray(x, dtype=float)
        c = np.clip(np.einsum("...i,...i->...", b, x)[..., None], -1.0, 1.0)
        u = x - c * b
        s = _norm(u)
        # atan2 is accurate for small and large angles, unlike arccos.
        t = np.arctan2(s, c)
        return u * np.divide(t, s, out=np.ones_like(s), where=s > 1e-300)

    def transport(self, src: ArrayLike, dst: ArrayLike, v: ArrayLike) -> Array:
        x = np.asarray(src, dtype=float)
        y = np.asarray(dst, dtype=float)
        v = np.asarray(v, dtype=float)
        # Closed form of transport along the minimising geodesic (undefined for y = -x).
        coef = np.sum(y * v, axis=-1, keepdims=True) / (1.0 + np.sum(x * y, axis=-1, keepdims=True))
        return v - coef * (x + y)

    def inner(self, base: ArrayLike, u: ArrayLike, v: ArrayLike) -> Array:
        return np.sum(np.asarray(u, dtype=float) * np.asarray(v, dtype=float), axis=-1)

    def dist(self, x: ArrayLike, y: ArrayLike) -> Array:
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        c = np.sum(x * y, axis=-1)
        s = np.linalg.norm(y - c[..., None] * x, axis=-1)
        return np.arctan2(s, c)

    # --------------------------------------------------------------------- coordinates
    def basis(self, x: ArrayLike) -> Array:
        """Orthonormal basis of ``T_x S^n``.

        The columns of ``-(I - 2 w w^T)`` with ``w = (x + e_n)/|x + e_n|`` (this maps ``e_n``
        to ``x``) for points in the northern half, and of ``I - 2 w w^T`` with
        ``w = (x - e_n)/|x - e_n|`` in the southern half, so it is defined everywhere.

        Parameters
        ----------
        x : array, shape (..., n+1)

        Returns
        -------
        array, shape (..., n+1, n)
        """
        x = np.asarray(x, dtype=float)
        north = np.zeros(self.n + 1)
        north[-1] = 1.0
        upper = (x[..., -1] >= 0.0)[..., None]
        w = np.where(upper, x + north, x - north)
        w = w / np.linalg.norm(w, axis=-1, keepdims=True)
        eye = np.eye(self.n + 1)
        h = eye - 2.0 * w[..., :, None] * w[..., None, :]
        h = np.where(upper[..., None], -h, h)
        return h[..., :, : self.n]

    def to_coords(self, base: ArrayLike, v: ArrayLike) -> Array:
        return np.einsum("...ij,...i->...j", self.basis(base), np.asarray(v, dtype=float))

    def from_coords(self, base: ArrayLike, c: ArrayLike) -> Array:
        return np.einsum("...ij,...j->...i", self.basis(base), np.asarray(c, dtype=float))

    def near_cut_locus(self, base: ArrayLike, x: ArrayLike, margin: float) -> NDArray[np.bool_]:
        """Whether the angle between ``x`` and ``base`` exceeds ``pi - margin`` (the antipode,
        where :meth:`log` returns zero, included; false for NaN); shape ``(...)``."""
        cos_limit = math.cos(math.pi - margin)
        if type(x) is np.ndarray and type(base) is np.ndarray and x.ndim == 1 and base.ndim == 1:
            # One point (a model's reproduction loop): Python floats.
            xl, bl = x.tolist(), base.tolist()
            dot = sum(map(operator.mul, xl, bl))
            return np.array(
                dot < cos_limit * math.sqrt(sum(map(operator.mul, xl, xl)) * sum(map(operator.mul, bl, bl)))
            )
        x = np.asarray(x, dtype=float)
        b = np.asarray(base, dtype=float)
        dot = np.einsum("...i,...i->...", x, b)
        norms = np.sqrt(np.einsum("...i,...i->...", x, x) * np.einsum("...i,...i->...", b, b))
        return dot < cos_limit * norms

    # ------------------------------------------------------------------------- checks
    def violation(self, x: ArrayLike) -> Array:
        x = np.asarray(x, dtype=float)
        err = np.abs(np.linalg.norm(x, axis=-1) - 1.0)
        return np.where(np.all(np.isfinite(x), axis=-1), err, np.inf)

    def point_violation(self, x: Array) -> float:
        if x.ndim == 1:
            norm = math.hypot(*x.tolist())  # inf for inf, NaN for NaN
            return abs(norm - 1.0) if math.isfinite(norm) else math.inf
        return float(self.violation(x))

    def input_problem(self, x: Array) -> tuple[int, str] | None:
        norms = np.linalg.norm(x, axis=-1)
        off = np.abs(norms - 1.0) > self.input_atol
        if not off.any():
            return None
        j = int(np.argmax(off))
        return j, f"has norm {norms[j]:.6g}; {self!r} expects unit norm (within {self.input_atol:g})"

    def describe_violation(self, x: ArrayLike) -> str:
        return f"norm {float(np.linalg.norm(x)):.9g}; expected 1 within {self.default_atol:g}"

    def projection(self, x: ArrayLike) -> Array:
        x = np.asarray(x, dtype=float)
        return x / np.linalg.norm(x, axis=-1, keepdims=True)

    def identity(self) -> Array:
        north = np.zeros(self.n + 1)
        north[-1] = 1.0
        return north

    def to_spec(self) -> dict[str, object]:
        return {"type": self.spec_type, "n": self.n}

    @classmethod
    def _from_spec_fields(cls, spec: dict[str, object]) -> Manifold:
        return cls(cls._spec_size(spec))

    def __repr__(self) -> str:
        return f"Sphere({self.n})"
