"""The Riemannian LASA benchmark (Saveriano et al. 2023, Sections 6.2-6.3, Table 3).

Protocol (that of the authors' released scripts):

* data: :func:`sdsrm.datasets.riemannian_lasa` with ``subsample=True`` (every 10th sample
  plus the last: 101 samples, ``dt = 0.03``), 4 demos per motion;
* each demo is reproduced from its own first point, ``method.reproduce(x0, L, dt)``;
* RMSE per demo ``sqrt(mean_l |c_demo_l - c_repro_l|^2)``, time-indexed, in goal-tangent
  coordinates ``manifold.log_coords(goal, x)``; SPD errors are divided by 100;
* TT = wall time of ``method.fit`` (pre-processing + fitting), BLAS pinned to one thread,
  after one untimed warm-up fit per method (imports, caches);
* convergence: a *long* rollout of ``long_factor`` (default 5) times the demo length from each
  demo's first point; a demo counts as converged at 10 % (5 %) when the distance to the goal at
  the end of the long rollout is below 10 % (5 %) of the initial distance. The same test at the
  demo length (``conv_10_at_L``) is reported in the text output, not in the JSON.
"""

from __future__ import annotations

import math
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, TextIO

import numpy as np
from numpy.typing import NDArray

from ..datasets import LASA_MOTIONS, RiemannianDemos, riemannian_lasa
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
    """

    rmse: list[float]
    tt: float
    initial_dist: list[float]
    final_dist_long: list[float]
    final_dist_at_L: list[float]
    repro: list[Array] = field(default_factory=list, repr=False)
    #: CPU time of the fit (median of the repeats), s: less sensitive than ``tt`` to other load on the machine.
    tt_cpu: float = math.nan

    def converged(self, frac: float, long: bool = True) -> list[bool]:
        """Per demo: final distance below ``frac`` times the initial distance."""
        fin = self.final_dist_long if long else self.final_dist_at_L
        return [bool(f < frac * i) for f, i in zip(fin, self.initial_dist)]


def rmse(reference: Array, reproduction: Array) -> float:
    """Time-indexed RMSE ``sqrt(mean_l |a_l - b_l|^2)`` of two ``(L, dim)`` arrays."""
    if reference.shape != reproduction.shape:
        raise ValueError(f"RMSE needs equal shapes, got {reference.shape} and {reproduction.shape}")
    return float(np.sqrt(np.mean(np.sum((reference - reproduction) ** 2, axis=-1))))


def evaluate(
    method: Method, data: RiemannianDemos, *, long_factor: int = 5, fit: bool = True, tt_repeat: int = 1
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
    for traj, ref in zip(trajs, data.tangent):
        coords = np.asarray(m.log_coords(goal, traj))
        if not np.all(np.isfinite(coords)):
            coords = np.where(np.isfinite(coords), coords, np.inf)
        rep = coords[:n]
        res.repro.append(rep)
        res.rmse.append(rmse(ref, rep) / data.error_scale)
        res.initial_dist.append(float(np.linalg.norm(ref[0])))
        res.final_dist_long.append(float(np.linalg.norm(coords[-1])))
        res.final_dist_at_L.append(float(np.linalg.norm(coords[n - 1])))
    return res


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
) -> tuple[dict[str, dict[str, dict[str, MotionResult]]], list[str]]:
    """Run the benchmark.

    Parameters
    ----------
    manifolds : sequence of {"uq", "spd"}
    motions : sequence of str, optional
        Motion names (default: the 26 of :data:`sdsrm.datasets.LASA_MOTIONS`).
    methods : sequence of str, optional
        Method names (default: every method that applies to the manifold).
    n_components, seed : int
        Passed to every method.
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

    Returns
    -------
    results : dict
        ``results[manifold][method][motion] -> MotionResult``.
    notes : list of str
        Methods skipped and why.
    """
    motions = list(motions) if motions else list(LASA_MOTIONS)
    method_kwargs = method_kwargs or {}
    plan: list[tuple[str, str]] = []
    notes: list[str] = []
    for man in manifolds:
        run, nt = applicable_methods(man, methods)
        notes += [f"[{man}] {x}" for x in nt]
        plan += [(man, n) for n in run]
    datasets = {man: {mo: riemannian_lasa(mo, man) for mo in motions} for man in manifolds}
    bar = Progress(len(plan) * len(motions), enabled=progress)
    results: dict[str, dict[str, dict[str, MotionResult]]] = {man: {} for man in manifolds}
    with _blas_limits():
        for man, name in plan:
            cls = METHODS[name]
            kw = dict(n_components=n_components, seed=seed, **method_kwargs.get(name, {}))
            first = datasets[man][motions[0]]
            cls(first.manifold, **kw).fit(first.demos, first.dt)  # warm-up, untimed
            results[man][name] = {}
            for mo in motions:
                data = datasets[man][mo]
                r = evaluate(cls(data.manifold, **kw), data, long_factor=long_factor, tt_repeat=tt_repeat)
                results[man][name][mo] = r
                if on_result is not None:
                    on_result(man, name, mo, r)
                bar.update(f"{man} {name} {mo}")
    return results, notes


def summarise(results: dict[str, dict[str, dict[str, MotionResult]]]) -> dict[str, Any]:
    """The JSON summary.

    Returns
    -------
    dict
        ``{manifold: {method: {"rmse_mean", "rmse_std", "tt_mean", "tt_std", "conv_10",
        "conv_5", "per_motion": {motion: {"rmse": [4 floats], "tt": float}}}}}``;
        convergence rates are fractions in [0, 1] over all demos (long rollout).
    """
    out: dict[str, Any] = {}
    for man, by_method in results.items():
        out[man] = {}
        for name, by_motion in by_method.items():
            rm = np.array([e for r in by_motion.values() for e in r.rmse])
            tt = np.array([r.tt for r in by_motion.values()])
            c10 = [c for r in by_motion.values() for c in r.converged(0.10)]
            c5 = [c for r in by_motion.values() for c in r.converged(0.05)]
            out[man][name] = {
                "rmse_mean": float(np.mean(rm)),
                "rmse_std": float(np.std(rm)),
                "tt_mean": float(np.mean(tt)),
                "tt_std": float(np.std(tt)),
                "conv_10": float(np.mean(c10)),
                "conv_5": float(np.mean(c5)),
                "per_motion": {
                    mo: {"rmse": [float(e) for e in r.rmse], "tt": float(r.tt)} for mo, r in by_motion.items()
                },
            }
    return out


def _fmt(x: float, nd: int = 3) -> str:
    return "nan" if not np.isfinite(x) else f"{x:.{nd}f}"


def _tt_note(tt_repeat: int) -> str:
    if tt_repeat > 1:
        return f"TT: median of {tt_repeat} fits per motion (wall time of pre-processing + fit)"
    return "TT: wall time of pre-processing + fit per motion"


def format_table(
    results: dict[str, dict[str, dict[str, MotionResult]]],
    notes: Sequence[str] = (),
    *,
    tt_repeat: int = 1,
) -> str:
    """A Table-3-style text table: ours beside the paper's published numbers."""
    summary = summarise(results)
    lines = []
    head = (
        f"{'method':<14} {'RMSE (ours)':>17} {'RMSE (paper)':>15} {'TT s (ours)':>15} "
        f"{'median TT':>10} {'TT s (paper)':>15} {'conv10':>7} {'conv5':>6} {'conv10@L':>8}"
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
                f"{pt:>15} {100 * s['conv_10']:6.1f}% {100 * s['conv_5']:5.1f}% {100 * c10L:7.1f}%"
            )
            shown.add(name)
        for name, p in paper.items():
            if name not in shown:
                tag = "not selected" if name in METHODS else "not run"
                lines.append(f"{name:<14} {tag:>17} {p[0]:.3f}±{p[1]:.3f} {'':>15} {'':>10} {p[2]:.3f}±{p[3]:.3f}")
    lines.append("")
    lines.append(
        "RMSE: goal-tangent coordinates, time-indexed, mean±std over all demos (SPD / 100). "
        f"{_tt_note(tt_repeat)}, BLAS pinned to 1 thread (threadpoolctl), "
        "after one untimed warm-up fit. conv10/conv5: final distance to the goal after a rollout of "
        "5x the demo length below 10 %/5 % of the initial distance; conv10@L: the same at the demo "
        "length. Paper: Table 3 of Saveriano et al. 2023 (published, MATLAB, other machine)."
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
        "| median CPU ms | conv 10 % | conv 5 % | conv 10 % at L |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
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
                f"{100 * s['conv_10']:.1f} % | {100 * s['conv_5']:.1f} % | {100 * c10L:.1f} % |"
            )
        for name, p in paper.items():
            if name not in by_method:
                tag = "not selected" if name in METHODS else "not run"
                out.append(f"| {man} | {name} | {tag} | {p[0]:.3f} ± {p[1]:.3f} | | | {p[2]:.3f} ± {p[3]:.3f} | | | | |")
    n_mot = len(next(iter(next(iter(results.values())).values())))
    out += [
        "",
        f"{n_mot} motions x 4 demos per manifold, K = 10. RMSE: time-indexed, in goal-tangent "
        f"coordinates, mean ± std over all demos (SPD errors / 100). {_tt_note(tt_repeat)}, "
        "after one untimed warm-up fit; the CPU-time column is the process time of the same fit "
        "(less affected by other load on the machine). Convergence: distance to the goal at the end of "
        "a rollout of 5x the demo length below 10 % / 5 % of the initial distance; the last column "
        "applies the 10 % test at the demo length. Paper columns: published Table 3 of Saveriano, "
        "Abu-Dakka & Kyrki (2023), MATLAB on another machine.",
        "",
    ]
    for k, v in NOT_IMPLEMENTED.items():
        out.append(f"- {k}: not run: {v}.")
    for n in notes:
        out.append(f"- note: {n}")
    out.append("")
    return "\n".join(out)
