"""The Riemannian LASA benchmark (Saveriano et al. 2023, Sections 6.2-6.3, Table 3).

Protocol (that of the authors' released scripts):

* data: :func:`sdsrm.datasets.riemannian_lasa` with ``subsample=True`` (every 10th sample
  plus the last: 101 samples, ``dt = 0.03``), 4 demos per motion;
* each demo is reproduced from its own first point, ``method.reproduce(x0, L, dt)``;
* RMSE per demo ``sqrt(mean_l |c_demo_l - c_repro_l|^2)``, time-indexed, in goal-tangent
  coordinates ``manifold.log_coords(goal, x)``; SPD errors are divided by 100;
* TT = wall time of ``method.fit`` (pre-processing + fitting), BLAS pinned to one thread,
  after one untimed warm-up fit per method and process (imports, caches; not for methods whose
  fit takes minutes, :attr:`Method.warm_up`);
* convergence: a *long* rollout of ``long_factor`` (default 5) times the demo length from each
  demo's first point; a demo counts as converged at 10 % (5 %) when the distance to the goal at
  the end of the long rollout is below 10 % (5 %) of the initial distance. The same test at the
  demo length (``conv_10_at_L``) is reported in the text output, not in the JSON.

A second protocol, beside the paper's:

* DTWD (:func:`dtw_distance`): the dynamic-time-warping alignment cost between the first ``L``
  samples of the reproduction and the demo, with the manifold's geodesic distance as the local
  cost, divided by the demo length ``L``; the alignment may repeat samples of either sequence
  (steps (1, 0), (0, 1), (1, 1)) and must match the first and the last samples. It measures the
  shape of the path whatever its timing. In these units (rad for unit quaternions; the
  affine-invariant distance of SPD at ``G = 100 I``, which is about the tangent distance / 100)
  it is comparable to the RMSE, and never above the mean geodesic distance of the time-indexed
  pairing (the diagonal is one alignment).
* perturbed starts (:func:`perturbed_starts`): ``n_perturbed`` (default 10) starts per motion,
  each at goal-tangent distance ``perturb_distance`` (default 0.1, in the units of the RMSE)
  from the first point of demo ``i mod 4``, in a random direction (seeded by the motion's name,
  so that the same starts come out in any order and on any worker); RMSE and DTWD against that
  demo and convergence at 5 % of the initial distance after the long rollout. Starting exactly at
  a demo's first point rewards a method that replays its training inputs; from a nearby start
  only one that generalises stays close to the demonstrated motion.
"""

from __future__ import annotations

import math
import statistics
import sys
import time
import zlib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any, TextIO

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..datasets import LASA_MOTIONS, RiemannianDemos, riemannian_lasa
from ..manifolds import Manifold
from .methods import METHODS, Method, resolve_method

Array = NDArray[np.float64]

#: Table 3 of the paper (published numbers, not measured here): RMSE mean, std; TT mean, std (s).
PAPER_TABLE3: dict[str, dict[str, tuple[float, float, float, float]]] = {
    "uq": {
        "SDS-RM": (0.029, 0.019, 0.755, 0.241),
        "DS+Normalize": (0.126, 0.113, 1.621, 0.707),
        "FDM": (0.043, 0.030, 0.201, 0.053),
        "R-GMM": (0.036, 0.016, 0.387, 0.047),
        "E-FLOW": (0.141, 0.128, 112.25, 0.570),
    },
    "spd": {
        "SDS-RM": (0.029, 0.019, 1.514, 0.726),
        "DS+Cholesky": (0.121, 0.043, 1.899, 0.490),
        "FDM": (0.042, 0.029, 0.221, 0.023),
        "R-GMM": (0.037, 0.017, 14.514, 1.560),
        "E-FLOW": (0.140, 0.126, 127.55, 8.434),
    },
}

MANIFOLD_LABELS = {"uq": "S^3 (unit quaternions)", "spd": "S^2_++ (2x2 SPD)"}


