"""``sdsrm-bench``: the benchmarks of SDS-RM.

Subcommands
-----------
``rlasa``       the Riemannian LASA benchmark (paper, Table 3 and Fig. 6)
``efficiency``  train on 101-sample demos, reproduce the 1000-sample ones (paper, Fig. 8)
``s2``          tangent space at the goal vs one fixed tangent space on S^2 (paper, 5.4, Fig. 5)
``rollouts``    SDS-RM and the Euclidean baselines under each reproduction rule (Table 3's gap)
``perf``        timing of the core (delegated to :mod:`sdsrm.bench.perf`)

Examples
--------
::

    sdsrm-bench rlasa --manifold both --json results.json --plots figures/
    sdsrm-bench rlasa --manifold uq --motions Angle CShape --methods SDS-RM R-GMM
    sdsrm-bench rlasa --jobs 2                                   # motions in 2 local processes
    sdsrm-bench rlasa --backend dask --scheduler tcp://host:8786 # on an existing Dask cluster
    sdsrm-bench rlasa --manifold uq --methods E-FLOW --motions Angle   # slow, needs torch
    sdsrm-bench efficiency --plots figures/
    sdsrm-bench s2 --plots figures/
"""

from __future__ import annotations

import argparse
import json
import platform
import re
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from sdsrm.fileio import write_output

RLASA_MANIFOLDS = {"uq": ("uq",), "spd": ("spd",), "both": ("uq", "spd")}


def machine_description() -> str:
    """CPU model, core count, Python and numpy versions, e.g. for results files."""
    import os

    import numpy as np

    cpu = platform.processor() or "unknown CPU"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        load = ", load average %.2f" % os.getloadavg()[0]
    except OSError:  # pragma: no cover
        load = ""
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, numpy {np.__version__}{load}"


def _load() -> str:
    import os

    try:
        return "load average %.2f" % os.getloadavg()[0]
    except OSError:  # pragma: no cover
        return "load average unknown"


def _parse_kw(items: Sequence[str] | None) -> dict[str, Any]:
    """``["gain=1.0", "inverse=gmr"]`` -> ``{"gain": 1.0, "inverse": "gmr"}``."""
    out: dict[str, Any] = {}
    for item in items or []:
        if "=" not in item:
            raise SystemExit(f"sdsrm-bench: error: expected KEY=VALUE, got {item!r}")
        k, v = item.split("=", 1)
        val: Any = v
        for conv in (int, float):
            try:
                val = conv(v)
                break
            except ValueError:
                continue
        if v in ("None", "none"):
            val = None
        out[k.strip()] = val
    return out


def _parse_method_kw(items: Sequence[str] | None) -> dict[str, dict[str, Any]]:
    """``["FDM:n_kernels=100"]`` -> ``{"FDM": {"n_kernels": 100}}`` (method names resolved)."""
    from .methods import resolve_method

    out: dict[str, dict[str, Any]] = {}
    for item in items or []:
        name, sep, kv = item.partition(":")
        if not sep:
            raise SystemExit(f"sdsrm-bench: error: expected METHOD:KEY=VALUE, got {item!r}")
        try:
            method = resolve_method(name).name
        except ValueError as exc:
            raise SystemExit(f"sdsrm-bench: error: {exc}") from None
        out.setdefault(method, {}).update(_parse_kw([kv]))
    return out


def _check_motions(motions: Sequence[str] | None) -> list[str] | None:
    if not motions:
        return None
    from ..datasets import available_motions

    valid = available_motions()
    for m in motions:
        if m not in valid:
            raise SystemExit(f"sdsrm-bench: error: unknown LASA motion {m!r}; valid names: {', '.join(valid)}")
    return list(motions)


