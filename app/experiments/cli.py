"""``sdsrm-sim``: headless checks of the simulated Panda.

``sdsrm-sim info``   model summary (joints, actuators, scene objects, TCP pose at home).
``sdsrm-sim bench``  real-time factor (see :mod:`app.robot.bench`; extra options are passed on).
``sdsrm-sim stack [--plots DIR] [--json FILE] [--duration S] [--skill-rate HZ] [--seed N] [--runs ...]``
    the bottle-stacking experiment (see :mod:`app.experiments.experiment`): a table of the per-run figures
    with the targets and PASS/FAIL; exit status 1 if a target is missed.
``sdsrm-sim drill [--plots DIR] [--json FILE] [--force N] [--torque NM] [--load-start S] [--load-duration S] ...``
    the drilling experiment (see :mod:`app.experiments.drilling`): the deviations and reactions under
    the drill's load beside the paper's, the stiffness along the motion, the return to the goal;
    exit status 1 if a check fails.
``sdsrm-sim far-starts [--offset M] [--angle RAD] [--starts N] [--seed N]``
    peak speeds of the desired paths from starts beside the demonstrations, with and without
    the skill's speed limit (see :mod:`app.experiments.far_starts`).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from app.robot.defaults import RUNTIME
from sdsrm.fileio import write_output


def _info() -> None:
    from app.robot.panda import ARM_JOINT_NAMES, panda_urdf_path, scene_objects
    from app.robot.simulation import PandaSim

    sim = PandaSim("stack")
    m = sim.model
    print(f"URDF: {panda_urdf_path()}")
    print(f"nq={m.nq} nv={m.nv} nu={m.nu} timestep={m.opt.timestep} integrator={m.opt.integrator}")
    for i, name in enumerate(ARM_JOINT_NAMES):
        lo, hi = m.actuator_ctrlrange[i]
        print(f"  {name}: torque [{lo:g}, {hi:g}] Nm, range {np.round(m.jnt_range[i], 4).tolist()} rad")
    p, q = sim.ee_pose()
    print(f"TCP at home: p = {np.round(p, 4).tolist()} m, q = {np.round(q, 4).tolist()} (w, x, y, z)")
    for obj in scene_objects("stack"):
        print(f"  {obj.name:16s} {obj.kind:8s} half size {obj.size} at {np.round(obj.pos, 3).tolist()} ({obj.parent})")


def _stack(argv: Sequence[str]) -> int:
    from .experiment import RUNS, format_table, results_to_json, run_stacking, save_plots

    parser = argparse.ArgumentParser(
        prog="sdsrm-sim stack", description="The bottle-stacking experiment in simulation."
    )
    parser.add_argument("--plots", type=Path, metavar="DIR", help="write PNG plots to DIR")
    parser.add_argument("--json", type=Path, metavar="FILE", help="write the per-run figures to FILE")
    parser.add_argument(
        "--duration", type=float, default=10.0, metavar="S", help="simulated seconds per run (default 10)"
    )
    parser.add_argument(
        "--skill-rate",
        type=float,
        default=RUNTIME.experiment_skill_rate_hz,
        metavar="HZ",
        help=f"skill update rate, a divisor of 1000 (default {RUNTIME.experiment_skill_rate_hz:g})",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the demonstrations and the GMMs (default 0)")
    parser.add_argument(
        "--runs", nargs="+", choices=list(RUNS), default=list(RUNS), help="runs to execute (default all)"
    )
    parser.add_argument(
        "--push-force",
        type=float,
        nargs=3,
        metavar=("FX", "FY", "FZ"),
        help="push run: force (N, base frame; default 0 25 0)",
    )
    parser.add_argument("--push-start", type=float, metavar="S", help="push run: start time (s; default 3)")
    parser.add_argument("--push-duration", type=float, metavar="S", help="push run: duration (s; default 0.3)")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    args = parser.parse_args(list(argv))
    try:
        results = run_stacking(
            args.runs,
            args.duration,
            args.skill_rate,
            args.seed,
            push_force=args.push_force,
            push_start_s=args.push_start,
            push_duration_s=args.push_duration,
            progress=not args.quiet,
        )
    except ValueError as exc:
        parser.error(str(exc))
    print(format_table(results))
    _write_outputs(args, lambda: results_to_json(results), lambda folder: save_plots(results, folder))
    return 0 if all(all(v.values()) for v in results.passed().values()) else 1


def _drill(argv: Sequence[str]) -> int:
    from .drilling import (
        DRILL_FORCE_N,
        DRILL_TORQUE_NM,
        drilling_to_json,
        format_drilling,
        run_drilling,
        save_drilling_plots,
    )

    parser = argparse.ArgumentParser(prog="sdsrm-sim drill", description="The drilling experiment in simulation.")
    parser.add_argument("--plots", type=Path, metavar="DIR", help="write PNG plots to DIR")
    parser.add_argument("--json", type=Path, metavar="FILE", help="write the figures and settings to FILE")
    parser.add_argument(
        "--force",
        type=float,
        default=DRILL_FORCE_N,
        metavar="N",
        help=f"drill push along the drilling direction (default {DRILL_FORCE_N:g} N)",
    )
    parser.add_argument(
        "--torque",
        type=float,
        default=DRILL_TORQUE_NM,
        metavar="NM",
        help=f"drill torque about it (default {DRILL_TORQUE_NM:g} Nm)",
    )
    parser.add_argument(
        "--load-start", type=float, default=7.0, metavar="S", help="when the drill starts (default 7 s)"
    )
    parser.add_argument(
        "--load-duration", type=float, default=4.0, metavar="S", help="how long it loads the plate (default 4 s)"
    )
    parser.add_argument(
        "--after", type=float, default=3.0, metavar="S", help="simulated time after the release (default 3 s)"
    )
    parser.add_argument("--demos", type=int, default=3, metavar="N", help="number of demonstrations (default 3)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the demonstrations and the GMMs (default 0)")
    parser.add_argument(
        "--skill-rate",
        type=float,
        default=RUNTIME.experiment_skill_rate_hz,
        metavar="HZ",
        help=f"skill update rate, a divisor of 1000 (default {RUNTIME.experiment_skill_rate_hz:g})",
    )
    parser.add_argument(
        "--closed-loop-load",
        action="store_true",
        help="step the skill with the measured pose during the load too (it gives way)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    args = parser.parse_args(list(argv))
    try:
        results = run_drilling(
            n_demos=args.demos,
            seed=args.seed,
            force_n=args.force,
            torque_nm=args.torque,
            load_start_s=args.load_start,
            load_duration_s=args.load_duration,
            after_load_s=args.after,
            hold_plan=not args.closed_loop_load,
            skill_rate_hz=args.skill_rate,
            progress=not args.quiet,
        )
    except ValueError as exc:
        parser.error(str(exc))
    print(format_drilling(results))
    _write_outputs(args, lambda: drilling_to_json(results), lambda folder: save_drilling_plots(results, folder))
    return 0 if all(results.passed().values()) else 1


def _far_starts(argv: Sequence[str]) -> int:
    from .far_starts import format_far_starts, measure_far_starts

    parser = argparse.ArgumentParser(
        prog="sdsrm-sim far-starts", description="Desired paths from starts beside the demonstrations."
    )
    parser.add_argument(
        "--offset",
        type=float,
        default=0.3,
        metavar="M",
        help="distance of the starts from the demos' starts (default 0.3 m)",
    )
    parser.add_argument(
        "--angle",
        type=float,
        default=0.5,
        metavar="RAD",
        help="rotation of the starts from the demos' (default 0.5 rad)",
    )
    parser.add_argument("--starts", type=int, default=60, metavar="N", help="number of starts (default 60)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the demos, the GMMs and the start directions")
    args = parser.parse_args(list(argv))
    if not (args.offset >= 0 and 0 <= args.angle < np.pi and args.starts >= 1):
        parser.error("--offset must be >= 0, --angle in [0, pi) and --starts >= 1")
    demo_v, demo_w, rows = measure_far_starts(args.offset, args.angle, args.starts, args.seed)
    print(format_far_starts(args.offset, args.angle, demo_v, demo_w, rows))
    return 0


def _write_outputs(
    args: argparse.Namespace, figures: Callable[[], dict[str, Any]], plots: Callable[[Path], list[Path]]
) -> None:
    """What ``--json FILE`` and ``--plots DIR`` ask of a run: its figures as JSON, its plots."""
    if args.json:
        write_output(args.json, json.dumps(figures(), indent=2))
        print(f"figures written to {args.json}")
    if args.plots:
        for path in plots(args.plots):
            print(f"plot written to {path}")


def main(argv: Sequence[str] | None = None) -> None:
    """Entry point of ``sdsrm-sim``."""
    parser = argparse.ArgumentParser(prog="sdsrm-sim", description="Headless checks of the simulated Panda.")
    parser.add_argument("command", choices=["info", "bench", "stack", "drill", "far-starts"])
    args, rest = parser.parse_known_args(argv)
    if args.command == "info":
        _info()
    elif args.command == "stack":
        sys.exit(_stack(rest))
    elif args.command == "drill":
        sys.exit(_drill(rest))
    elif args.command == "far-starts":
        sys.exit(_far_starts(rest))
    else:
        from app.robot.bench import main as bench_main

        bench_main(rest)


if __name__ == "__main__":
    main()