@dataclass
class MotionResult:
    """Result of one method on one motion.

    Attributes
    ----------
    rmse : list of float
        Per-demo RMSE (4 values), already divided by the error scale.
    tt : float
        Training time (s).
    initial_dist, final_dist_long, final_dist_at_L : list of float
        Distances to the goal in goal-tangent coordinates (not scaled): at the start, at the end
        of the long rollout and at the demo length.
    repro : list of arrays, each shape (L, dim)
        Reproductions in goal-tangent coordinates (for plots).
    dtwd : list of float
        Per demo, :func:`dtw_distance` of the reproduction from its first point.
    perturbed_rmse, perturbed_dtwd : list of float
        Per perturbed start (:func:`perturbed_starts`), RMSE (scaled) and DTWD against the demo
        whose start was perturbed.
    perturbed_initial_dist, perturbed_final_dist : list of float
        Per perturbed start, distance to the goal at the start and at the end of the long
        rollout (goal-tangent coordinates, not scaled).
    """

    rmse: list[float]
    tt: float
    initial_dist: list[float]
    final_dist_long: list[float]
    final_dist_at_L: list[float]
    repro: list[Array] = field(default_factory=list, repr=False)
    #: CPU time of the fit (median of the repeats), s: less sensitive than ``tt`` to other load on the machine.
    tt_cpu: float = math.nan
    dtwd: list[float] = field(default_factory=list)
    perturbed_rmse: list[float] = field(default_factory=list)
    perturbed_dtwd: list[float] = field(default_factory=list)
    perturbed_initial_dist: list[float] = field(default_factory=list)
    perturbed_final_dist: list[float] = field(default_factory=list)

    def converged(self, frac: float, long: bool = True) -> list[bool]:
        """Per demo: final distance below ``frac`` times the initial distance."""
        fin = self.final_dist_long if long else self.final_dist_at_L
        return [bool(f < frac * i) for f, i in zip(fin, self.initial_dist)]

    def converged_perturbed(self, frac: float) -> list[bool]:
        """Per perturbed start: final distance (long rollout) below ``frac`` times the initial one."""
        return [bool(f < frac * i) for f, i in zip(self.perturbed_final_dist, self.perturbed_initial_dist)]


def rmse(reference: Array, reproduction: Array) -> float:
    """Time-indexed RMSE ``sqrt(mean_l |a_l - b_l|^2)`` of two ``(L, dim)`` arrays."""
    if reference.shape != reproduction.shape:
        raise ValueError(f"RMSE needs equal shapes, got {reference.shape} and {reproduction.shape}")
    return float(np.sqrt(np.mean(np.sum((reference - reproduction) ** 2, axis=-1))))


def dtw_distance(manifold: Manifold, reference: ArrayLike, reproduction: ArrayLike) -> float:
    """DTWD: the DTW alignment cost of two paths on a manifold, divided by the reference length.

    ``D[i, j] = d(x_i, y_j) + min(D[i-1, j-1], D[i-1, j], D[i, j-1])`` with ``d`` the geodesic
    distance (:meth:`Manifold.dist`), ``D[0, 0] = d(x_0, y_0)``; the result is
    ``D[L-1, M-1] / L``.

    Parameters
    ----------
    manifold : Manifold
    reference : array, shape (L, *point_shape)
        The demonstration.
    reproduction : array, shape (M, *point_shape)

    Returns
    -------
    float
        ``inf`` if the reproduction contains non-finite points.
    """
    x = np.asarray(reference, dtype=float)
    y = np.asarray(reproduction, dtype=float)
    nd = len(manifold.point_shape)
    if x.shape[1:] != manifold.point_shape or y.shape[1:] != manifold.point_shape or x.ndim != nd + 1:
        raise ValueError(
            f"DTWD needs two paths (L, {', '.join(map(str, manifold.point_shape))}), got {x.shape} and {y.shape}"
        )
    if not np.all(np.isfinite(y)):
        return math.inf
    cost = np.asarray(manifold.dist(x[:, None], y[None, :]), dtype=float)  # (L, M)
    n, m = cost.shape
    prev = np.cumsum(cost[0])  # row 0: only steps (0, 1)
    for i in range(1, n):
        # Steps (1, 0) and (1, 1) vectorised; (0, 1) within the row is a running minimum of
        # cumulative sums: row[j] = min_{k <= j} (base[k] + sum(cost[i, k+1..j])).
        base = cost[i] + np.minimum(prev, np.concatenate([[np.inf], prev[:-1]]))
        csum = np.cumsum(cost[i])
        prev = np.minimum.accumulate(base - csum) + csum
    return float(prev[-1] / n)


