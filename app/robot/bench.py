"""Real-time factor of the simulated Panda under the Cartesian impedance controller at 1 kHz.

Run ``python -m app.robot.bench`` (options: ``--runs``, ``--seconds``). For each scenario it prints
the median (and min/max) over the runs of ``simulated time / wall time``, and the median of
``simulated time / CPU time`` (insensitive to other processes on the machine):

* ``hold``: hold the home pose (controller and physics only);
* ``track@1ms``: a 5 cm circle at 0.1 m/s, new target, velocity feed-forward and a (varying)
  SPD stiffness every 1 ms (the worst case: a Python call per physics step);
* ``track@10ms``: the same with a new target every 10 ms (``step(10)``), as a GUI loop would.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from .defaults import RUNTIME
from .simulation import PandaSim


def _hold(sim: PandaSim, seconds: float) -> None:
    sim.step(round(seconds * 1000))


def _track(every: int) -> Callable[[PandaSim, float], None]:
    def run(sim: PandaSim, seconds: float) -> None:
        p0, q0 = sim.ee_pose()
        radius, speed = 0.05, 0.1
        om = speed / radius
        centre = p0 - np.array([0.0, radius, 0.0])
        for k in range(0, round(seconds * 1000), every):
            t = k * 1e-3
            c, s = np.cos(om * t), np.sin(om * t)
            k_p, k_o = RUNTIME.goal_stiffness
            stiff = np.diag([k_p + 200.0 * s, k_p, k_p - 200.0 * c])
            sim.set_target(
                centre + radius * np.array([0.0, c, s]),
                q0,
                v_d=speed * np.array([0.0, -s, c]),
                K_p=stiff,
                K_o=k_o,
            )
            sim.step(every)

    return run


SCENARIOS: dict[str, Callable[[PandaSim, float], None]] = {
    "hold": _hold,
    "track@1ms": _track(1),
    "track@10ms": _track(10),
}


def measure(scenario: str, runs: int = 5, seconds: float = 3.0) -> tuple[list[float], list[float]]:
    """Real-time factors of ``runs`` runs of one scenario, each ``seconds`` of simulated time.

    Parameters
    ----------
    scenario : str
        A key of :data:`SCENARIOS`.
    runs : int
    seconds : float

    Returns
    -------
    wall : list of float
        Simulated time divided by wall-clock time, one per run.
    cpu : list of float
        Simulated time divided by this process's CPU time: what the machine could do without
        other load (the two differ when other processes share the cores).
    """
    if scenario not in SCENARIOS:
        raise ValueError(f"unknown scenario {scenario!r}; available: {list(SCENARIOS)}")
    sim = PandaSim("stack")
    wall, cpu = [], []
    for _ in range(runs):
        sim.reset()
        t0, c0 = time.perf_counter(), time.process_time()
        SCENARIOS[scenario](sim, seconds)
        wall.append(sim.time / (time.perf_counter() - t0))
        cpu.append(sim.time / max(time.process_time() - c0, 1e-9))
    return wall, cpu


def main(argv: Sequence[str] | None = None) -> None:
    """Print the median real-time factor per scenario."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="runs per scenario (default 5)")
    parser.add_argument("--seconds", type=float, default=3.0, help="simulated seconds per run (default 3)")
    args = parser.parse_args(argv)
    print(
        f"python {platform.python_version()}, mujoco {mujoco.__version__}, numpy {np.__version__}, "
        f"{os.cpu_count()} CPUs; dt = 1 ms; {args.runs} runs x {args.seconds:g} s"
    )
    print(f"load average before: {_load()}")
    for name in SCENARIOS:
        f, c = measure(name, args.runs, args.seconds)
        print(
            f"{name:12s} real-time factor: median {statistics.median(f):5.1f}x  "
            f"(min {min(f):.1f}, max {max(f):.1f}); per CPU second: {statistics.median(c):5.1f}x"
        )


def _load() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "n/a"


if __name__ == "__main__":
    main()
