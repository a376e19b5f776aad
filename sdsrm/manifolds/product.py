"""Products of manifolds, e.g. position x orientation ``Product(Euclidean(3), UnitQuaternion())``.

A point is the concatenation of the factors' flattened points (for position x orientation:
``(x, y, z, w, qx, qy, qz)``, shape ``(..., 7)``); tangent vectors likewise, and coordinates are
the concatenation of the factors' coordinates. Every map acts factor by factor, and the metric
is the sum of the factors' metrics.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .base import Array, Manifold


class Product(Manifold):
    """The product of two or more manifolds; points have shape ``(..., sum of factor sizes)``."""

    spec_type = "Product"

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
    def split(self, x: ArrayLike) -> list[Array]:
        """The factors' points (or tangent vectors) of ``x``, each in its own shape.

        Parameters
        ----------
        x : array, shape (..., point_shape[0])

        Returns
        -------
        list of array, shape (..., *factor.point_shape), one per factor
        """
        x = np.asarray(x, dtype=float)
        parts = np.split(x, self._point_split, axis=-1)
        return [p.reshape(*x.shape[:-1], *f.point_shape) for p, f in zip(parts, self.factors)]

    def join(self, parts: list[Array]) -> Array:
        """The inverse of :meth:`split`: factor points (or tangent vectors), each flattened and
        concatenated; shape ``(..., point_shape[0])``, the leading axes broadcast."""
        flat = []
        for p, f in zip(parts, self.factors):
            p = np.asarray(p, dtype=float)
            flat.append(p.reshape(*p.shape[: p.ndim - len(f.point_shape)], -1))
        return _concat(flat)

    def _map(self, fn: Callable[..., Array], *args: ArrayLike) -> list[Array]:
        """``fn`` (a Manifold method) applied factor by factor to the split arguments."""
        split = [self.split(a) for a in args]
        return [getattr(f, fn.__name__)(*(s[i] for s in split)) for i, f in enumerate(self.factors)]

    def parts(self, x: ArrayLike) -> list[tuple[Manifold, Array]]:
        return list(zip(self.factors, self.split(x)))

    # ---------------------------------------------------------------------------- specs
    def to_spec(self) -> dict[str, object]:
        return {"type": self.spec_type, "factors": [f.to_spec() for f in self.factors]}

    @classmethod
    def _from_spec_fields(cls, spec: dict[str, object]) -> Manifold:
        factors = spec.get("factors")
        if not isinstance(factors, list) or len(factors) < 2 or any(_is_product_spec(f) for f in factors):
            raise ValueError(f"a Product spec needs a list of at least two factors (not nested), got {factors!r}")
        return cls(*[Manifold.from_spec(f) for f in factors])

    # ---------------------------------------------------------------------------- maps
    def exp(self, base: ArrayLike, v: ArrayLike) -> Array:
        return self.join(self._map(Manifold.exp, base, v))

    def log(self, base: ArrayLike, x: ArrayLike) -> Array:
        return self.join(self._map(Manifold.log, base, x))

    def transport(self, src: ArrayLike, dst: ArrayLike, v: ArrayLike) -> Array:
        return self.join(self._map(Manifold.transport, src, dst, v))

    def inner(self, base: ArrayLike, u: ArrayLike, v: ArrayLike) -> Array:
        return functools.reduce(np.add, self._map(Manifold.inner, base, u, v))

    def dist(self, x: ArrayLike, y: ArrayLike) -> Array:
        return np.sqrt(sum(d**2 for d in self._map(Manifold.dist, x, y)))

    def to_coords(self, base: ArrayLike, v: ArrayLike) -> Array:
        return _concat(self._map(Manifold.to_coords, base, v))

    def from_coords(self, base: ArrayLike, c: ArrayLike) -> Array:
        cs = np.split(np.asarray(c, dtype=float), self._coord_split, axis=-1)
        bs = self.split(base)
        return self.join([f.from_coords(b, ci) for f, b, ci in zip(self.factors, bs, cs)])

    def log_coords(self, base: ArrayLike, x: ArrayLike) -> Array:
        return _concat(self._map(Manifold.log_coords, base, x))

    def exp_coords(self, base: ArrayLike, c: ArrayLike) -> Array:
        cs = np.split(np.asarray(c, dtype=float), self._coord_split, axis=-1)
        bs = self.split(base)
        return self.join([f.exp_coords(b, ci) for f, b, ci in zip(self.factors, bs, cs)])

    # -------------------------------------------------------------------------- checks
    def violation(self, x: ArrayLike) -> Array:
        return np.maximum.reduce(self._map(Manifold.violation, x))

    def projection(self, x: ArrayLike) -> Array:
        return self.join(self._map(Manifold.projection, x))

    def describe_violation(self, x: ArrayLike) -> str:
        off = [
            f"{f!r} part: {f.describe_violation(p)}"
            for f, p in zip(self.factors, self.split(x))
            if not f.violation(p) <= f.default_atol
        ]
        return "; ".join(off) or super().describe_violation(x)

    def input_problem(self, x: Array) -> tuple[int, str] | None:
        for f, part in zip(self.factors, self.split(x)):
            problem = f.input_problem(part)
            if problem is not None:
                return problem[0], f"({f!r} part) {problem[1]}"
        return None

    def canonical(self, base: ArrayLike, x: ArrayLike) -> Array:
        return self.join(self._map(Manifold.canonical, base, x))

    def make_continuous(self, X: ArrayLike, reference: ArrayLike | None = None) -> Array:
        parts = self.split(X)
        refs: list[Array | None] = [None] * len(self.factors) if reference is None else list(self.split(reference))
        return self.join([f.make_continuous(p, r) for f, p, r in zip(self.factors, parts, refs)])

    def near_cut_locus(self, base: ArrayLike, x: ArrayLike, margin: float) -> NDArray[np.bool_]:
        near = [f.near_cut_locus(b, p, margin) for f, b, p in zip(self.factors, self.split(base), self.split(x))]
        return np.logical_or.reduce(near)

    def identity(self) -> Array:
        return self.join([f.identity() for f in self.factors])

    def __repr__(self) -> str:
        return "Product(" + ", ".join(repr(f) for f in self.factors) + ")"


def _is_product_spec(spec: object) -> bool:
    return isinstance(spec, dict) and spec.get("type") == Product.spec_type


def _concat(parts: list[Array]) -> Array:
    """Concatenate along the last axis, broadcasting the leading axes."""
    lead = np.broadcast_shapes(*[np.shape(p)[:-1] for p in parts])
    return np.concatenate([np.broadcast_to(p, (*lead, np.shape(p)[-1])) for p in parts], axis=-1)
