"""A short library example: learn a unit-quaternion skill and check its error and convergence.

Run with ``sdsrm-example``. It builds four curved orientation demonstrations, fits SDS-RM with
10 Gaussians, reproduces each demonstration from its start and rolls out 100 random starts.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from . import SDSRM
from .manifolds import UnitQuaternion


def demo_orientations(n_demos: int = 4, n_samples: int = 101, seed: int = 0) -> list[np.ndarray]:
    """Curved orientation demonstrations ``(n_samples, 4)`` ending at one goal."""
    m = UnitQuaternion()
    rng = np.random.default_rng(seed)
    goal = m.exp_coords(m.identity(), np.array([0.2, -0.1, 0.3]))
    s = np.linspace(0.0, 1.0, n_samples)[:, None]
    fade = 1.0 - (3 * s**2 - 2 * s**3)
    demos = []
    for _ in range(n_demos):
        start = np.array([0.7, -0.4, 0.5]) + 0.1 * rng.normal(size=3)
        c = start * fade + 0.25 * np.sin(np.pi * s) ** 2 * np.array([1.0, 1.0, -1.0])
        demos.append(m.exp_coords(goal, c))
    return demos


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--components", type=int, default=10)
    args = parser.parse_args(argv)
    m = UnitQuaternion()
    demos = demo_orientations()
    dt = 0.03
    t0 = time.perf_counter()
    model = SDSRM(m, n_components=args.components).fit(demos, dt)
    fit_ms = 1e3 * (time.perf_counter() - t0)
    starts = np.stack([d[0] for d in demos])
    paths = model.rollout(starts, len(demos[0]))
    g = model.goal
    rmse = [
        float(np.sqrt(np.mean(np.sum((m.log_coords(g, p) - m.log_coords(g, d)) ** 2, -1))))
        for d, p in zip(demos, paths)
    ]
    rng = np.random.default_rng(1)
    c = rng.normal(size=(100, 3))
    c *= rng.uniform(0.1, 0.9 * np.pi, size=(100, 1)) / np.linalg.norm(c, axis=1, keepdims=True)
    far = model.rollout(m.exp_coords(g, c), 2000)
    final = m.dist(g[None], far[:, -1])
    print(f"fitted a unit-quaternion skill: 4 demos x {len(demos[0])} samples, K = {args.components}, {fit_ms:.1f} ms")
    print("reproduction RMSE (goal tangent space, rad): " + ", ".join(f"{e:.4f}" for e in rmse))
    print(
        f"100 random starts up to {np.degrees(2 * 0.9 * np.pi):.0f} deg away: max final angle to goal "
        f"{np.degrees(2 * final.max()):.2e} deg, "
        f"max unit-norm deviation {np.abs(np.linalg.norm(far, axis=-1) - 1).max():.1e}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
