"""The manifold interface shared by every manifold in :mod:`sdsrm.manifolds`.

Conventions, written once:

* Methods are stateless and **base point first**: ``exp(base, v)``, ``log(base, x)``,
  ``transport(src, dst, v)``.
* Points have shape ``(..., *point_shape)``; tangent vectors are stored in the ambient
  representation (the same shape as a point, e.g. a symmetric matrix for SPD); every method
  broadcasts over the leading axes.
* *Coordinates* are flat vectors of length ``dim`` that represent a tangent vector in a fixed
  basis of the tangent space at ``base`` (``to_coords`` / ``from_coords``). The learning code
  of :mod:`sdsrm` only ever sees coordinates, so it is the same for every manifold.
* Where several arrays stand for one thing (``q`` and ``-q`` are one rotation), :meth:`canonical`
  picks the one nearest a reference point; a model applies it, with its goal as the reference,
  to every state that enters it, and :meth:`make_continuous` picks them along a trajectory.
* A manifold describes itself as a JSON-able *spec* (:meth:`to_spec`); :meth:`Manifold.from_spec`
  rebuilds it from the registry of spec types, which each concrete class joins by naming its
  ``spec_type``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

#: Largest size ``n`` a manifold spec may declare (specs come from files).
MAX_SPEC_SIZE = 1000
#: The concrete manifold classes by their ``spec_type`` (filled as the classes are defined).
_SPEC_TYPES: dict[str, type[Manifold]] = {}


class Manifold(ABC):
    """A Riemannian manifold with exponential and logarithmic maps and parallel transport.

    Attributes
    ----------
    point_shape : tuple of int
        Shape of one point, e.g. ``(4,)`` for unit quaternions or ``(3, 3)`` for SPD(3).
    dim : int
        Dimension of the manifold, i.e. the length of a coordinate vector.
    """

    point_shape: tuple[int, ...]
    dim: int
    #: The ``"type"`` of this class's spec; a class that sets it joins the registry of
    #: :meth:`from_spec` (subclasses that do not set it are not saved as themselves).
    spec_type: ClassVar[str | None] = None
    #: Largest deviation from the manifold that :meth:`belongs` accepts by default.
    default_atol: float = 1e-8

    def __init_subclass__(cls, **kwargs: object) -> None:
        super().__init_subclass__(**kwargs)
        kind = cls.__dict__.get("spec_type")
        if kind is not None:
            _SPEC_TYPES[kind] = cls

    # ---------------------------------------------------------------------------- specs
    def to_spec(self) -> dict[str, object]:
        """A JSON-able description of this manifold, e.g. ``{"type": "Sphere", "n": 2}``.

        :meth:`from_spec` rebuilds an equal manifold from it.

        Raises
        ------
        ValueError
            For a class without a registered ``spec_type`` of its own.
        """
        if type(self).__dict__.get("spec_type") is None:
            raise ValueError(f"{self!r} has no spec: {type(self).__name__} does not set spec_type")
        return {"type": self.spec_type}

    @staticmethod
    def from_spec(spec: object) -> Manifold:
        """The manifold described by ``spec`` (a dict from :meth:`to_spec`).

        Raises
        ------
        ValueError
            Naming what is wrong: not a dict, an unknown type (listing the known ones), or bad
            fields for that type.
        """
        if not isinstance(spec, dict):
            raise ValueError(f"a manifold spec must be a JSON object, got {spec!r}")
        kind = spec.get("type")
        cls = _SPEC_TYPES.get(kind) if isinstance(kind, str) else None
        if cls is None:
            raise ValueError(f"unknown manifold type {kind!r}; expected one of {sorted(_SPEC_TYPES)}")
        return cls._from_spec_fields(spec)

    @classmethod
    def _from_spec_fields(cls, spec: dict[str, object]) -> Manifold:
        """This class built from the fields of ``spec`` (its type already checked)."""
        return cls()

    @staticmethod
    def _spec_size(spec: dict[str, object]) -> int:
        """The size ``n`` of a spec: a whole number from 1 to :data:`MAX_SPEC_SIZE`."""
        kind = spec.get("type")
        n = spec.get("n")
        # JSON numbers are ints or floats; True is an int to Python, never a size here.
        if (
            isinstance(n, bool)
            or not isinstance(n, (int, float))
            or not (math.isfinite(n) and n >= 1 and float(n).is_integer())
        ):
            raise ValueError(f"the size n of {kind} must be a whole number >= 1, got {n!r}")
        size = int(n)
        if size > MAX_SPEC_SIZE:
            raise ValueError(f"{kind}({size}) is larger than {MAX_SPEC_SIZE}")
        return size

    # ----------------------------------------------------------------------------- maps
    @abstractmethod
    def exp(self, base: ArrayLike, v: ArrayLike) -> Array:
        """Exponential map ``Exp_base(v)``.

        Parameters
        ----------
        base : array, shape (..., *point_shape)
        v : array, shape (..., *point_shape)
            Tangent vector at ``base`` (ambient representation).

        Returns
        -------
        array, shape (..., *point_shape)
        """

    @abstractmethod
    def log(self, base: ArrayLike, x: ArrayLike) -> Array:
        """Logarithmic map ``Log_base(x)``, the inverse of :meth:`exp`.

        Parameters
        ----------
        base, x : array, shape (..., *point_shape)

        Returns
        -------
        array, shape (..., *point_shape)
            Tangent vector at ``base``.
        """

    @abstractmethod
    def transport(self, src: ArrayLike, dst: ArrayLike, v: ArrayLike) -> Array:
        """Parallel transport of ``v`` from ``T_src`` to ``T_dst`` along the geodesic.

        Parameters
        ----------
        src, dst : array, shape (..., *point_shape)
        v : array, shape (..., *point_shape)
            Tangent vector at ``src``.

        Returns
        -------
        array, shape (..., *point_shape)
            Tangent vector at ``dst``.
        """

    @abstractmethod
    def inner(self, base: ArrayLike, u: ArrayLike, v: ArrayLike) -> Array:
        """Riemannian inner product ``<u, v>_base``; shape ``(...)``."""

    @abstractmethod
    def to_coords(self, base: ArrayLike, v: ArrayLike) -> Array:
        """Coordinates of the tangent vector ``v`` at ``base``; shape ``(..., dim)``."""

    @abstractmethod
    def from_coords(self, base: ArrayLike, c: ArrayLike) -> Array:
        """Tangent vector at ``base`` with coordinates ``c`` (shape ``(..., dim)``)."""

    @abstractmethod
    def violation(self, x: ArrayLike) -> Array:
        """How far ``x`` is from the manifold (0 on it); shape ``(...)``.

        Unit norm error for spheres, symmetry error or ``-min eigenvalue`` for SPD, and
        ``inf`` for points that contain NaN or inf.
        """

    @abstractmethod
    def identity(self) -> Array:
        """A canonical point (origin, north pole, identity quaternion or identity matrix)."""

    # ------------------------------------------------------------------ derived methods
    def dist(self, x: ArrayLike, y: ArrayLike) -> Array:
        """Geodesic distance; shape ``(...)``."""
        v = self.log(x, y)
        return np.sqrt(np.maximum(self.inner(x, v, v), 0.0))

    def norm(self, base: ArrayLike, v: ArrayLike) -> Array:
        """Riemannian norm of a tangent vector; shape ``(...)``."""
        return np.sqrt(np.maximum(self.inner(base, v, v), 0.0))

    def log_coords(self, base: ArrayLike, x: ArrayLike) -> Array:
        """``to_coords(base, log(base, x))``; shape ``(..., dim)``."""
        return self.to_coords(base, self.log(base, x))

    def exp_coords(self, base: ArrayLike, c: ArrayLike) -> Array:
        """``exp(base, from_coords(base, c))``; shape ``(..., *point_shape)``."""
        return self.exp(base, self.from_coords(base, c))

    def point_violation(self, x: Array) -> float:
        """:meth:`violation` of one float point ``x`` (shape ``point_shape``) as a Python float.

        Spheres and Euclidean spaces compute it with Python floats: it guards every call of a
        model's reproduction loop.
        """
        return float(self.violation(x))

    def describe_violation(self, x: ArrayLike) -> str:
        """Why the point ``x`` (shape ``point_shape``) is not on the manifold, for a message."""
        return f"deviation {float(self.violation(x)):.3g}, at most {self.default_atol:g}"

    def input_problem(self, x: Array) -> tuple[int, str] | None:
        """The first sample of ``x`` too far from the manifold for :meth:`projection` to clean
        it up, and why (for a message after the sample's name); ``None`` if there is none.

        Data from elsewhere (recordings, files) carries round-off: what passes here is taken as
        ``projection(x)``. By default a sample passes within :attr:`default_atol`; spheres accept
        norms within :attr:`Sphere.input_atol` of 1, products check factor by factor.

        Parameters
        ----------
        x : array, shape (L, *point_shape)
            Finite samples.

        Returns
        -------
        (int, str) or None
            The sample index and e.g. ``"is not on SPD(2) (...)"``.
        """
        off = ~(np.atleast_1d(self.violation(x)) <= self.default_atol)
        if not off.any():
            return None
        j = int(np.argmax(off))
        return j, f"is not on {self!r} ({self.describe_violation(x[j])})"

    def canonical(self, base: ArrayLike, x: ArrayLike) -> Array:
        """The representative of ``x`` nearest ``base``, where several arrays are one point.

        Every point has one representative here, so this returns ``x``;
        :class:`~sdsrm.manifolds.UnitQuaternion` returns ``-x`` where ``x . base < 0``.

        Parameters
        ----------
        base, x : array, shape (..., *point_shape)

        Returns
        -------
        array, shape (..., *point_shape)
        """
        return np.asarray(x, dtype=float)

    def make_continuous(self, X: ArrayLike, reference: ArrayLike | None = None) -> Array:
        """A trajectory with each sample the representative nearest the sample before it.

        Where every point has one representative this is a copy of ``X``;
        :class:`~sdsrm.manifolds.UnitQuaternion` flips signs so that ``q_t . q_{t+1} >= 0``,
        a :class:`~sdsrm.manifolds.Product` does so factor by factor.

        Parameters
        ----------
        X : array, shape (L, *point_shape)
        reference : array, shape point_shape, optional
            If given, the whole trajectory is then taken in the representation whose last
            sample is nearest ``reference`` (a demonstration on the side of its goal).

        Returns
        -------
        array, shape (L, *point_shape)
        """
        return np.array(X, dtype=float, copy=True)

    def parts(self, x: ArrayLike) -> list[tuple[Manifold, Array]]:
        """``(factor, part of x)`` for each factor: ``[(self, x)]`` but for products.

        Parameters
        ----------
        x : array, shape (..., *point_shape)

        Returns
        -------
        list of (Manifold, array of shape (..., *factor.point_shape))
        """
        return [(self, np.asarray(x, dtype=float))]

    def near_cut_locus(self, base: ArrayLike, x: ArrayLike, margin: float) -> NDArray[np.bool_]:
        """Whether ``x`` lies within ``margin`` (rad) of where ``Log_base`` is undefined.

        Nowhere here (``log`` is defined everywhere); on spheres near the antipode of ``base``,
        on products near that of a sphere factor. False for NaN.

        Parameters
        ----------
        base, x : array, shape (..., *point_shape)
        margin : float

        Returns
        -------
        array of bool, shape (...)
        """
        shape = np.broadcast_shapes(np.shape(base), np.shape(x))
        return np.zeros(shape[: len(shape) - len(self.point_shape)], dtype=bool)

    def belongs(self, x: ArrayLike, atol: float | None = None) -> NDArray[np.bool_]:
        """Whether each point lies on the manifold within ``atol``; shape ``(...)``."""
        tol = self.default_atol if atol is None else atol
        return self.violation(x) <= tol

    def projection(self, x: ArrayLike) -> Array:
        """The nearest point on the manifold (used to clean up round-off only)."""
        return np.asarray(x, dtype=float)

    def transport_matrix(self, src: ArrayLike, dst: ArrayLike) -> Array:
        """Parallel transport ``T_src -> T_dst`` written in coordinates.

        Returns
        -------
        array, shape (dim, dim)
            ``M`` with ``to_coords(dst, transport(src, dst, from_coords(src, c))) == M @ c``.
        """
        eye = np.eye(self.dim)
        src_b = np.broadcast_to(np.asarray(src, dtype=float), (self.dim, *self.point_shape))
        dst_b = np.broadcast_to(np.asarray(dst, dtype=float), (self.dim, *self.point_shape))
        moved = self.transport(src_b, dst_b, self.from_coords(src_b, eye))
        return self.to_coords(dst_b, moved).T

    def mean(self, points: ArrayLike, n_iter: int = 50, tol: float = 1e-12) -> Array:
        """Karcher (Fréchet) mean by Riemannian gradient descent.

        Parameters
        ----------
        points : array, shape (N, *point_shape)

        Returns
        -------
        array, shape point_shape
        """
        pts = np.asarray(points, dtype=float)
        m = pts[0]
        for _ in range(n_iter):
            step = self.log(m, pts).mean(axis=0)
            m = self.exp(m, step)
            if float(self.norm(m, step)) < tol:
                break
        return m

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"