def _check_methods(methods: Sequence[str] | None) -> list[str] | None:
    if not methods:
        return None
    from .methods import resolve_method

    try:
        return [resolve_method(m).name for m in methods]
    except ValueError as exc:
        raise SystemExit(f"sdsrm-bench: error: {exc}") from None


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]+", "_", name).strip("_")


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--n-components", type=int, default=10, help="Gaussians per model (default 10, as in the paper)")
    p.add_argument("--seed", type=int, default=0, help="seed of the GMM initialisation")
    p.add_argument("--plots", metavar="DIR", help="write PNG figures into DIR")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``sdsrm-bench``."""
    from .methods import METHODS

    parser = argparse.ArgumentParser(prog="sdsrm-bench", description="Benchmarks of SDS-RM (Saveriano et al. 2023).")
    sub = parser.add_subparsers(dest="command", required=True, metavar="{rlasa,efficiency,s2,rollouts,perf}")

    p = sub.add_parser("rlasa", help="Riemannian LASA benchmark (Table 3, Fig. 6)")
    p.add_argument("--manifold", choices=sorted(RLASA_MANIFOLDS), default="both")
    p.add_argument("--motions", nargs="+", metavar="NAME", help="LASA motions (default: the 26 of the paper)")
    p.add_argument(
        "--methods", nargs="+", metavar="NAME", help=f"methods (default: all that apply): {', '.join(METHODS)}"
    )
    p.add_argument("--json", metavar="FILE", help="write the summary as JSON")
    p.add_argument("--markdown", metavar="FILE", help="write the table as a Markdown section (e.g. docs/results.md)")
    p.add_argument(
        "--tt-repeat", type=int, default=1, help="fits per motion for the training time, median reported (default 1)"
    )
    p.add_argument("--long-factor", type=int, default=5, help="convergence rollout length in demo lengths (default 5)")
    p.add_argument(
        "--sdsrm-kw",
        nargs="+",
        metavar="KEY=VALUE",
        help="extra keyword arguments of sdsrm.SDSRM for the SDS-RM method, e.g. gain=1.0 reg=1e-6",
    )
    p.add_argument(
        "--method-kw",
        nargs="+",
        metavar="METHOD:KEY=VALUE",
        help="extra keyword arguments of any method, e.g. DS+Normalize:rollout=stateless FDM:n_kernels=100",
    )
    p.add_argument(
        "--n-perturbed",
        type=int,
        default=10,
        help="perturbed starts per motion for the second protocol (default 10; 0: none)",
    )
    p.add_argument(
        "--perturb-distance",
        type=float,
        default=0.1,
        help="tangent distance of the perturbed starts from a demo's first point, in RMSE units (default 0.1)",
    )
    p.add_argument(
        "--jobs",
        type=int,
        default=None,
        help="motions fitted in parallel (joblib; -1: all cores or all Dask workers; default 1, with dask -1)",
    )
    p.add_argument(
        "--backend",
        choices=["loky", "dask"],
        default="loky",
        help="loky: local worker processes; dask: an existing Dask cluster at --scheduler (default loky)",
    )
    p.add_argument("--scheduler", metavar="ADDRESS", help="address of a running Dask scheduler, e.g. tcp://host:8786")
    _add_common(p)

    p = sub.add_parser("efficiency", help="data efficiency: train on 101 samples, reproduce 1000 (Fig. 8)")
    p.add_argument("--manifold", choices=["uq", "spd"], default="uq")
    p.add_argument("--motions", nargs="+", metavar="NAME", help="LASA motions (default: the 26 of the paper)")
    p.add_argument("--methods", nargs="+", metavar="NAME", help="methods (default: SDS-RM)")
    p.add_argument("--json", metavar="FILE", help="write per-motion RMSEs as JSON")
    p.add_argument("--markdown", metavar="FILE", help="append the table as a Markdown section to FILE")
    _add_common(p)

    p = sub.add_parser("s2", help="S^2 'N': goal tangent space vs fixed tangent space (Section 5.4)")
    p.add_argument("--span", type=float, default=120.0, help="latitude span of the N in degrees (default 120)")
    p.add_argument("--n-demos", type=int, default=7, help="demos of the N, 1 to 7 (default 7)")
    p.add_argument("--json", metavar="FILE", help="write the results as JSON")
    p.add_argument("--markdown", metavar="FILE", help="append the table as a Markdown section to FILE")
    _add_common(p)

    p = sub.add_parser("rollouts", help="SDS-RM and the Euclidean baselines under each reproduction rule")
    p.add_argument("--manifold", choices=sorted(RLASA_MANIFOLDS), default="both")
    p.add_argument("--motions", nargs="+", metavar="NAME", help="LASA motions (default: the 26 of the paper)")
    p.add_argument("--jobs", type=int, default=1, help="motions fitted in parallel (joblib; default 1)")
    p.add_argument("--markdown", metavar="FILE", help="append the table as a Markdown section to FILE")
    _add_common(p)

    try:
        from .perf import add_arguments as perf_add_arguments
    except ImportError as exc:
        p = sub.add_parser("perf", help="timing of the core (sdsrm.bench.perf is not available)")
        p.add_argument("rest", nargs=argparse.REMAINDER)
        p.set_defaults(perf_missing=str(exc))
    else:
        p = sub.add_parser("perf", help="timing of the core (sdsrm.bench.perf)")
        perf_add_arguments(p)
    return parser


# ----------------------------------------------------------------------------- commands
_MD_HEADER = (
    "# Benchmark results\n\n"
    "Measured by `sdsrm-bench` (the numbers below are its output, not hand-written). The first "
    "section is written by `sdsrm-bench rlasa --markdown`, the others are appended by "
    "`sdsrm-bench s2 --markdown`, `sdsrm-bench efficiency --markdown` and "
    "`sdsrm-bench rollouts --markdown` (run them in this order).\n\n"
)


def _command_line(argv: Sequence[str]) -> str:
    import shlex

    return "sdsrm-bench " + " ".join(shlex.quote(a) for a in argv)


def _append_markdown(path_str: str, title: str, argv: Sequence[str], text: str) -> None:
    path = Path(path_str)
    path.parent.mkdir(parents=True, exist_ok=True)
    section = (
        f"\n{title}\n\nRegenerate with:\n\n```\n{_command_line(argv)}\n```\n\n"
        f"Machine: {machine_description()} (at the end of the run).\n\n```\n{text}\n```\n"
    )
    with path.open("a") as f:
        f.write(section)
    print(f"appended to {path}")


def cmd_rlasa(args: argparse.Namespace) -> int:
    """Run the Riemannian LASA benchmark and print the table."""
    from ..datasets import LASA_MOTIONS, riemannian_lasa
    from .rlasa import MANIFOLD_LABELS, format_table, run_rlasa, summarise

    manifolds = RLASA_MANIFOLDS[args.manifold]
    motions = _check_motions(args.motions)
    methods = _check_methods(args.methods)
    kw = _parse_kw(args.sdsrm_kw)
    method_kwargs = _parse_method_kw(args.method_kw)
    if kw:
        method_kwargs.setdefault("SDS-RM", {}).update(kw)
    if args.backend == "dask" and not args.scheduler:
        raise SystemExit("sdsrm-bench: error: --backend dask needs --scheduler ADDRESS (a running Dask scheduler)")
    if args.jobs is None:
        args.jobs = -1 if args.backend == "dask" else 1
    machine_start = machine_description()
    print(f"sdsrm-bench rlasa on {machine_start}")
    print("BLAS/OpenMP thread pools pinned to 1 thread (threadpoolctl) for every method while timing.")
    if args.jobs != 1 or args.backend == "dask":
        where = f"Dask cluster {args.scheduler}" if args.backend == "dask" else "local worker processes"
        count = "all workers' threads" if args.jobs == -1 and args.backend == "dask" else f"{args.jobs} jobs"
        print(f"Motions run in parallel: {count} on {where}; each job times its own fits.")
    for name, options in method_kwargs.items():
        print(f"{name} options: {options}")
    sys.stdout.flush()
    try:
        results, notes = run_rlasa(
            manifolds,
            motions,
            methods,
            n_components=args.n_components,
            seed=args.seed,
            long_factor=args.long_factor,
            tt_repeat=args.tt_repeat,
            progress=not args.no_progress,
            method_kwargs=method_kwargs or None,
            n_perturbed=args.n_perturbed,
            perturb_distance=args.perturb_distance,
            n_jobs=args.jobs,
            backend=args.backend,
            scheduler=args.scheduler,
        )
    except RuntimeError as exc:
        raise SystemExit(f"sdsrm-bench: error: {exc}") from None
    protocol = dict(n_perturbed=args.n_perturbed, perturb_distance=args.perturb_distance)
    print(format_table(results, notes, tt_repeat=args.tt_repeat, **protocol))
    summary = summarise(results)
    for man, by_method in results.items():
        for name, by_motion in by_method.items():
            import numpy as np

            med = float(np.median([r.tt for r in by_motion.values()]))
            cpu = float(np.median([r.tt_cpu for r in by_motion.values()]))
            print(f"[{man}] {name}: median training time per motion {1000 * med:.1f} ms (CPU time {1000 * cpu:.1f} ms)")
    if args.json:
        path = write_output(args.json, json.dumps(summary, indent=2) + "\n")
        print(f"wrote {path}")
    if args.markdown:
        from .methods import sdsrm_settings
        from .rlasa import format_markdown

        path = write_output(
            args.markdown,
            _MD_HEADER
            + format_markdown(
                results,
                notes,
                command=_command_line(args.argv),
                machine=f"{machine_start} at the start, {_load()} at the end",
                tt_repeat=args.tt_repeat,
                settings=sdsrm_settings(
                    n_components=args.n_components, seed=args.seed, **method_kwargs.get("SDS-RM", {})
                ),
                **protocol,
            ),
        )
        print(f"wrote {path}")
    if args.plots:
        from .plots import plot_motion_grid

        names = motions or list(LASA_MOTIONS)
        for man, by_method in results.items():
            data = {mo: riemannian_lasa(mo, man) for mo in names}
            for name, by_motion in by_method.items():
                out = plot_motion_grid(
                    {mo: data[mo].tangent for mo in names},
                    {mo: by_motion[mo].repro for mo in names},
                    Path(args.plots) / f"rlasa_{man}_{_safe(name)}.png",
                    title=(
                        f"{name} on {MANIFOLD_LABELS.get(man, man)}\n"
                        "demos dashed, reproductions solid (goal-tangent coords 1-2)"
                    ),
                    scale=data[names[0]].error_scale,
                )
                print(f"wrote {out}")
    return 0


def cmd_efficiency(args: argparse.Namespace) -> int:
    """Run the data-efficiency test."""
    import numpy as np

    from .experiments import format_efficiency, run_efficiency

    motions = _check_motions(args.motions)
    methods = _check_methods(args.methods)
    print(f"sdsrm-bench efficiency on {machine_description()}; BLAS pinned to 1 thread")
    sys.stdout.flush()
    res = run_efficiency(
        args.manifold, motions, methods, n_components=args.n_components, seed=args.seed, progress=not args.no_progress
    )
    print(format_efficiency(res, args.manifold))
    if args.markdown:
        _append_markdown(
            args.markdown,
            "## Data efficiency (paper, Fig. 8)",
            args.argv,
            format_efficiency(res, args.manifold),
        )
    if args.json:
        path = write_output(
            args.json,
            json.dumps(
                {
                    name: {mo: {"rmse_sub": r.rmse_sub, "rmse_full": r.rmse_full, "tt": r.tt} for mo, r in by.items()}
                    for name, by in res.items()
                },
                indent=2,
            )
            + "\n",
        )
        print(f"wrote {path}")
    if args.plots:
        from .plots import plot_efficiency

        scale = 100.0 if args.manifold == "spd" else 1.0
        for name, by in res.items():
            panels = [(mo, np.zeros(0), r.sub, r.full, r.repro_full) for mo, r in by.items()]
            out = plot_efficiency(
                panels, Path(args.plots) / f"efficiency_{args.manifold}_{_safe(name)}.png", scale=scale
            )
            print(f"wrote {out}")
    return 0


def cmd_s2(args: argparse.Namespace) -> int:
    """Run the goal vs fixed tangent-space comparison on S^2."""
    import numpy as np

    from ..datasets import n_shape_s2
    from .experiments import SPHERE_LABELS, format_sphere, run_sphere

    try:
        data = n_shape_s2(span_deg=args.span, n_demos=args.n_demos)
    except ValueError as exc:
        raise SystemExit(f"sdsrm-bench s2: error: {exc}") from None
    data, res = run_sphere(data, n_components=args.n_components, seed=args.seed)
    print(format_sphere(data, res))
    if args.markdown:
        _append_markdown(
            args.markdown,
            "## Goal vs fixed tangent space on S^2 (paper, Section 5.4)",
            args.argv,
            format_sphere(data, res),
        )
    if args.json:
        path = write_output(
            args.json,
            json.dumps(
                {
                    v: {
                        "rmse": r.rmse,
                        "rmse_mean": float(np.mean(r.rmse)),
                        "geodesic_rmse": r.geodesic_rmse,
                        "final_dist": r.final_dist,
                        "tt": r.tt,
                    }
                    for v, r in res.items()
                },
                indent=2,
            )
            + "\n",
        )
        print(f"wrote {path}")
    if args.plots:
        from .plots import plot_sphere_comparison

        out = plot_sphere_comparison(
            data.demos,
            {SPHERE_LABELS[v]: r.repro for v, r in res.items()},
            data.goal,
            Path(args.plots) / "s2_goal_vs_fixed.png",
            errors={SPHERE_LABELS[v]: float(np.mean(r.rmse)) for v, r in res.items()},
        )
        print(f"wrote {out}")
    return 0


def cmd_rollouts(args: argparse.Namespace) -> int:
    """Run SDS-RM and the Euclidean baselines under each reproduction rule."""
    from .experiments import format_rollouts, run_rollouts

    motions = _check_motions(args.motions)
    print(f"sdsrm-bench rollouts on {machine_description()}")
    sys.stdout.flush()
    res = run_rollouts(
        RLASA_MANIFOLDS[args.manifold],
        motions,
        n_components=args.n_components,
        seed=args.seed,
        progress=not args.no_progress,
        n_jobs=args.jobs,
    )
    text = format_rollouts(res)
    print(text)
    if args.markdown:
        _append_markdown(args.markdown, "## The reproduction rule and the Euclidean baselines", args.argv, text)
    return 0


def cmd_perf(args: argparse.Namespace) -> int:
    """Delegate to :func:`sdsrm.bench.perf.run`."""
    missing = getattr(args, "perf_missing", None)
    if missing is not None:
        print(f"sdsrm-bench perf: sdsrm.bench.perf is not available ({missing})", file=sys.stderr)
        return 2
    from .perf import run

    rc = run(args)
    return int(rc) if isinstance(rc, int) else 0


COMMANDS = {"rlasa": cmd_rlasa, "efficiency": cmd_efficiency, "s2": cmd_s2, "rollouts": cmd_rollouts, "perf": cmd_perf}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``sdsrm-bench``; returns the exit code."""
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv)
    args.argv = argv
    return COMMANDS[args.command](args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
