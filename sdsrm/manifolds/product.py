"""Products of manifolds, e.g. position x orientation ``Product(Euclidean(3), UnitQuaternion())``.

A point is the concatenation of the factors' flattened points (for position x orientation:
``(x, y, z, w, qx, qy, qz)``, shape ``(..., 7)``); tangent vectors likewise, and coordinates are
the concatenation of the factors' coordinates. Every map acts factor by factor, and the metric
is the sum of the factors' metrics.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from .base import Array, Manifold


class Product(Manifold):
    """The product of two or more manifolds; points have shape ``(..., sum of factor sizes)``."""

    def __init__(self, *factors: Manifold) -> None:
        if len(factors) < 2:
            raise ValueError(f"a product needs at least two manifolds, got {len(factors)}")
        for f in factors:
            if not isinstance(f, Manifold):
                raise TypeError(f"factors must be sdsrm manifolds, got {type(f).__name__}")
        self.factors = tuple(factors)
        self._sizes = [int(np.prod(f.point_shape)) for f in factors]
        self._point_split = np.cumsum(self._sizes)[:-1]
        self._coord_split = np.cumsum([f.dim for f in factors])[:-1]
        self.point_shape = (int(sum(self._sizes)),)
        self.dim = int(sum(f.dim for f in factors))
        self.default_atol = max(f.default_atol for f in factors)

    # ---------------------------------------------------------------------- plumbing
    def _split(self, x: ArrayLike) -> list[Array]:
        """Factor points (or tangent vectors) in their own shapes."""
        x = np.asarray(x, dtype=float)
        parts = np.split(x, self._point_split, axis=-1)
        return [p.reshape(*x.shape[:-1], *f.point_shape) for p, f in zip(parts, self.factors)]

    def _join(self, parts: list[Array]) -> Array:
        """Concatenate factor points (or tangent vectors), each flattened."""
        flat = []
        for p, f in zip(parts, self.factors):
            p = np.asarray(p, dtype=float)
            flat.append(p.reshape(*p.shape[: p.ndim - len(f.point_shape)], -1))
        return _concat(flat)

    def _map(self, fn: Callable[..., Array], *args: ArrayLike) -> list[Array]:
        """``fn`` (a Manifold method) applied factor by factor to the split arguments."""
        split = [self._split(a) for a in args]
        return [getattr(f, fn.__name__)(*(s[i] for s in split)) for i, f in enumerate(self.factors)]

    # ---------------------------------------------------------------------------- maps
    def exp(self, base: ArrayLike, v: ArrayLike) -> Array:
        return self._join(self._map(Manifold.exp, base, v))

    def log(self, base: ArrayLike, x: ArrayLike) -> Array:
        return self._join(self._map(Manifold.log, base, x))

    def transport(self, src: ArrayLike, dst: ArrayLike, v: ArrayLike) -> Array:
        return self._join(self._map(Manifold.transport, src, dst, v))

    def inner(self, base: ArrayLike, u: ArrayLike, v: ArrayLike) -> Array:
        return sum(self._map(Manifold.inner, base, u, v))

    def dist(self, x: ArrayLike, y: ArrayLike) -> Array:
        return np.sqrt(sum(d**2 for d in self._map(Manifold.dist, x, y)))

    def to_coords(self, base: ArrayLike, v: ArrayLike) -> Array:
        return _concat(self._map(Manifold.to_coords, base, v))

    def from_coords(self, base: ArrayLike, c: ArrayLike) -> Array:
        cs = np.split(np.asarray(c, dtype=float), self._coord_split, axis=-1)
        bs = self._split(base)
        return self._join([f.from_coords(b, ci) for f, b, ci in zip(self.factors, bs, cs)])

    def log_coords(self, base: ArrayLike, x: ArrayLike) -> Array:
        return _concat(self._map(Manifold.log_coords, base, x))

    def exp_coords(self, base: ArrayLike, c: ArrayLike) -> Array:
        cs = np.split(np.asarray(c, dtype=float), self._coord_split, axis=-1)
        bs = self._split(base)
        return self._join([f.exp_coords(b, ci) for f, b, ci in zip(self.factors, bs, cs)])

    # -------------------------------------------------------------------------- checks
    def violation(self, x: ArrayLike) -> Array:
        return np.maximum.reduce(self._map(Manifold.violation, x))

    def projection(self, x: ArrayLike) -> Array:
        return self._join(self._map(Manifold.projection, x))

    def describe_violation(self, x: ArrayLike) -> str:
        off = [f"{f!r} part: {f.describe_violation(p)}" for f, p in zip(self.factors, self._split(x)) if not f.violation(p) <= f.default_atol]
        return "; ".join(off) or super().describe_violation(x)

    def canonical(self, base: ArrayLike, x: ArrayLike) -> Array:
        return self._join(self._map(Manifold.canonical, base, x))

    def identity(self) -> Array:
        return self._join([f.identity() for f in self.factors])

    def __repr__(self) -> str:
        return "Product(" + ", ".join(repr(f) for f in self.factors) + ")"


def _concat(parts: list[Array]) -> Array:
    """Concatenate along the last axis, broadcasting the leading axes."""
    lead = np.broadcast_shapes(*[np.shape(p)[:-1] for p in parts])
    return np.concatenate([np.broadcast_to(p, (*lead, np.shape(p)[-1])) for p in parts], axis=-1)
