"""``sdsrm-bench perf``: speed of fitting, evaluating and rolling out SDS-RM on this machine.

Every figure is the median of repeated runs in this process, with BLAS pinned to one thread
(small matrices are slower with threads on 2 cores). Ratios compare against a baseline run in
the same process: the vectorised 100-start rollout against 100 single rollouts in a loop, the
velocity call against one evaluation of ``psi`` and its Jacobian, and the C kernels
(:mod:`sdsrm.native`) against the numpy code they accelerate.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from sdsrm.fileio import write_output

from .. import native
from ..example import demo_orientations
from ..manifolds import UnitQuaternion
from ..model import SDSRM

#: The project's speed targets, printed beside the measurements.
TARGETS_MS = {"fit_101": 20.0, "fit_1000": 100.0, "velocity": 0.030, "rollout_1000": 30.0}
#: The paper's reported training time on the Riemannian LASA UQ data (Table 3).
PAPER_FIT_S = 0.755


def median_time(fn: Callable[[], Any], repeat: int, warmup: int = 1) -> float:
    """Median wall time of ``fn()`` in seconds over ``repeat`` runs."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``sdsrm-bench perf``."""
    parser.add_argument("--repeat", type=int, default=21, help="runs per figure (median)")
    parser.add_argument("--components", type=int, default=10)
    parser.add_argument("--json", metavar="FILE", help="also write the figures as JSON")


def measure(repeat: int = 21, n_components: int = 10) -> dict[str, float]:
    """Run every measurement; returns seconds per operation (and ratios)."""
    m = UnitQuaternion()
    demos_101 = demo_orientations(4, 101)
    demos_1000 = demo_orientations(4, 1000)
    out: dict[str, float] = {}
    out["fit_101"] = median_time(lambda: SDSRM(m, n_components).fit(demos_101, 0.03), repeat)
    out["fit_1000"] = median_time(lambda: SDSRM(m, n_components).fit(demos_1000, 0.003), max(3, repeat // 3))
    model = SDSRM(m, n_components).fit(demos_101, 0.03)
    x = demos_101[0][30]
    a = model.to_chart(x)
    out["velocity"] = median_time(lambda: model.velocity(x), repeat * 20)
    out["psi_with_jacobian"] = median_time(lambda: model.psi_with_jacobian(a), repeat * 20)
    many = np.concatenate(demos_101)[::2]  # 202 points along the demonstrations
    out["velocity_batched_per_point"] = median_time(lambda: model.velocity(many), max(3, repeat // 3)) / len(many)
    out["rollout_1000"] = median_time(lambda: model.rollout(demos_101[1][0], 1000), repeat)
    rng = np.random.default_rng(0)
    c = rng.normal(size=(100, 3))
    c *= rng.uniform(0.1, 2.5, size=(100, 1)) / np.linalg.norm(c, axis=1, keepdims=True)
    starts = m.exp_coords(model.goal, c)
    out["rollout_100x1000_vectorised"] = median_time(lambda: model.rollout(starts, 1000), max(3, repeat // 3))
    out["rollout_100x1000_looped"] = median_time(lambda: [model.rollout(s, 1000) for s in starts], 3)
    out["step_online"] = median_time(lambda: model.start(x).step(), repeat * 5)
    out["em_iterations"] = float(model.n_iter_)
    if native.enabled:
        # The same calls on the numpy code, for the ratios.
        native.enabled = False
        try:
            out["numpy_velocity"] = median_time(lambda: model.velocity(x), repeat * 5)
            out["numpy_fit_101"] = median_time(lambda: SDSRM(m, n_components).fit(demos_101, 0.03), repeat)
            out["numpy_step_online"] = median_time(lambda: model.start(x).step(), repeat * 5)
        finally:
            native.enabled = True
    return out


def run(args: argparse.Namespace) -> int:
    """Print the figures (and write JSON if asked)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - threadpoolctl is a dependency of the benchmark
        threadpool_limits = None
    print(
        f"sdsrm-bench perf on {platform.processor() or platform.machine()}, {platform.python_version()}, numpy "
        f"{np.__version__}"
    )
    print(
        f"medians of {args.repeat} runs; BLAS limited to 1 thread"
        if threadpool_limits
        else "medians (BLAS threads not limited)"
    )
    if threadpool_limits is not None:
        with threadpool_limits(limits=1):
            res = measure(args.repeat, args.components)
    else:
        res = measure(args.repeat, args.components)
    if native.enabled:
        print("C kernels (sdsrm._native): on; the ratios compare them with the numpy code in this process")
    else:
        print(
            "C kernels (sdsrm._native): "
            + ("off (SDSRM_NATIVE=0)" if native.AVAILABLE else "not built")
            + "; numpy code only"
        )
    ms = {k: v * 1e3 for k, v in res.items() if k != "em_iterations"}

    def vs_numpy(key: str) -> str:
        return f"; {res['numpy_' + key] / res[key]:.1f}x faster than numpy" if "numpy_" + key in res else ""

    rows = [
        (
            "fit, 4 demos x 101 samples, K=%d" % args.components,
            ms["fit_101"],
            f"<= {TARGETS_MS['fit_101']:g} ms",
            f"paper {PAPER_FIT_S * 1e3:.0f} ms: {PAPER_FIT_S * 1e3 / ms['fit_101']:.0f}x faster" + vs_numpy("fit_101"),
        ),
        ("fit, 4 demos x 1000 samples", ms["fit_1000"], f"<= {TARGETS_MS['fit_1000']:g} ms", ""),
        (
            "velocity(x), one point",
            ms["velocity"] * 1e3,
            f"<= {TARGETS_MS['velocity'] * 1e3:g} us",
            f"{res['velocity'] / res['psi_with_jacobian']:.1f}x one psi+Jacobian" + vs_numpy("velocity"),
        ),
        ("velocity(x), 202 points batched, per point", ms["velocity_batched_per_point"] * 1e3, "", ""),
        ("rollout, 1000 steps", ms["rollout_1000"], f"<= {TARGETS_MS['rollout_1000']:g} ms", ""),
        (
            "rollout, 100 starts x 1000 steps (vectorised)",
            ms["rollout_100x1000_vectorised"],
            "",
            f"{res['rollout_100x1000_looped'] / res['rollout_100x1000_vectorised']:.1f}x faster than a loop",
        ),
        ("online step (start + 1 step)", ms["step_online"] * 1e3, "", vs_numpy("step_online").lstrip("; ")),
    ]
    print(f"{'what':48s} {'median':>12s}  {'target':>12s}  note")
    for name, value, target, note in rows:
        unit = "us" if "us" in target or name.startswith(("velocity", "online")) else "ms"
        print(f"{name:48s} {value:9.2f} {unit:2s}  {target:>12s}  {note}")
    print(f"EM iterations: {int(res['em_iterations'])}")
    if args.json:
        write_output(args.json, json.dumps(res, indent=2))
    return 0