def perturbed_starts(
    data: RiemannianDemos, n_starts: int = 10, distance: float = 0.1, seed: int = 0
) -> tuple[Array, NDArray[np.intp]]:
    """Starts at a fixed tangent distance from the demos' first points (the second protocol).

    Start ``i`` lies at goal-tangent distance ``distance * data.error_scale`` from the first point
    of demo ``i mod D``, in a direction drawn uniformly on the sphere by a generator seeded with
    ``(seed, crc32(motion name))``.

    Parameters
    ----------
    data : RiemannianDemos
    n_starts : int
    distance : float
        In the units the benchmark reports errors in.
    seed : int

    Returns
    -------
    starts : array, shape (n_starts, *point_shape)
    demo_index : array of int, shape (n_starts,)
        Which demo each start perturbs.
    """
    m = data.manifold
    rng = np.random.default_rng([int(seed), zlib.crc32(data.name.encode())])
    idx = np.arange(int(n_starts)) % len(data.demos)
    direction = rng.normal(size=(int(n_starts), m.dim))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    coords = np.stack([data.tangent[k][0] for k in idx]) + distance * data.error_scale * direction
    return np.asarray(m.exp_coords(data.goal, coords)), idx


def evaluate(
    method: Method,
    data: RiemannianDemos,
    *,
    long_factor: int = 5,
    fit: bool = True,
    tt_repeat: int = 1,
    n_perturbed: int = 10,
    perturb_distance: float = 0.1,
    seed: int = 0,
) -> MotionResult:
    """Fit (timed) and evaluate a method on one motion.

    Parameters
    ----------
    method : Method
        An unfitted method for ``data.manifold`` (or a fitted one with ``fit=False``).
    data : RiemannianDemos
    long_factor : int
        Length of the convergence rollout in multiples of the demo length.
    fit : bool
        Whether to fit (and time) the method first.
    tt_repeat : int
        Fit this many times and report the median (less sensitive to other load on the machine);
        the evaluation uses the last fit (the fits are deterministic).
    n_perturbed, perturb_distance, seed
        The perturbed starts (:func:`perturbed_starts`); ``n_perturbed=0`` skips them.

    Returns
    -------
    MotionResult
    """
    m, goal = data.manifold, data.goal
    tt = tt_cpu = math.nan
    if fit:
        walls, cpus = [], []
        for _ in range(max(1, int(tt_repeat))):
            t0, c0 = time.perf_counter(), time.process_time()
            method.fit(data.demos, data.dt)
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
        tt, tt_cpu = statistics.median(walls), statistics.median(cpus)
    n = data.n_samples
    n_long = max(n, int(long_factor) * n)
    res = MotionResult([], tt, [], [], [], tt_cpu=tt_cpu)
    trajs = np.asarray(method.reproduce_many(np.stack([d[0] for d in data.demos]), n_long, data.dt))
    for traj, ref, demo in zip(trajs, data.tangent, data.demos):
        coords = _finite_coords(m, goal, traj)
        rep = coords[:n]
        res.repro.append(rep)
        res.rmse.append(rmse(ref, rep) / data.error_scale)
        res.dtwd.append(dtw_distance(m, demo, traj[:n]))
        res.initial_dist.append(float(np.linalg.norm(ref[0])))
        res.final_dist_long.append(float(np.linalg.norm(coords[-1])))
        res.final_dist_at_L.append(float(np.linalg.norm(coords[n - 1])))
    if n_perturbed > 0:
        starts, which = perturbed_starts(data, n_perturbed, perturb_distance, seed)
        trajs = np.asarray(method.reproduce_many(starts, n_long, data.dt))
        for traj, start, k in zip(trajs, starts, which):
            coords = _finite_coords(m, goal, traj)
            res.perturbed_rmse.append(rmse(data.tangent[k], coords[:n]) / data.error_scale)
            res.perturbed_dtwd.append(dtw_distance(m, data.demos[k], traj[:n]))
            res.perturbed_initial_dist.append(float(np.linalg.norm(m.log_coords(goal, start))))
            res.perturbed_final_dist.append(float(np.linalg.norm(coords[-1])))
    return res


