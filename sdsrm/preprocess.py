"""Pre-processing of demonstrations (paper, Section 5.1).

* :func:`make_quaternions_continuous` — flip ``q_{t+1}`` to ``-q_{t+1}`` when ``q_t . q_{t+1} < 0``.
* :func:`quaternions_from_matrices` — rotation matrices to continuous unit quaternions.
* :func:`resample` / :func:`subsample` — change the number of samples of a demonstration.
* :func:`align_to_goal` — bring demonstrations whose end points differ to one common goal.
* :func:`validate_demos` — the checks that name the demo and the sample of any bad input.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from .manifolds import SPD, Manifold, Product, Sphere, UnitQuaternion, quat_from_matrix
from .manifolds.base import Array

#: A unit quaternion (or sphere point) whose norm differs from 1 by more than this is rejected;
#: smaller deviations (sensor round-off) are normalised away.
UNIT_NORM_TOLERANCE = 1e-3


class DemoError(ValueError):
    """Bad demonstration data; the message names the demo and the sample."""


def make_quaternions_continuous(q: ArrayLike) -> Array:
    """Make a quaternion sequence sign-continuous.

    Parameters
    ----------
    q : array, shape (L, 4)

    Returns
    -------
    array, shape (L, 4)
        A copy in which every ``q_{t+1}`` with ``q_t . q_{t+1} < 0`` is negated (relative to the
        already-corrected ``q_t``); ``q_0`` is kept.
    """
    q = np.array(q, dtype=float, copy=True)
    if q.ndim != 2 or q.shape[1] != 4:
        raise ValueError(f"quaternions must have shape (L, 4), got {q.shape}")
    dots = np.sum(q[1:] * q[:-1], axis=1)
    # The sign of sample t relative to sample 0 is the parity of the sign changes before it.
    flips = np.concatenate([[1.0], np.cumprod(np.where(dots < 0.0, -1.0, 1.0))])
    return q * flips[:, None]


def quaternions_from_matrices(rot: ArrayLike) -> Array:
    """Rotation matrices ``(L, 3, 3)`` to sign-continuous unit quaternions ``(L, 4)`` (w first)."""
    return make_quaternions_continuous(quat_from_matrix(rot))


def resample(manifold: Manifold, demo: ArrayLike, n_samples: int) -> Array:
    """Resample a demonstration to ``n_samples`` points, uniformly in time, along geodesics.

    Parameters
    ----------
    manifold : Manifold
    demo : array, shape (L, *point_shape)
    n_samples : int

    Returns
    -------
    array, shape (n_samples, *point_shape)
    """
    demo = np.asarray(demo, dtype=float)
    if n_samples < 2:
        raise ValueError(f"n_samples must be >= 2, got {n_samples}")
    length = demo.shape[0]
    s = np.linspace(0.0, length - 1.0, n_samples)
    i = np.minimum(np.floor(s).astype(int), length - 2)
    frac = (s - i).reshape(-1, *([1] * len(manifold.point_shape)))
    base = demo[i]
    return manifold.exp(base, frac * manifold.log(base, demo[i + 1]))


def subsample(demo: ArrayLike, step: int) -> Array:
    """Every ``step``-th sample plus the last (the protocol of the released scripts)."""
    demo = np.asarray(demo)
    idx = np.arange(0, demo.shape[0], step)
    if idx[-1] != demo.shape[0] - 1:
        idx = np.append(idx, demo.shape[0] - 1)
    return demo[idx]


def align_to_goal(
    manifold: Manifold, demos: Sequence[Array], goal: ArrayLike | None = None, tol: float = 1e-10
) -> tuple[list[Array], Array]:
    """Bring demonstrations to one common goal.

    Each demonstration is written in the tangent space at the goal; its end offset ``e_d`` is
    removed with a weight that grows linearly in time from 0 at the first sample to 1 at the
    last (``c_l - (l / (L-1)) e_d``), so the start is kept and the shape barely changes.

    Parameters
    ----------
    manifold : Manifold
    demos : list of array, shape (L_d, *point_shape)
    goal : array, shape point_shape, optional
        The common goal; default the (Karcher) mean of the end points.
    tol : float
        Demonstrations already ending within ``tol`` of the goal are left untouched.

    Returns
    -------
    demos : list of array
    goal : array, shape point_shape
    """
    ends = np.stack([d[-1] for d in demos])
    g = manifold.mean(ends) if goal is None else np.asarray(goal, dtype=float)
    out = []
    for d in demos:
        if float(manifold.dist(g, d[-1])) <= tol:
            out.append(d)
            continue
        c = manifold.log_coords(g, d)
        w = np.linspace(0.0, 1.0, len(d))[:, None]
        out.append(manifold.exp_coords(g, c - w * c[-1]))
    return out, g


def validate_demos(manifold: Manifold, demos: Sequence[ArrayLike]) -> list[Array]:
    """Check demonstrations and return them as float arrays (unit quaternions renormalised).

    Raises
    ------
    DemoError
        Naming the demo and the sample: wrong shapes, fewer than 2 samples, NaN or inf, points
        off the manifold (norm far from 1, matrices not symmetric positive definite).
    """
    if isinstance(demos, np.ndarray) and demos.ndim == len(manifold.point_shape) + 1:
        demos = [demos]
    if len(demos) == 0:
        raise DemoError("no demonstrations given; pass a list of arrays of shape (L, *point_shape)")
    expected = "(L, " + ", ".join(str(s) for s in manifold.point_shape) + ")"
    out: list[Array] = []
    for i, raw in enumerate(demos):
        try:
            d = np.array(raw, dtype=float)
        except (TypeError, ValueError) as exc:
            raise DemoError(f"demo {i} is not a numeric array: {exc}") from None
        if d.ndim != len(manifold.point_shape) + 1 or d.shape[1:] != manifold.point_shape:
            raise DemoError(f"demo {i} has shape {d.shape}; {manifold!r} expects {expected}")
        if d.shape[0] < 2:
            raise DemoError(f"demo {i} has {d.shape[0]} sample(s); at least 2 are needed")
        bad = ~np.all(np.isfinite(d.reshape(d.shape[0], -1)), axis=1)
        if np.any(bad):
            j = int(np.argmax(bad))
            raise DemoError(f"demo {i}, sample {j} contains NaN or inf")
        out.append(_checked_points(manifold, d, f"demo {i}"))
    return out


def _checked_points(manifold: Manifold, d: Array, where: str, what: str = "") -> Array:
    """Samples ``d`` (``(L, *point_shape)``, finite) checked to lie on ``manifold`` and cleaned.

    Unit vectors within :data:`UNIT_NORM_TOLERANCE` are renormalised, SPD matrices symmetrised;
    products are checked factor by factor (``what`` names the factor in the message)."""
    if isinstance(manifold, Product):
        parts = manifold._split(d)
        return manifold._join([_checked_points(f, p, where, f" ({f!r} part)") for f, p in zip(manifold.factors, parts)])
    if isinstance(manifold, Sphere):
        norms = np.linalg.norm(d, axis=1)
        off = np.abs(norms - 1.0) > UNIT_NORM_TOLERANCE
        if np.any(off):
            j = int(np.argmax(off))
            raise DemoError(
                f"{where}, sample {j}{what} has norm {norms[j]:.6g}; {manifold!r} expects unit norm "
                f"(within {UNIT_NORM_TOLERANCE:g})"
            )
        return d / norms[:, None]
    if isinstance(manifold, SPD):
        viol = manifold.violation(d)
        off = viol > manifold.default_atol
        if np.any(off):
            j = int(np.argmax(off))
            eig = np.linalg.eigvalsh(0.5 * (d[j] + d[j].T))
            raise DemoError(
                f"{where}, sample {j}{what} is not symmetric positive definite "
                f"(asymmetry {np.abs(d[j] - d[j].T).max():.3g}, smallest eigenvalue {eig[0]:.3g})"
            )
        return 0.5 * (d + np.swapaxes(d, 1, 2))
    return d


def consistent_quaternions(manifold: Manifold, demos: Sequence[Array]) -> list[Array]:
    """Unit quaternions (also a product's quaternion factors) made sign-continuous within each
    demo, and each demo put in the hemisphere of the first demo's end (``q`` and ``-q`` are one
    rotation); other manifolds are returned unchanged."""
    out = [make_continuous(manifold, d) for d in demos]
    return [_same_hemisphere(manifold, d, out[0][-1]) for d in out]


def _same_hemisphere(m: Manifold, demo: Array, ref: Array) -> Array:
    if isinstance(m, UnitQuaternion):
        return demo if np.dot(demo[-1], ref) >= 0 else -demo
    if isinstance(m, Product):
        return m._join([_same_hemisphere(f, d, r) for f, d, r in zip(m.factors, m._split(demo), m._split(ref))])
    return demo


def make_continuous(manifold: Manifold, demo: Array) -> Array:
    """Sign-continuous unit quaternions in ``demo`` (also in the quaternion factors of products)."""
    if isinstance(manifold, UnitQuaternion):
        return make_quaternions_continuous(demo)
    if isinstance(manifold, Product):
        return manifold._join([make_continuous(f, p) for f, p in zip(manifold.factors, manifold._split(demo))])
    return demo
