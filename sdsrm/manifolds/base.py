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
  to every state that enters it.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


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
    #: Largest deviation from the manifold that :meth:`belongs` accepts by default.
    default_atol: float = 1e-8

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