def _finite_coords(m: Manifold, goal: Array, traj: Array) -> Array:
    """Goal-tangent coordinates of a path, with non-finite entries as ``inf`` (a diverged rollout)."""
    coords = np.asarray(m.log_coords(goal, traj))
    return np.where(np.isfinite(coords), coords, np.inf)


class Progress:
    """A one-line progress bar on a stream (stderr by default)."""

    def __init__(self, total: int, stream: TextIO | None = None, width: int = 30, enabled: bool = True) -> None:
        self.total = max(int(total), 1)
        self.done = 0
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.enabled = enabled
        self.t0 = time.perf_counter()

    def update(self, label: str = "") -> None:
        """Advance by one and redraw."""
        self.done += 1
        if not self.enabled:
            return
        filled = int(self.width * self.done / self.total)
        bar = "#" * filled + "." * (self.width - filled)
        el = time.perf_counter() - self.t0
        self.stream.write(f"\r[{bar}] {self.done}/{self.total} {el:6.1f}s {label[:40]:<40}")
        if self.done >= self.total:
            self.stream.write("\n")
        self.stream.flush()


def applicable_methods(manifold: str, methods: Sequence[str] | None) -> tuple[list[str], list[str]]:
    """The methods to run on a manifold and notes for the ones skipped.

    Unknown names raise ``ValueError``; known names that do not apply to ``manifold`` are
    skipped silently when ``methods`` is ``None`` (the default set), else with a note.
    """
    names = [resolve_method(n).name for n in methods] if methods else list(METHODS)
    run, notes = [], []
    for n in names:
        cls = METHODS[n]
        if not methods and cls.on_request:
            continue
        if manifold not in cls.manifolds:
            if methods:
                notes.append(f"{n}: not defined on {manifold} (only {', '.join(cls.manifolds)})")
            continue
        ok, note = cls.available()
        if not ok:
            notes.append(f"{n}: skipped, {note}")
            continue
        run.append(n)
    return run, notes


