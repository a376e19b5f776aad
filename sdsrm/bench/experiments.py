"""The smaller experiments: data efficiency (paper, Fig. 8), goal vs fixed tangent space on
``S^2`` (paper, Section 5.4, Fig. 5), and how the reproduction rule moves the Riemannian LASA
errors of SDS-RM and the Euclidean baselines (``sdsrm-bench rollouts``)."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..datasets import LASA_MOTIONS, RiemannianDemos, n_shape_s2, riemannian_lasa
from .methods import METHODS, resolve_method
from .rlasa import PAPER_TABLE3, Progress, _blas_limits, rmse, run_rlasa, summarise

Array = NDArray[np.float64]


# ------------------------------------------------------------------------ data efficiency
@dataclass
class EfficiencyResult:
    """One method on one motion: trained on 101 samples, reproduced at both sampling times.

    Attributes
    ----------
    rmse_sub : list of float
        Per demo, reproduction with the training ``dt = 0.03`` (101 samples) against the
        subsampled demos.
    rmse_full : list of float
        Per demo, reproduction with ``dt = 0.003`` (1000 samples, no re-training) against the
        original 1000-sample demos.
    tt : float
        Training time (s).
    """

    rmse_sub: list[float]
    rmse_full: list[float]
    tt: float
    sub: list[Array] = field(default_factory=list, repr=False)
    full: list[Array] = field(default_factory=list, repr=False)
    repro_full: list[Array] = field(default_factory=list, repr=False)


def run_efficiency(
    manifold: str = "uq",
    motions: Sequence[str] | None = None,
    methods: Sequence[str] | None = None,
    *,
    n_components: int = 10,
    seed: int = 0,
    progress: bool = True,
) -> dict[str, dict[str, EfficiencyResult]]:
    """The data-efficiency test.

    Each method learns from the subsampled demos (every 10th sample plus the last: 101 samples,
    ``dt = 0.03``) and reproduces every demo from its first point twice: 101 steps at the
    training ``dt``, and 1000 steps at ``dt = 0.003``, i.e. only the sampling time changes.

    Returns
    -------
    dict
        ``results[method][motion] -> EfficiencyResult``.
    """
    motions = list(motions) if motions else list(LASA_MOTIONS)
    names = [resolve_method(n).name for n in methods] if methods else ["SDS-RM"]
    names = [n for n in names if manifold in METHODS[n].manifolds and METHODS[n].available()[0]]
    bar = Progress(len(names) * len(motions), enabled=progress)
    out: dict[str, dict[str, EfficiencyResult]] = {}
    with _blas_limits():
        for name in names:
            cls = METHODS[name]
            out[name] = {}
            for mo in motions:
                sub = riemannian_lasa(mo, manifold, subsample=True)
                full = riemannian_lasa(mo, manifold, subsample=False)
                meth = cls(sub.manifold, n_components=n_components, seed=seed)
                t0 = time.perf_counter()
                meth.fit(sub.demos, sub.dt)
                tt = time.perf_counter() - t0
                res = EfficiencyResult([], [], tt, sub=sub.tangent, full=full.tangent)
                rep_sub = meth.reproduce_many(np.stack([d[0] for d in sub.demos]), sub.n_samples, sub.dt)
                rep_full = meth.reproduce_many(np.stack([d[0] for d in full.demos]), full.n_samples, full.dt)
                for k in range(len(sub.demos)):
                    r_sub = sub.manifold.log_coords(sub.goal, rep_sub[k])
                    r_full = full.manifold.log_coords(full.goal, rep_full[k])
                    res.rmse_sub.append(rmse(sub.tangent[k], r_sub) / sub.error_scale)
                    res.rmse_full.append(rmse(full.tangent[k], r_full) / full.error_scale)
                    res.repro_full.append(r_full)
                out[name][mo] = res
                bar.update(f"{manifold} {name} {mo}")
    return out


def format_efficiency(results: dict[str, dict[str, EfficiencyResult]], manifold: str) -> str:
    """A text table of the data-efficiency test."""
    lines = [
        f"Data efficiency on {manifold}: trained on 101-sample demos (dt = 0.03 s); reproduced with "
        "dt = 0.03 s (101 samples) and, without re-training, dt = 0.003 s (1000 samples).",
        f"{'method':<14} {'RMSE 101 @0.03':>18} {'RMSE 1000 @0.003':>18} {'TT s':>8}",
    ]
    for name, by_motion in results.items():
        a = np.array([e for r in by_motion.values() for e in r.rmse_sub])
        b = np.array([e for r in by_motion.values() for e in r.rmse_full])
        tt = np.median([r.tt for r in by_motion.values()])
        lines.append(f"{name:<14} {a.mean():>9.4f}±{a.std():.4f} {b.mean():>10.4f}±{b.std():.4f} {tt:8.4f}")
    return "\n".join(lines)


# ------------------------------------------------------------------- S^2: goal vs fixed TS
@dataclass
class SphereResult:
    """One tangent-space choice on the "N" of :func:`sdsrm.datasets.n_shape_s2`.

    Attributes
    ----------
    rmse : list of float
        Per demo, time-indexed RMSE in goal-tangent coordinates (rad).
    geodesic_rmse : list of float
        Per demo, ``sqrt(mean_l dist(x_demo_l, x_repro_l)^2)`` (rad).
    final_dist : list of float
        Distance to the goal at the end of a rollout of 5x the demo length (rad).
    repro : list of arrays, each shape (L, 3)
        Reproductions on the sphere.
    """

    rmse: list[float]
    geodesic_rmse: list[float]
    final_dist: list[float]
    tt: float
    repro: list[Array] = field(default_factory=list, repr=False)


def run_sphere(
    data: RiemannianDemos | None = None,
    *,
    n_components: int = 10,
    seed: int = 0,
    variants: Sequence[Literal["goal", "fixed"]] = ("goal", "fixed"),
    model_kwargs: dict[str, Any] | None = None,
) -> tuple[RiemannianDemos, dict[str, SphereResult]]:
    """Learn the S^2 "N" with ``SDSRM(..., tangent_space=v)`` for each variant.

    ``"goal"`` is the tangent space at the goal (the released code's choice, equivalent to the
    paper's current tangent space up to parallel transport); ``"fixed"`` is the single tangent
    space at the north pole ``(0, 0, 1)`` (the Lie algebra of the paper's comparison).

    Returns
    -------
    data : RiemannianDemos
    results : dict
        ``results[variant] -> SphereResult``.
    """
    from ..model import SDSRM

    data = data if data is not None else n_shape_s2()
    m = data.manifold
    out: dict[str, SphereResult] = {}
    with _blas_limits():
        for v in variants:
            t0 = time.perf_counter()
            model = SDSRM(m, n_components=n_components, tangent_space=v, seed=seed, **(model_kwargs or {}))
            model.fit(cast("list[ArrayLike]", data.demos), data.dt)
            tt = time.perf_counter() - t0
            x0 = np.stack([d[0] for d in data.demos])
            traj = np.asarray(model.rollout(x0, 5 * data.n_samples, data.dt))  # (D, 5L, 3)
            res = SphereResult([], [], [], tt)
            for k, d in enumerate(data.demos):
                rep = traj[k, : data.n_samples]
                res.repro.append(rep)
                res.rmse.append(rmse(data.tangent[k], m.log_coords(data.goal, rep)))
                res.geodesic_rmse.append(float(np.sqrt(np.mean(m.dist(d, rep) ** 2))))
                res.final_dist.append(float(m.dist(data.goal, traj[k, -1])))
            out[v] = res
    return data, out


SPHERE_LABELS = {
    "goal": "tangent space at the goal",
    "fixed": "fixed tangent space at the north pole (Lie algebra)",
}


def format_sphere(data: RiemannianDemos, results: dict[str, SphereResult]) -> str:
    """A text table of the S^2 comparison."""
    lines = [
        f"S^2 'N' ({data.description}); {len(data.demos)} demos x {data.n_samples} samples",
        f"{'chart':<52} {'RMSE goal-TS rad':>18} {'geodesic RMSE':>15} {'max final dist':>15} {'TT s':>7}",
    ]
    for v, r in results.items():
        a, g = np.array(r.rmse), np.array(r.geodesic_rmse)
        lines.append(
            f"{SPHERE_LABELS.get(v, v):<52} {a.mean():>9.4f}±{a.std():.4f} {g.mean():>8.4f}±{g.std():.4f} "
            f"{max(r.final_dist):15.2e} {r.tt:7.3f}"
        )
    return "\n".join(lines)


# ------------------------------------------------- reproduction rules on Riemannian LASA
#: The reproduction rules compared by :func:`run_rollouts`: (label, method keyword arguments).
ROLLOUT_VARIANTS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("stateful (ours)", {"rollout": "stateful"}),
    ("open loop (released scripts)", {"rollout": "open-loop"}),
    ("eq. 11, swapped-GMR inverse", {"rollout": "eq11-gmr"}),
    ("eq. 11, swapped-GMR inverse, k = L dt / 5", {"rollout": "eq11-gmr", "gain": 0.606}),
    ("eq. 11, exact Newton inverse", {"rollout": "eq11-newton"}),
)
#: The methods compared on each manifold: SDS-RM and the Euclidean baseline of the paper.
ROLLOUT_METHODS = {"uq": ("SDS-RM", "DS+Normalize"), "spd": ("SDS-RM", "DS+Cholesky")}


def run_rollouts(
    manifolds: Sequence[str] = ("uq", "spd"),
    motions: Sequence[str] | None = None,
    *,
    variants: Sequence[tuple[str, dict[str, Any]]] = ROLLOUT_VARIANTS,
    n_components: int = 10,
    seed: int = 0,
    long_factor: int = 5,
    progress: bool = True,
    n_jobs: int = 1,
) -> dict[tuple[str, str, str], dict[str, Any]]:
    """The paper's protocol for SDS-RM and the Euclidean baseline under each reproduction rule.

    The model is fitted the same way in every row; only :meth:`Method.reproduce_many` changes
    (see :data:`sdsrm.bench.methods.ROLLOUTS`).

    Returns
    -------
    dict
        ``{(manifold, method, variant label): summary entry}`` (:func:`sdsrm.bench.rlasa.summarise`).
    """
    out: dict[tuple[str, str, str], dict[str, Any]] = {}
    for label, kw in variants:
        for man in manifolds:
            names = list(ROLLOUT_METHODS[man])
            results, _ = run_rlasa(
                [man],
                motions,
                names,
                n_components=n_components,
                seed=seed,
                long_factor=long_factor,
                progress=progress,
                method_kwargs={n: dict(kw) for n in names},
                n_perturbed=0,
                n_jobs=n_jobs,
            )
            for name, entry in summarise(results)[man].items():
                out[(man, name, label)] = entry
    return out


def format_rollouts(results: dict[tuple[str, str, str], dict[str, Any]]) -> str:
    """A text table of :func:`run_rollouts` with the paper's Table 3 RMSE beside each method."""
    lines = [
        f"{'manifold':<8} {'method':<13} {'reproduction':<42} {'RMSE':>13} {'RMSE (paper)':>13} "
        f"{'DTWD':>13} {'conv 10 %':>9}"
    ]
    for (man, name, label), e in sorted(results.items(), key=lambda kv: (kv[0][0], kv[0][1] != "SDS-RM")):
        p = PAPER_TABLE3.get(man, {}).get(name)
        paper = f"{p[0]:.3f}±{p[1]:.3f}" if p else "-"
        lines.append(
            f"{man:<8} {name:<13} {label:<42} {e['rmse_mean']:>7.3f}±{e['rmse_std']:.3f} {paper:>13} "
            f"{e['dtwd_mean']:>7.3f}±{e['dtwd_std']:.3f} {100 * e['conv_10']:8.1f}%"
        )
    lines.append(
        "Same fits in every row (K = 10, this implementation's EM); only the reproduction differs. stateful: "
        "the (a, r) reproduction of sdsrm.SDSRM; open loop: a follows the base DS, b = psi(a) + dt J_psi(a)(-k a); "
        "eq. 11: db/dt = -k J_psi(a) a with a = psi^-1(b) at the current point, explicit Euler, the point "
        "projected onto the manifold after every step (normalised quaternion, rebuilt Cholesky factor). "
        "conv 10 %: after a rollout of 5x the demo length."
    )
    return "\n".join(lines)
