"""Generate the embedded default demonstrations of the stacking task (run once; output committed).

Three curved demonstrations that carry the bottle from different start poses into the rack and
end at the paper's stacking pose ``p_g = [0.474, 0.185, 0.155]`` m,
``q_g = (-0.520, 0.542, 0.442, 0.491)`` (w, x, y, z; normalised). Each is *performed by the
simulated Panda*: a smooth reference (a cubic Bezier path that lifts, swings round and comes
into the rack along the hand's approach axis, with a critically damped time law and a
slerped orientation) is tracked by the Cartesian impedance controller, and the app's recorder samples
the simulated hand at 50 Hz, exactly as when a user records in the browser. So the demos are
reachable, smooth and slightly imperfect, like kinesthetic demonstrations.

Usage::

    python static/make_default_demos.py            # writes static/default_demos.json
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sdsrm.manifolds import quat_exp, quat_multiply, quat_slerp, quat_to_matrix  # noqa: E402
from app.recorder import Recorder  # noqa: E402
from app.sim import STACK_GOAL_P, STACK_GOAL_Q  # noqa: E402
from app.simlink import SimLink  # noqa: E402
from app.storage import bundle_to_bytes  # noqa: E402

OUT = Path(__file__).resolve().parent / "default_demos.json"

#: (start position (m), start rotation relative to the goal as a rotation vector (rad), duration (s), sideways bulge (m))
STARTS = [
    (np.array([0.30, -0.22, 0.38]), np.array([0.0, 0.0, 0.45]), 4.0, 0.06),
    (np.array([0.58, -0.12, 0.46]), np.array([0.25, -0.30, 0.15]), 4.4, -0.05),
    (np.array([0.36, 0.02, 0.56]), np.array([-0.35, 0.15, -0.25]), 3.8, 0.04),
]


def time_law(t: np.ndarray, T: float) -> np.ndarray:
    """Progress 0 -> 1 of a critically damped approach: a quick start from rest and a long,
    exponentially slowing arrival, as a hand settling on a target (and as a stable DS moves)."""
    tau = T / 7.0
    s = 1.0 - (1.0 + t / tau) * np.exp(-t / tau)
    return np.clip(s / s[-1], 0.0, 1.0)


def min_jerk(s: np.ndarray) -> np.ndarray:
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


def bezier(ctrl: np.ndarray, s: np.ndarray) -> np.ndarray:
    b0, b1, b2, b3 = ctrl
    s = s[:, None]
    return (1 - s) ** 3 * b0 + 3 * (1 - s) ** 2 * s * b1 + 3 * (1 - s) * s**2 * b2 + s**3 * b3


def reference(p0: np.ndarray, q0: np.ndarray, T: float, bulge: float, dt: float = 0.001):
    goal_p, goal_q = np.array(STACK_GOAL_P), np.array(STACK_GOAL_Q)
    approach = quat_to_matrix(goal_q)[:, 2]  # hand z axis at the goal: the insertion direction
    side = np.cross(approach, [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side)
    ctrl = np.array([
        p0,
        p0 + np.array([0.0, 0.0, 0.12]) + bulge * side,
        goal_p - 0.16 * approach + np.array([0.0, 0.0, 0.06]),
        goal_p,
    ])
    t = np.arange(0.0, T + 1e-9, dt)
    s = time_law(t, T)
    p = bezier(ctrl, s)
    q = np.array([quat_slerp(q0, goal_q, float(si)) for si in s])
    return t, p, q


def perform(sim, p0: np.ndarray, q0: np.ndarray, T: float, bulge: float, name: str):
    # Bring the hand to the start (not recorded) and let it settle.
    p_now, q_now = sim.ee_pose()
    for s in min_jerk(np.linspace(0, 1, 2000)):
        sim.set_target((1 - s) * p_now + s * p0, quat_slerp(q_now, q0, float(s)))
        sim.step()
    sim.set_target(p0, q0)
    sim.step(800)
    t, p, q = reference(p0, q0, T, bulge)
    v = np.gradient(p, t, axis=0)
    rec = Recorder(50.0)
    rec.start(sim.time)
    rec.sample(sim.time, *sim.ee_pose())
    for i in range(len(t)):
        sim.set_target(p[i], q[i], v[i], None)
        sim.step()
        rec.sample(sim.time, *sim.ee_pose())
    for _ in range(600):  # rest at the goal
        sim.step()
        rec.sample(sim.time, *sim.ee_pose())
    demo = rec.stop(name)
    err = np.linalg.norm(demo.p[-1] - STACK_GOAL_P)
    print(f"{name}: {demo.n_samples} samples, {demo.duration:.2f} s, final error {1000 * err:.1f} mm")
    return demo


def main() -> None:
    sim = SimLink().sim  # the app's start configuration and null-space posture
    demos = []
    for i, (p0, rot, T, bulge) in enumerate(STARTS):
        q0 = quat_multiply(quat_exp(rot / 2), np.array(STACK_GOAL_Q))
        demos.append(perform(sim, p0, q0, T, bulge, f"stack {i + 1}"))
    OUT.write_bytes(bundle_to_bytes(demos))
    print(f"wrote {OUT} ({OUT.stat().st_size / 1024:.0f} KB)")


if __name__ == "__main__":
    main()
