"""Euclidean space R^n: exp is addition, log is subtraction, transport is the identity."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from .base import Array, Manifold


class Euclidean(Manifold):
    """The Euclidean space ``R^n``; points and tangent vectors have shape ``(..., n)``."""

    spec_type = "Euclidean"

    def __init__(self, n: int) -> None:
        if int(n) < 1:
            raise ValueError(f"Euclidean dimension must be >= 1, got {n}")
        self.n = int(n)
        self.dim = self.n
        self.point_shape = (self.n,)

    def exp(self, base: ArrayLike, v: ArrayLike) -> Array:
        return np.asarray(base, dtype=float) + np.asarray(v, dtype=float)

    def log(self, base: ArrayLike, x: ArrayLike) -> Array:
        return np.asarray(x, dtype=float) - np.asarray(base, dtype=float)

    def transport(self, src: ArrayLike, dst: ArrayLike, v: ArrayLike) -> Array:
        shape = np.broadcast_shapes(np.shape(src), np.shape(dst), np.shape(v))
        return np.broadcast_to(np.asarray(v, dtype=float), shape).copy()

    def inner(self, base: ArrayLike, u: ArrayLike, v: ArrayLike) -> Array:
        return np.sum(np.asarray(u, dtype=float) * np.asarray(v, dtype=float), axis=-1)

    def dist(self, x: ArrayLike, y: ArrayLike) -> Array:
        return np.linalg.norm(np.asarray(y, dtype=float) - np.asarray(x, dtype=float), axis=-1)

    def to_coords(self, base: ArrayLike, v: ArrayLike) -> Array:
        shape = np.broadcast_shapes(np.shape(base), np.shape(v))
        return np.broadcast_to(np.asarray(v, dtype=float), shape).copy()

    def from_coords(self, base: ArrayLike, c: ArrayLike) -> Array:
        return self.to_coords(base, c)

    def violation(self, x: ArrayLike) -> Array:
        x = np.asarray(x, dtype=float)
        return np.where(np.all(np.isfinite(x), axis=-1), 0.0, np.inf)

    def point_violation(self, x: Array) -> float:
        if x.ndim == 1 and math.isfinite(sum(x.tolist())):
            return 0.0
        return float(np.where(np.all(np.isfinite(x)), 0.0, np.inf))  # the sum may overflow

    def identity(self) -> Array:
        return np.zeros(self.n)

    def to_spec(self) -> dict[str, object]:
        return {"type": self.spec_type, "n": self.n}

    @classmethod
    def _from_spec_fields(cls, spec: dict[str, object]) -> Manifold:
        return cls(cls._spec_size(spec))

    def __repr__(self) -> str:
        return f"Euclidean({self.n})"
