"""Symmetric positive definite matrices with the affine-invariant metric.

``Exp_A(V) = A^1/2 expm(A^-1/2 V A^-1/2) A^1/2``, ``Log_A(B) = A^1/2 logm(A^-1/2 B A^-1/2) A^1/2``,
transport ``E V E^T`` with ``E = (B A^-1)^1/2`` (Pennec 2006). Matrix functions of symmetric
matrices go through ``eigh``: exact, symmetric and much faster than ``sqrtm``/``logm``.
Coordinates are the **Mandel vector** of the tangent matrix: the diagonal first, then
``sqrt(2)`` times each upper off-diagonal entry, row by row (for 2x2: ``[s11, s22, sqrt2 s12]``),
so that the Euclidean norm of the coordinates equals the Frobenius norm of the matrix.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from .base import Array, Manifold


def sym(a: ArrayLike) -> Array:
    """Symmetric part ``(A + A^T)/2``; shape ``(..., n, n)``."""
    a = np.asarray(a, dtype=float)
    return 0.5 * (a + np.swapaxes(a, -1, -2))


def sym_function(a: ArrayLike, f: Callable[[Array], Array]) -> Array:
    """Apply a scalar function to the eigenvalues of symmetric matrices.

    Parameters
    ----------
    a : array, shape (..., n, n)
        Symmetric matrices (only the lower triangle is read, as by ``eigh``).
    f : callable
        Elementwise function of the eigenvalues.

    Returns
    -------
    array, shape (..., n, n)
        ``U f(diag(w)) U^T``, exactly symmetric.
    """
    w, u = np.linalg.eigh(np.asarray(a, dtype=float))
    out = (u * f(w)[..., None, :]) @ np.swapaxes(u, -1, -2)
    return sym(out)


def _sqrt_and_invsqrt(a: Array) -> tuple[Array, Array]:
    w, u = np.linalg.eigh(a)
    ut = np.swapaxes(u, -1, -2)
    r = np.sqrt(w)
    return sym((u * r[..., None, :]) @ ut), sym((u / r[..., None, :]) @ ut)


def mandel(m: ArrayLike) -> Array:
    """Mandel vector of symmetric matrices; shape ``(..., n, n)`` -> ``(..., n(n+1)/2)``."""
    m = np.asarray(m, dtype=float)
    n = m.shape[-1]
    iu, ju = np.triu_indices(n, 1)
    diag = np.diagonal(m, axis1=-2, axis2=-1)
    return np.concatenate([diag, np.sqrt(2.0) * m[..., iu, ju]], axis=-1)


def mandel_inverse(v: ArrayLike, n: int | None = None) -> Array:
    """Symmetric matrices from Mandel vectors; shape ``(..., n(n+1)/2)`` -> ``(..., n, n)``."""
    v = np.asarray(v, dtype=float)
    d = v.shape[-1]
    if n is None:
        n = int(round((np.sqrt(8 * d + 1) - 1) / 2))
    if n * (n + 1) // 2 != d:
        raise ValueError(f"a Mandel vector of length {d} does not match any n x n matrix")
    out = np.zeros((*v.shape[:-1], n, n))
    idx = np.arange(n)
    out[..., idx, idx] = v[..., :n]
    iu, ju = np.triu_indices(n, 1)
    off = v[..., n:] / np.sqrt(2.0)
    out[..., iu, ju] = off
    out[..., ju, iu] = off
    return out


#: Largest condition number of a point: beyond it, the maps' eigen-decompositions lose the
#: smallest eigenvalue to round-off and give NaN or indefinite matrices.
MAX_CONDITION = 1e12


class SPD(Manifold):
    """SPD(n) with the affine-invariant metric; points ``(..., n, n)``, coordinates Mandel."""

    default_atol = 1e-8
    spec_type = "SPD"

    def __init__(self, n: int) -> None:
        if int(n) < 1:
            raise ValueError(f"SPD matrix size must be >= 1, got {n}")
        self.n = int(n)
        self.dim = self.n * (self.n + 1) // 2
        self.point_shape = (self.n, self.n)

    def exp(self, base: ArrayLike, v: ArrayLike) -> Array:
        a = np.asarray(base, dtype=float)
        s, si = _sqrt_and_invsqrt(a)
        inner = sym_function(si @ np.asarray(v, dtype=float) @ si, np.exp)
        return sym(s @ inner @ s)

    def log(self, base: ArrayLike, x: ArrayLike) -> Array:
        a = np.asarray(base, dtype=float)
        s, si = _sqrt_and_invsqrt(a)
        inner = sym_function(si @ np.asarray(x, dtype=float) @ si, np.log)
        return sym(s @ inner @ s)

    def transport(self, src: ArrayLike, dst: ArrayLike, v: ArrayLike) -> Array:
        a = np.asarray(src, dtype=float)
        b = np.asarray(dst, dtype=float)
        s, si = _sqrt_and_invsqrt(a)
        # E = (B A^-1)^1/2 = A^1/2 (A^-1/2 B A^-1/2)^1/2 A^-1/2
        e = s @ sym_function(si @ b @ si, np.sqrt) @ si
        return sym(e @ np.asarray(v, dtype=float) @ np.swapaxes(e, -1, -2))

    def inner(self, base: ArrayLike, u: ArrayLike, v: ArrayLike) -> Array:
        a_inv = np.linalg.inv(np.asarray(base, dtype=float))
        return np.einsum("...ij,...ji->...", a_inv @ np.asarray(u, dtype=float), a_inv @ np.asarray(v, dtype=float))

    def dist(self, x: ArrayLike, y: ArrayLike) -> Array:
        _, si = _sqrt_and_invsqrt(np.asarray(x, dtype=float))
        w = np.linalg.eigvalsh(si @ np.asarray(y, dtype=float) @ si)
        return np.sqrt(np.sum(np.log(w) ** 2, axis=-1))

    def to_coords(self, base: ArrayLike, v: ArrayLike) -> Array:
        shape = np.broadcast_shapes(np.shape(base), np.shape(v))
        return mandel(np.broadcast_to(np.asarray(v, dtype=float), shape))

    def from_coords(self, base: ArrayLike, c: ArrayLike) -> Array:
        m = mandel_inverse(c, self.n)
        shape = np.broadcast_shapes(np.shape(base), m.shape)
        return np.broadcast_to(m, shape).copy()

    def violation(self, x: ArrayLike) -> Array:
        x = np.asarray(x, dtype=float)
        finite = np.all(np.isfinite(x), axis=(-1, -2))
        safe = np.where(finite[..., None, None], x, 0.0)
        scale = np.maximum(np.max(np.abs(safe), axis=(-1, -2)), 1e-300)
        asym = np.max(np.abs(safe - np.swapaxes(safe, -1, -2)), axis=(-1, -2)) / scale
        eig = np.linalg.eigvalsh(sym(safe))
        min_eig, max_eig = eig[..., 0], eig[..., -1]
        # A matrix that is not positive definite violates by its most negative eigenvalue (or 1
        # for a zero eigenvalue), however small; symmetry is judged relative to its size. So
        # does a numerically singular one: log and exp lose it (NaN) beyond MAX_CONDITION.
        pd = (min_eig > 0.0) & (min_eig >= max_eig / MAX_CONDITION)
        not_pd = np.where(pd, 0.0, 1.0 + np.abs(min_eig) / scale)
        return np.where(finite, np.maximum(asym, not_pd), np.inf)

    def describe_violation(self, x: ArrayLike) -> str:
        x = np.asarray(x, dtype=float)
        if not np.all(np.isfinite(x)):
            return "it contains NaN or inf"
        eig = np.linalg.eigvalsh(sym(x))
        asym = float(np.max(np.abs(x - x.T)))
        return (
            f"asymmetry {asym:.3g}, eigenvalues from {eig[0]:.3g} to {eig[-1]:.3g}; expected symmetric with "
            f"eigenvalues > 0 and a condition number up to {MAX_CONDITION:.0e}"
        )

    def input_problem(self, x: Array) -> tuple[int, str] | None:
        off = self.violation(x) > self.default_atol
        if not off.any():
            return None
        j = int(np.argmax(off))
        return j, f"is not symmetric positive definite ({self.describe_violation(x[j])})"

    def projection(self, x: ArrayLike) -> Array:
        return sym(x)

    def identity(self) -> Array:
        return np.eye(self.n)

    def to_spec(self) -> dict[str, object]:
        return {"type": self.spec_type, "n": self.n}

    @classmethod
    def _from_spec_fields(cls, spec: dict[str, object]) -> Manifold:
        return cls(cls._spec_size(spec))

    def __repr__(self) -> str:
        return f"SPD({self.n})"
