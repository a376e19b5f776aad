"""Desired paths from starts beside the demonstrations, with and without the speed limit.

``sdsrm-sim far-starts``: a :class:`sdsrm.skill.PoseSkill` trained on the simulated stacking
demonstrations is rolled out (desired poses only, no physics) from starts moved ``offset``
metres in random directions from the demonstrations' starts, once with
``speed_limit_factor=None`` and once with the default limit. Far from every demonstration the
GMR map can be steep, and the desired pose then moves much faster than anything demonstrated;
the table shows how often, how fast, and that the limited paths still reach the goal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sdsrm.manifolds import UnitQuaternion
from sdsrm.skill import SPEED_LIMIT_FACTOR, PoseSkill

from .stacking import make_stacking_demos


@dataclass(frozen=True)
class FarStartFigures:
    """Peak speeds of the desired paths of one setting (one row of the table)."""

    label: str
    peak_speed_median: float  # m/s, median over the starts of each path's peak linear speed
    peak_speed_max: float  # m/s
    peak_angular_max: float  # rad/s (full angle)
    n_fast: int  # paths whose peak linear speed exceeds 3x the fastest demonstration
    n_paths: int
    final_error_max_m: float  # largest distance of a path's last desired position to the goal
    final_error_max_rad: float


def measure_far_starts(
    offset_m: float = 0.3, n_starts: int = 60, seed: int = 0, duration_s: float = 12.0
) -> tuple[float, list[FarStartFigures]]:
    """Roll the stacking skill out from ``n_starts`` starts ``offset_m`` beside the demos.

    Returns
    -------
    demo_speed : float
        The fastest demonstrated linear speed (m/s), :attr:`sdsrm.SDSRM.max_demo_speed_` of the
        position system.
    rows : list of FarStartFigures
        Without the limit, then with ``SPEED_LIMIT_FACTOR``.
    """
    ps, qs, dt = make_stacking_demos(n_demos=3, seed=seed, rate_hz=50)
    skill = PoseSkill(n_components=10, seed=seed).fit(ps, qs, dt)
    # As the skill saw it (the demonstrations brought to their common goal), which the limit uses.
    demo_speed = float(skill.position_model.max_demo_speed_)
    rng = np.random.default_rng(seed)
    picks = rng.integers(len(ps), size=n_starts)
    dirs = rng.normal(size=(n_starts, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    n_steps = int(round(duration_s / dt)) + 1
    uq = UnitQuaternion()
    rows = []
    for label, factor in (("no limit", None), (f"limit {SPEED_LIMIT_FACTOR:g}x fastest demo", SPEED_LIMIT_FACTOR)):
        skill.speed_limit_factor = factor
        peaks, peaks_w, err_p, err_q = [], [], [], []
        for i, d in zip(picks, dirs):
            poses = skill.rollout(ps[i][0] + offset_m * d, qs[i][0], n_steps)
            p = np.array([x.p for x in poses])
            q = np.array([x.q for x in poses])
            peaks.append(float(np.max(np.linalg.norm(np.diff(p, axis=0), axis=1))) / dt)
            peaks_w.append(2.0 * float(np.max(uq.dist(q[1:], q[:-1]))) / dt)
            err_p.append(float(np.linalg.norm(p[-1] - skill.goal_position)))
            err_q.append(2.0 * float(uq.dist(q[-1], skill.goal_orientation)))
        peaks_arr = np.array(peaks)
        rows.append(
            FarStartFigures(
                label=label,
                peak_speed_median=float(np.median(peaks_arr)),
                peak_speed_max=float(peaks_arr.max()),
                peak_angular_max=max(peaks_w),
                n_fast=int(np.sum(peaks_arr > 3.0 * demo_speed)),
                n_paths=n_starts,
                final_error_max_m=max(err_p),
                final_error_max_rad=max(err_q),
            )
        )
    return demo_speed, rows


def format_far_starts(offset_m: float, demo_speed: float, rows: list[FarStartFigures]) -> str:
    """The table printed by ``sdsrm-sim far-starts``."""
    lines = [
        f"starts {offset_m:g} m beside the stacking demos' starts; fastest demonstration {demo_speed:.3f} m/s",
        f"{'setting':28s} {'peak v median':>14s} {'peak v max':>11s} {'peak w max':>11s} {'> 3x demo':>10s} {'final err':>18s}",
    ]
    for r in rows:
        lines.append(
            f"{r.label:28s} {r.peak_speed_median:10.3f} m/s {r.peak_speed_max:7.3f} m/s {r.peak_angular_max:5.2f} rad/s"
            f" {r.n_fast:5d}/{r.n_paths:<4d} {r.final_error_max_m * 1e3:7.3f} mm {np.degrees(r.final_error_max_rad):5.3f} deg"
        )
    return "\n".join(lines)
