"""Pre-processing of demonstrations (paper, Section 5.1).

* :func:`make_quaternions_continuous` — flip ``q_{t+1}`` to ``-q_{t+1}`` when ``q_t . q_{t+1} < 0``.
* :func:`quaternions_from_matrices` — rotation matrices to continuous unit quaternions.
* :func:`resample` / :func:`subsample` — change the number of samples of a demonstration.
* :func:`align_to_goal` — bring demonstrations whose end points differ to one common goal.
* :func:`validate_demos` — the checks that name the demo and the sample of any bad input.
* :func:`checked_points` / :func:`checked_point` — the same checks for states and goals given to a
  model (starts, measured points, goals), naming the argument.
* :func:`real_number` / :func:`positive_number` / :func:`whole_number` — scalar arguments.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import TypeGuard

import numpy as np
from numpy.typing import ArrayLike

from .manifolds import Manifold, Sphere, quat_continuous, quat_from_matrix
from .manifolds.base import Array

#: A unit quaternion (or sphere point) whose norm differs from 1 by more than this is rejected;
#: smaller deviations (sensor round-off) are normalised away (:meth:`Sphere.input_problem`).
UNIT_NORM_TOLERANCE = Sphere.input_atol
_FLOAT64 = np.dtype(np.float64)


class DemoError(ValueError):
    """Bad demonstration data; the message names the demo and the sample."""


# ----------------------------------------------------------------------- scalar arguments
def _is_real_scalar(value: object) -> TypeGuard[numbers.Real | np.ndarray]:
    if isinstance(value, (bool, np.bool_)):
        return False  # True is an int to Python, never a meaningful number here
    if isinstance(value, numbers.Real):
        return True
    return isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf"


def real_number(
    value: object, name: str, *, lower: float = -math.inf, strict: bool = False, upper: float = math.inf
) -> float:
    """``value`` as a float if it is one finite real number in the given range.

    Parameters
    ----------
    value : object
        Accepted: Python and numpy ints and floats, 0-d real arrays; refused: bools, strings,
        complex numbers, arrays of several numbers, NaN and inf.
    name : str
        The argument's name, for the message.
    lower, upper : float
        The range: ``lower <= value <= upper`` (``lower < value`` with ``strict``).

    Raises
    ------
    ValueError
        Naming the argument, the range and the value given.
    """
    if _is_real_scalar(value):
        f = float(value)
        if math.isfinite(f) and (f > lower if strict else f >= lower) and f <= upper:
            return f
    if lower == 0.0 and upper == math.inf:
        rule = "a positive number" if strict else "a non-negative number"
    else:
        bounds = [f"{'>' if strict else '>='} {lower:g}"] if lower > -math.inf else []
        bounds += [f"<= {upper:g}"] if upper < math.inf else []
        rule = "a number " + " and ".join(bounds) if bounds else "a number"
    raise ValueError(f"{name} must be {rule} (finite, real), got {value!r}")


def positive_number(value: object, name: str) -> float:
    """``value`` as a float if it is a finite number > 0 (see :func:`real_number`)."""
    if type(value) is float and 0.0 < value < math.inf:
        return value  # the common case, on the reproduction's hot path
    return real_number(value, name, lower=0.0, strict=True)


def whole_number(value: object, name: str, *, lower: int = 1) -> int:
    """``value`` as an int if it is a whole number ``>= lower`` (ints, or floats such as ``10.0``)."""
    if _is_real_scalar(value):
        f = float(value)
        if math.isfinite(f) and f.is_integer() and f >= lower:
            return int(value) if isinstance(value, numbers.Integral) else int(f)
    raise ValueError(f"{name} must be a whole number >= {lower}, got {value!r}")


# ------------------------------------------------------------------------------ arrays
def as_real_array(raw: object, name: str, error: type[ValueError] = ValueError) -> Array:
    """``raw`` as a float array, refusing what would convert silently into other numbers.

    Booleans, complex numbers (numpy would drop the imaginary part), text (``"1.5"`` would
    parse), bytes, dates, structured and ragged data raise ``error`` naming ``name``.
    """
    if type(raw) is np.ndarray and raw.dtype == np.float64:
        return raw
    if raw is None or isinstance(raw, (str, bytes)):
        raise error(f"{name} must be an array of numbers, got {type(raw).__name__}")
    try:
        arr = np.asarray(raw)
    except (TypeError, ValueError) as exc:
        raise error(f"{name} is not a numeric array: {exc}") from None
    if arr.dtype.kind in "iuf":
        return arr.astype(float, copy=False)
    if arr.dtype.kind == "O":
        # Python objects: only real numbers (not bools, complex or text) may convert.
        if all(_is_real_scalar(v) for v in arr.flat):
            return arr.astype(float)
        bad = next(v for v in arr.flat if not _is_real_scalar(v))
        raise error(f"{name} is not a numeric array: it holds {type(bad).__name__} {bad!r}")
    kind = {"b": "booleans", "c": "complex numbers", "U": "text", "S": "bytes", "V": "structured data"}
    raise error(f"{name} must hold real numbers, got {kind.get(arr.dtype.kind, 'dtype ' + str(arr.dtype))}")


def checked_points(manifold: Manifold, x: object, name: str) -> Array:
    """States given to a model, ``(*batch, *point_shape)``, checked: real numbers, the point
    shape, finite, on ``manifold`` within its ``default_atol``.

    Raises
    ------
    ValueError
        Naming the argument (and the batch index of the first bad point).
    """
    ps = manifold.point_shape
    if type(x) is np.ndarray and x.dtype is _FLOAT64 and x.shape == ps:
        # One float point (the reproduction loop): Python floats unless something is wrong.
        if manifold.point_violation(x) <= manifold.default_atol:
            return x
    arr = as_real_array(x, name)
    if arr.ndim < len(ps) or arr.shape[arr.ndim - len(ps) :] != ps:
        raise ValueError(f"{name} has shape {arr.shape}; {manifold!r} expects (*batch, {', '.join(map(str, ps))})")
    flat = arr.reshape(-1, *ps)
    finite = np.isfinite(flat.reshape(len(flat), -1)).all(axis=1)
    where = (
        (lambda j: name)
        if arr.shape == ps
        else (lambda j: f"{name}[{', '.join(map(str, np.unravel_index(j, arr.shape[: arr.ndim - len(ps)])))}]")
    )
    if not finite.all():
        raise ValueError(f"{where(int(np.argmin(finite)))} contains NaN or inf")
    viol = np.atleast_1d(manifold.violation(flat))
    off = ~(viol <= manifold.default_atol)
    if off.any():
        j = int(np.argmax(off))
        raise ValueError(f"{where(j)} is not on {manifold!r} ({manifold.describe_violation(flat[j])})")
    return arr


def checked_point(manifold: Manifold, x: object, name: str, error: type[ValueError] = ValueError) -> Array:
    """One point of exactly ``point_shape`` (a goal), checked like a demonstration's sample
    (unit norm within :data:`UNIT_NORM_TOLERANCE`, renormalised; SPD symmetrised)."""
    arr = as_real_array(x, name, error)
    if arr.shape != manifold.point_shape:
        raise error(f"{name} has shape {arr.shape}; {manifold!r} expects {manifold.point_shape}")
    if not np.all(np.isfinite(arr)):
        raise error(f"{name} contains NaN or inf")
    return _checked_points(manifold, arr[None], lambda j: name, error=error)[0]


#: Sign continuity of a quaternion sequence (:func:`sdsrm.manifolds.quat_continuous`).
make_quaternions_continuous = quat_continuous


def quaternions_from_matrices(rot: ArrayLike) -> Array:
    """Rotation matrices ``(L, 3, 3)`` to sign-continuous unit quaternions ``(L, 4)`` (w first)."""
    return make_quaternions_continuous(quat_from_matrix(rot))


def resample(manifold: Manifold, demo: ArrayLike, n_samples: int) -> Array:
    """Resample a demonstration to ``n_samples`` points, uniformly in time, along geodesics.

    Parameters
    ----------
    manifold : Manifold
    demo : array, shape (L, *point_shape)
        Samples equally spaced in time.
    n_samples : int

    Returns
    -------
    array, shape (n_samples, *point_shape)
    """
    demo = np.asarray(demo, dtype=float)
    if n_samples < 2:
        raise ValueError(f"n_samples must be >= 2, got {n_samples}")
    length = demo.shape[0]
    return interpolate(manifold, np.arange(float(length)), demo, np.linspace(0.0, length - 1.0, n_samples))


def interpolate(manifold: Manifold, times: ArrayLike, demo: ArrayLike, new_times: ArrayLike) -> Array:
    """A demonstration sampled at ``times``, interpolated along geodesics at ``new_times``.

    Parameters
    ----------
    manifold : Manifold
    times : array, shape (L,)
        Strictly increasing, ``L >= 2``.
    demo : array, shape (L, *point_shape)
        For quaternions, make the sequence sign-continuous first
        (:func:`make_quaternions_continuous`) so each step is the short arc it was recorded as.
    new_times : array, shape (N,)
        Within ``[times[0], times[-1]]`` (clipped to it).

    Returns
    -------
    array, shape (N, *point_shape)
    """
    times = np.asarray(times, dtype=float)
    demo = np.asarray(demo, dtype=float)
    new_times = np.clip(np.asarray(new_times, dtype=float), times[0], times[-1])
    if times.ndim != 1 or times.shape[0] < 2 or demo.shape[0] != times.shape[0]:
        raise ValueError(
            f"times must have shape (L,) with L >= 2 matching demo's {demo.shape[0]} samples, got {times.shape}"
        )
    i = np.clip(np.searchsorted(times, new_times, side="right") - 1, 0, times.shape[0] - 2)
    frac = ((new_times - times[i]) / (times[i + 1] - times[i])).reshape(-1, *([1] * len(manifold.point_shape)))
    base = demo[i]
    out = manifold.exp(base, frac * manifold.log(base, demo[i + 1]))
    # A time that falls on a sample gives that sample exactly (the last one is the goal).
    return np.where(frac == 1.0, demo[i + 1], np.where(frac == 0.0, base, out))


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


def validate_demos(manifold: Manifold, demos: Iterable[ArrayLike]) -> list[Array]:
    """Check demonstrations and return them as float arrays (unit quaternions renormalised).

    ``demos`` is a list (or any iterable: a generator is consumed, once) of arrays of shape
    ``(L_d, *point_shape)``, or one array of one demonstration or of several of equal length.

    Raises
    ------
    DemoError
        Naming the demo and the sample: not a collection of arrays, wrong shapes or dtypes
        (complex, boolean, text), fewer than 2 samples, NaN or inf, points off the manifold
        (norm far from 1, matrices not symmetric positive definite).
    """
    ps = manifold.point_shape
    expected = "(L, " + ", ".join(str(s) for s in ps) + ")"
    if isinstance(demos, np.ndarray):
        if demos.ndim == len(ps) + 1:
            demos = [demos]
        elif demos.ndim != len(ps) + 2:
            raise DemoError(f"demos has shape {demos.shape}; pass a list of arrays of shape {expected}")
    if demos is None or isinstance(demos, (str, bytes, Mapping)):
        raise DemoError(f"demos must be a list of arrays of shape {expected}, got {type(demos).__name__}")
    try:
        demos = list(demos)
    except TypeError:
        raise DemoError(f"demos must be a list of arrays of shape {expected}, got {type(demos).__name__}") from None
    if len(demos) == 0:
        raise DemoError("no demonstrations given; pass a list of arrays of shape (L, *point_shape)")
    out: list[Array] = []
    for i, raw in enumerate(demos):
        d = np.array(as_real_array(raw, f"demo {i}", DemoError), dtype=float, copy=True)
        if d.ndim != len(ps) + 1 or d.shape[1:] != ps:
            raise DemoError(f"demo {i} has shape {d.shape}; {manifold!r} expects {expected}")
        if d.shape[0] < 2:
            raise DemoError(f"demo {i} has {d.shape[0]} sample(s); at least 2 are needed")
        bad = ~np.all(np.isfinite(d.reshape(d.shape[0], -1)), axis=1)
        if np.any(bad):
            j = int(np.argmax(bad))
            raise DemoError(f"demo {i}, sample {j} contains NaN or inf")
        out.append(_checked_points(manifold, d, _sample_namer(i)))
    return out


def _sample_namer(demo: int) -> Callable[[int], str]:
    """Names sample ``j`` of demo ``demo`` for a message."""
    return lambda j: f"demo {demo}, sample {j}"


def _checked_points(
    manifold: Manifold, d: Array, where: Callable[[int], str], error: type[ValueError] = DemoError
) -> Array:
    """Samples ``d`` (``(L, *point_shape)``, finite) checked to lie on ``manifold`` and cleaned.

    Unit vectors within :data:`UNIT_NORM_TOLERANCE` are renormalised, SPD matrices symmetrised
    (:meth:`~sdsrm.manifolds.Manifold.input_problem`, then
    :meth:`~sdsrm.manifolds.Manifold.projection`); ``where(j)`` names sample ``j``."""
    problem = manifold.input_problem(d)
    if problem is not None:
        j, why = problem
        raise error(f"{where(j)} {why}")
    return manifold.projection(d)


def consistent_quaternions(manifold: Manifold, demos: Sequence[Array], reference: Array | None = None) -> list[Array]:
    """Unit quaternions (also a product's quaternion factors) made sign-continuous within each
    demo, and each demo put in the hemisphere of ``reference`` by its end (``q`` and ``-q`` are
    one rotation); default reference: the first demo's end. Other manifolds are returned unchanged
    (:meth:`sdsrm.manifolds.Manifold.make_continuous`)."""
    ref = manifold.make_continuous(demos[0])[-1] if reference is None else reference
    return [manifold.make_continuous(d, ref) for d in demos]