def _blas_limits() -> Any:
    """A context that pins BLAS/OpenMP pools to one thread (threadpoolctl), or a no-op."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover
        import contextlib

        return contextlib.nullcontext()
    return threadpool_limits(limits=1)


#: (manifold, method) pairs this process has already warmed up (imports, caches) before timing.
_WARMED_UP: set[tuple[str, str]] = set()


@dataclass(frozen=True)
class MotionJob:
    """One method on one motion: everything a worker needs to fit and evaluate it.

    It names data and method instead of holding them, so that it pickles small and a worker
    (another process or a Dask worker) loads the motion itself.
    """

    manifold: str
    method: str
    motion: str
    method_kwargs: dict[str, Any]
    long_factor: int = 5
    tt_repeat: int = 1
    n_perturbed: int = 10
    perturb_distance: float = 0.1
    seed: int = 0


def run_job(job: MotionJob) -> MotionResult:
    """Fit and evaluate one job (:func:`evaluate`), timing inside the worker that runs it.

    The first job of a method in a process fits once untimed first (imports, caches), unless the
    method says a warm-up would cost more than it could save (:attr:`Method.warm_up`).
    """
    cls = METHODS[job.method]
    data = riemannian_lasa(job.motion, job.manifold)
    with _blas_limits():
        if cls.warm_up and (job.manifold, job.method) not in _WARMED_UP:
            cls(data.manifold, **job.method_kwargs).fit(data.demos, data.dt)
        _WARMED_UP.add((job.manifold, job.method))
        return evaluate(
            cls(data.manifold, **job.method_kwargs),
            data,
            long_factor=job.long_factor,
            tt_repeat=job.tt_repeat,
            n_perturbed=job.n_perturbed,
            perturb_distance=job.perturb_distance,
            seed=job.seed,
        )


#: Where the jobs run: in this process, in local worker processes (joblib), or on a Dask cluster.
BACKENDS = ("serial", "loky", "dask")


def map_jobs(
    jobs: Sequence[MotionJob], *, n_jobs: int = 1, backend: str = "loky", scheduler: str | None = None
) -> Iterator[MotionResult]:
    """Run jobs and yield their results in the order of ``jobs``.

    Parameters
    ----------
    jobs : sequence of MotionJob
    n_jobs : int
        Parallel jobs (joblib's ``n_jobs``; -1: all cores, or all Dask workers' threads).
        With 1 and a local backend the jobs run in this process.
    backend : {"serial", "loky", "dask"}
        ``"loky"``: joblib's local worker processes. ``"dask"``: joblib's Dask backend on the
        existing cluster at ``scheduler`` (nothing is started here; each worker needs ``sdsrm``).
    scheduler : str, optional
        Address of the Dask scheduler, e.g. ``tcp://10.0.0.5:8786`` (``backend="dask"`` only).
    """
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; valid: {', '.join(BACKENDS)}")
    if backend == "dask" and not scheduler:
        raise ValueError("backend 'dask' needs the address of a running scheduler (--scheduler ADDRESS)")
    if backend == "serial" or (backend == "loky" and n_jobs == 1):
        yield from (run_job(j) for j in jobs)
        return
    try:
        from joblib import Parallel, delayed, parallel_config
    except ImportError as exc:
        raise RuntimeError(f"parallel runs need joblib: pip install 'sdsrm[parallel]' ({exc})") from None
    tasks = (delayed(run_job)(j) for j in jobs)
    if backend == "loky":
        yield from Parallel(n_jobs=n_jobs, backend="loky", return_as="generator")(tasks)
        return
    try:
        from distributed import Client
    except ImportError as exc:
        raise RuntimeError(
            f"the Dask backend needs dask and distributed: pip install 'sdsrm[parallel]' ({exc})"
        ) from None
    with Client(scheduler) as client, parallel_config(backend="dask", client=client):  # connect, never start
        yield from Parallel(n_jobs=n_jobs, return_as="generator")(tasks)


def run_rlasa(
    manifolds: Sequence[str] = ("uq", "spd"),
    motions: Sequence[str] | None = None,
    methods: Sequence[str] | None = None,
    *,
    n_components: int = 10,
    seed: int = 0,
    long_factor: int = 5,
    tt_repeat: int = 1,
    progress: bool = True,
    method_kwargs: dict[str, dict[str, Any]] | None = None,
    on_result: Callable[[str, str, str, MotionResult], None] | None = None,
    n_perturbed: int = 10,
    perturb_distance: float = 0.1,
    n_jobs: int = 1,
    backend: str = "loky",
    scheduler: str | None = None,
) -> tuple[dict[str, dict[str, dict[str, MotionResult]]], list[str]]:
    """Run the benchmark.

    Parameters
    ----------
    manifolds : sequence of {"uq", "spd"}
    motions : sequence of str, optional
        Motion names (default: the 26 of :data:`sdsrm.datasets.LASA_MOTIONS`).
    methods : sequence of str, optional
        Method names (default: every method that applies to the manifold and is not
        :attr:`Method.on_request`).
    n_components, seed : int
        Passed to every method; ``seed`` also seeds the perturbed starts.
    long_factor : int
        Length of the convergence rollout, in demo lengths.
    tt_repeat : int
        Fits per motion for the training time (the median is reported).
    progress : bool
        Draw a progress bar on stderr.
    method_kwargs : dict, optional
        Extra keyword arguments per method name (e.g. ``{"SDS-RM": {"gain": 1.0}}``).
    on_result : callable, optional
        Called as ``on_result(manifold, method, motion, result)`` after each evaluation.
    n_perturbed, perturb_distance : int, float
        The second protocol's starts per motion and their distance (:func:`perturbed_starts`).
    n_jobs, backend, scheduler
        Where the motions run (:func:`map_jobs`); the numbers do not depend on it.

    Returns
    -------
    results : dict
        ``results[manifold][method][motion] -> MotionResult``.
    notes : list of str
        Methods skipped and why.
    """
    motions = list(motions) if motions else list(LASA_MOTIONS)
    method_kwargs = method_kwargs or {}
    jobs: list[MotionJob] = []
    notes: list[str] = []
    for man in manifolds:
        run, nt = applicable_methods(man, methods)
        notes += [f"[{man}] {x}" for x in nt]
        for name in run:
            kw = dict(n_components=n_components, seed=seed, **method_kwargs.get(name, {}))
            jobs += [
                MotionJob(man, name, mo, kw, long_factor, tt_repeat, n_perturbed, perturb_distance, seed)
                for mo in motions
            ]
    bar = Progress(len(jobs), enabled=progress)
    results: dict[str, dict[str, dict[str, MotionResult]]] = {man: {} for man in manifolds}
    for job, r in zip(jobs, map_jobs(jobs, n_jobs=n_jobs, backend=backend, scheduler=scheduler)):
        results[job.manifold].setdefault(job.method, {})[job.motion] = r
        if on_result is not None:
            on_result(job.manifold, job.method, job.motion, r)
        bar.update(f"{job.manifold} {job.method} {job.motion}")
    return results, notes


def summarise(results: dict[str, dict[str, dict[str, MotionResult]]]) -> dict[str, Any]:
    """The JSON summary.

    Returns
    -------
    dict
        ``{manifold: {method: {"rmse_mean", "rmse_std", "tt_mean", "tt_std", "conv_10",
        "conv_5", "dtwd_mean", "dtwd_std", "perturbed": {"rmse_mean", "dtwd_mean", "conv_5"},
        "per_motion": {motion: {"rmse": [4 floats], "dtwd": [4 floats], "tt": float}}}}}``;
        convergence rates are fractions in [0, 1] over all demos (long rollout); the
        ``perturbed`` entries are over all perturbed starts (``nan`` if none were run).
    """
    out: dict[str, Any] = {}
    for man, by_method in results.items():
        out[man] = {}
        for name, by_motion in by_method.items():
            rm = np.array([e for r in by_motion.values() for e in r.rmse])
            tt = np.array([r.tt for r in by_motion.values()])
            c10 = [c for r in by_motion.values() for c in r.converged(0.10)]
            c5 = [c for r in by_motion.values() for c in r.converged(0.05)]
            dtwd = np.array([e for r in by_motion.values() for e in r.dtwd])
            p_rmse = [e for r in by_motion.values() for e in r.perturbed_rmse]
            p_dtwd = [e for r in by_motion.values() for e in r.perturbed_dtwd]
            p_c5 = [c for r in by_motion.values() for c in r.converged_perturbed(0.05)]
            out[man][name] = {
                "rmse_mean": float(np.mean(rm)),
                "rmse_std": float(np.std(rm)),
                "tt_mean": float(np.mean(tt)),
                "tt_std": float(np.std(tt)),
                "conv_10": float(np.mean(c10)),
                "conv_5": float(np.mean(c5)),
                "dtwd_mean": float(np.mean(dtwd)),
                "dtwd_std": float(np.std(dtwd)),
                "perturbed": {
                    "rmse_mean": _mean_or_nan(p_rmse),
                    "dtwd_mean": _mean_or_nan(p_dtwd),
                    "conv_5": _mean_or_nan(p_c5),
                },
                "per_motion": {
                    mo: {"rmse": [float(e) for e in r.rmse], "dtwd": [float(e) for e in r.dtwd], "tt": float(r.tt)}
                    for mo, r in by_motion.items()
                },
            }
    return out


def _not_shown_tag(name: str) -> str:
    """What a table says for a paper method that is not in the results."""
    if name not in METHODS:
        return "not run"
    return "on request" if METHODS[name].on_request else "not selected"


def _mean_or_nan(values: Sequence[float] | Sequence[bool]) -> float:
    return float(np.mean(values)) if len(values) else math.nan


def _fmt(x: float, nd: int = 3) -> str:
    return "nan" if not np.isfinite(x) else f"{x:.{nd}f}"


def _tt_note(tt_repeat: int) -> str:
    if tt_repeat > 1:
        return f"TT: median of {tt_repeat} fits per motion (wall time of pre-processing + fit)"
    return "TT: wall time of pre-processing + fit per motion"


def _second_protocol_note(n_perturbed: int, perturb_distance: float) -> str:
    return (
        "DTWD: dynamic-time-warping alignment cost of reproduction and demo with the geodesic distance, "
        f"divided by the demo length (path shape, whatever the timing). perturbed: {n_perturbed} starts per "
        f"motion at tangent distance {perturb_distance:g} (RMSE units) from a demo's first point in seeded "
        "random directions; RMSE and DTWD against that demo, conv 5 % after the long rollout (only a "
        "method that generalises beyond its training starts does well; R-GMM ignores the start)."
    )


def format_table(
    results: dict[str, dict[str, dict[str, MotionResult]]],
    notes: Sequence[str] = (),
    *,
    tt_repeat: int = 1,
    n_perturbed: int = 10,
    perturb_distance: float = 0.1,
) -> str:
    """A Table-3-style text table: ours beside the paper's published numbers."""
    summary = summarise(results)
    lines = []
    head = (
        f"{'method':<14} {'RMSE (ours)':>17} {'RMSE (paper)':>15} {'TT s (ours)':>15} "
        f"{'median TT':>10} {'TT s (paper)':>15} {'conv10':>7} {'conv5':>6} {'conv10@L':>8} "
        f"{'DTWD':>13} {'pert RMSE':>9} {'pert DTWD':>9} {'pert conv5':>10}"
    )
    for man, by_method in results.items():
        n_mot = len(next(iter(by_method.values()), {}))
        lines.append(f"\n{MANIFOLD_LABELS.get(man, man)} - {n_mot} motions x 4 demos, K = 10")
        lines.append(head)
        lines.append("-" * len(head))
        paper = PAPER_TABLE3.get(man, {})
        shown = set()
        for name, by_motion in by_method.items():
            s = summary[man][name]
            p = paper.get(name)
            tts = [r.tt for r in by_motion.values()]
            c10L = np.mean([c for r in by_motion.values() for c in r.converged(0.10, long=False)])
            pr = f"{p[0]:.3f}±{p[1]:.3f}" if p else "-"
            pt = f"{p[2]:.3f}±{p[3]:.3f}" if p else "-"
            lines.append(
                f"{name:<14} {_fmt(s['rmse_mean']) + '±' + _fmt(s['rmse_std']):>17} {pr:>15} "
                f"{_fmt(s['tt_mean'], 4) + '±' + _fmt(s['tt_std'], 4):>15} {_fmt(float(np.median(tts)), 4):>10} "
                f"{pt:>15} {100 * s['conv_10']:6.1f}% {100 * s['conv_5']:5.1f}% {100 * c10L:7.1f}% "
                f"{_fmt(s['dtwd_mean']) + '±' + _fmt(s['dtwd_std']):>13} {_fmt(s['perturbed']['rmse_mean']):>9} "
                f"{_fmt(s['perturbed']['dtwd_mean']):>9} {_fmt(100 * s['perturbed']['conv_5'], 1) + '%':>10}"
            )
            shown.add(name)
        for name, p in paper.items():
            if name not in shown:
                tag = _not_shown_tag(name)
                lines.append(f"{name:<14} {tag:>17} {p[0]:.3f}±{p[1]:.3f} {'':>15} {'':>10} {p[2]:.3f}±{p[3]:.3f}")
    lines.append("")
    lines.append(
        "RMSE: goal-tangent coordinates, time-indexed, mean±std over all demos (SPD / 100). "
        f"{_tt_note(tt_repeat)}, BLAS pinned to 1 thread (threadpoolctl), "
        "after one untimed warm-up fit (none for E-FLOW). conv10/conv5: final distance to the goal after a rollout of "
        "5x the demo length below 10 %/5 % of the initial distance; conv10@L: the same at the demo "
        "length. Paper: Table 3 of Saveriano et al. 2023 (published, MATLAB, other machine). "
        f"{_second_protocol_note(n_perturbed, perturb_distance)}"
    )
    from .methods import NOT_IMPLEMENTED

    for k, v in NOT_IMPLEMENTED.items():
        lines.append(f"{k}: not run - {v}.")
    for n in notes:
        lines.append(f"note: {n}")
    return "\n".join(lines)


def format_markdown(
    results: dict[str, dict[str, dict[str, MotionResult]]],
    notes: Sequence[str] = (),
    *,
    command: str = "",
    machine: str = "",
    tt_repeat: int = 1,
    settings: str = "",
    n_perturbed: int = 10,
    perturb_distance: float = 0.1,
) -> str:
    """The benchmark as a Markdown section (ours beside the paper's published Table 3)."""
    from .methods import NOT_IMPLEMENTED

    summary = summarise(results)
    out = ["## Riemannian LASA (paper, Table 3)", ""]
    if command:
        out += ["Regenerate with:", "", "```", command, "```", ""]
    if machine:
        out += [f"Machine: {machine}. BLAS/OpenMP pinned to 1 thread (threadpoolctl) for every method.", ""]
    if settings:
        out += [f"SDS-RM settings (`sdsrm.SDSRM`): `{settings}`.", ""]
    out += [
        "| manifold | method | RMSE (ours) | RMSE (paper) | TT s (ours) | median TT ms | TT s (paper) "
        "| median CPU ms | conv 10 % | conv 5 % | conv 10 % at L | DTWD | perturbed RMSE | perturbed DTWD "
        "| perturbed conv 5 % |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for man, by_method in results.items():
        paper = PAPER_TABLE3.get(man, {})
        for name, by_motion in by_method.items():
            s = summary[man][name]
            p = paper.get(name)
            tts = [r.tt for r in by_motion.values()]
            c10L = np.mean([c for r in by_motion.values() for c in r.converged(0.10, long=False)])
            out.append(
                f"| {man} | {name} | {s['rmse_mean']:.3f} ± {s['rmse_std']:.3f} | "
                f"{f'{p[0]:.3f} ± {p[1]:.3f}' if p else '-'} | {s['tt_mean']:.4f} ± {s['tt_std']:.4f} | "
                f"{1000 * float(np.median(tts)):.1f} | {f'{p[2]:.3f} ± {p[3]:.3f}' if p else '-'} | "
                f"{1000 * float(np.median([r.tt_cpu for r in by_motion.values()])):.1f} | "
                f"{100 * s['conv_10']:.1f} % | {100 * s['conv_5']:.1f} % | {100 * c10L:.1f} % | "
                f"{s['dtwd_mean']:.3f} ± {s['dtwd_std']:.3f} | {_fmt(s['perturbed']['rmse_mean'])} | "
                f"{_fmt(s['perturbed']['dtwd_mean'])} | {_fmt(100 * s['perturbed']['conv_5'], 1)} % |"
            )
        for name, p in paper.items():
            if name not in by_method:
                tag = _not_shown_tag(name)
                out.append(
                    f"| {man} | {name} | {tag} | {p[0]:.3f} ± {p[1]:.3f} | | | {p[2]:.3f} ± {p[3]:.3f} | | | | "
                    "| | | | |"
                )
    n_mot = len(next(iter(next(iter(results.values())).values())))
    out += [
        "",
        f"{n_mot} motions x 4 demos per manifold, K = 10. RMSE: time-indexed, in goal-tangent "
        f"coordinates, mean ± std over all demos (SPD errors / 100). {_tt_note(tt_repeat)}, "
        "after one untimed warm-up fit (none for E-FLOW); the CPU-time column is the process time of the same fit "
        "(less affected by other load on the machine). Convergence: distance to the goal at the end of "
        "a rollout of 5x the demo length below 10 % / 5 % of the initial distance; the last column "
        "applies the 10 % test at the demo length. Paper columns: published Table 3 of Saveriano, "
        "Abu-Dakka & Kyrki (2023), MATLAB on another machine. " + _second_protocol_note(n_perturbed, perturb_distance),
        "",
    ]
    for k, v in NOT_IMPLEMENTED.items():
        out.append(f"- {k}: not run: {v}.")
    for n in notes:
        out.append(f"- note: {n}")
    out += ["", PROTOCOLS_EXPLAINED, ""]
    return "\n".join(out)


#: What each protocol of the table rewards (printed under the Markdown table).
PROTOCOLS_EXPLAINED = """What each protocol rewards:

- **RMSE (the paper's)**: every demo is reproduced from its own first point and compared sample by
  sample. A method that replays what it was trained on from exactly those starts scores well even
  if it would do something else a little way off; timing errors count as fully as shape errors.
- **DTWD**: the same reproductions, compared after the best monotone time alignment. It rewards
  the right path shape and forgives a path that is followed early or late; DTWD is never above the
  time-indexed mean distance, and a large gap between the two means the timing, not the path, is off.
- **perturbed**: starts near, not at, the demonstrated ones. RMSE and DTWD against the demo whose
  start was moved, and how often the rollout still converges. It rewards a method that has
  learned a vector field around the demonstrations (it must bring the nearby start back onto the
  demonstrated motion and to the goal) and penalises replay. R-GMM ignores the start, so its
  perturbed errors equal its unperturbed ones, but its motion does not start where the robot is."""
