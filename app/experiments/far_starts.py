"""Desired paths from starts beside the demonstrations: the skill's options, one at a time.

``sdsrm-sim far-starts``: :class:`sdsrm.skill.PoseSkill` is trained on the simulated stacking
demonstrations with the motion options of each setting and rolled out (desired poses only, no
physics) from starts moved ``offset`` metres in random directions from the demonstrations'
starts and turned ``angle`` radians about random axes, and from the demonstrations' own starts
with the goal moved to the paper's moved rack.
Far from every demonstration a GMR map can be steep, and the desired pose then moves much
faster than anything demonstrated; the table shows how often, how fast, what each of the
skill's options (:data:`sdsrm.skill.MOTION_OPTIONS`, the speed limit) does about it, and that
every path still reaches the goal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.robot.panda import STACK_MOVED_GOAL_P as MOVED_GOAL_P
from sdsrm.manifolds import UnitQuaternion
from sdsrm.skill import MOTION_OPTIONS, SPEED_LIMIT_FACTOR, PoseSkill

from .stacking import make_stacking_demos

#: (label, motion options, speed-limit factor): from SDSRM's defaults to the skill's.
SETTINGS: list[tuple[str, dict[str, float], float | None]] = [
    ("SDSRM defaults", {}, None),
    ("no background", {"background_weight": 0.0}, None),
    ("+ gate floor", {"gate_floor": 0.003, "background_weight": 0.0}, None),
    ("+ t gates (MOTION_OPTIONS)", dict(MOTION_OPTIONS), None),
    (f"+ speed limit {SPEED_LIMIT_FACTOR:g}x (default)", dict(MOTION_OPTIONS), SPEED_LIMIT_FACTOR),
]


@dataclass(frozen=True)
class FarStartFigures:
    """The figures of one setting (one row of the table)."""

    label: str
    rmse_m: float  # reproduction error of the demonstrations (fit report)
    peak_speed_median: float  # m/s, median over the starts of each path's peak linear speed
    peak_speed_max: float  # m/s
    peak_angular_median: float  # rad/s (full angle)
    peak_angular_max: float  # rad/s (full angle)
    n_fast: int  # paths whose peak linear or angular speed exceeds 3x the fastest demonstration
    n_paths: int
    moved_step_max_m: float  # largest step of the desired path with the moved rack, from the demos' starts
    final_error_max_m: float  # largest distance of a path's last desired position to its goal
    final_error_max_rad: float


def measure_far_starts(
    offset_m: float = 0.3,
    angle_rad: float = 0.5,
    n_starts: int = 60,
    seed: int = 0,
    duration_s: float = 12.0,
    settings: list[tuple[str, dict[str, float], float | None]] | None = None,
) -> tuple[float, float, list[FarStartFigures]]:
    """Roll the stacking skill out from ``n_starts`` starts ``offset_m`` beside the demos.

    Returns
    -------
    demo_speed, demo_angular_speed : float
        The fastest demonstrated linear (m/s) and angular speed (rad/s, full angle): from
        :attr:`sdsrm.SDSRM.max_demo_speed_` of the position and orientation systems (the
        demonstrations brought to their common goal), which the limit uses.
    rows : list of FarStartFigures
        One per setting of ``settings`` (default :data:`SETTINGS`).
    """
    ps, qs, dt = make_stacking_demos(n_demos=3, seed=seed)
    rng = np.random.default_rng(seed)
    picks = rng.integers(len(ps), size=n_starts)
    dirs = rng.normal(size=(n_starts, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    axes = rng.normal(size=(n_starts, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    n_steps = int(round(duration_s / dt)) + 1
    uq = UnitQuaternion()
    rows = []
    demo_speed = demo_w = float("nan")
    for label, options, factor in SETTINGS if settings is None else settings:
        skill = PoseSkill(n_components=10, seed=seed, motion_options=options, speed_limit_factor=factor)
        skill.fit(ps, qs, dt)
        demo_speed = float(skill.position_model.max_demo_speed_)
        demo_w = 2.0 * float(skill.orientation_model.max_demo_speed_)  # chart: half angles
        peaks, peaks_w, err_p, err_q = [], [], [], []
        for i, d, axis in zip(picks, dirs, axes):
            q0 = uq.exp_coords(qs[i][0], 0.5 * angle_rad * axis)  # half-angle coordinates
            poses = skill.rollout(ps[i][0] + offset_m * d, q0, n_steps)
            p = np.array([x.p for x in poses])
            q = np.array([x.q for x in poses])
            peaks.append(float(np.max(np.linalg.norm(np.diff(p, axis=0), axis=1))) / dt)
            peaks_w.append(2.0 * float(np.max(uq.dist(q[1:], q[:-1]))) / dt)
            err_p.append(float(np.linalg.norm(p[-1] - skill.goal_position)))
            err_q.append(2.0 * float(uq.dist(q[-1], skill.goal_orientation)))
        skill.goal_position = MOVED_GOAL_P
        moved_step = 0.0
        for p0, q0 in zip(ps, qs):
            p = np.array([x.p for x in skill.rollout(p0[0], q0[0], n_steps)])
            moved_step = max(moved_step, float(np.max(np.linalg.norm(np.diff(p, axis=0), axis=1))))
            err_p.append(float(np.linalg.norm(p[-1] - MOVED_GOAL_P)))
        peaks_arr, peaks_w_arr = np.array(peaks), np.array(peaks_w)
        rows.append(
            FarStartFigures(
                label=label,
                rmse_m=float(skill.fit_report["rmse_position_m"]),
                peak_speed_median=float(np.median(peaks_arr)),
                peak_speed_max=float(peaks_arr.max()),
                peak_angular_median=float(np.median(peaks_w_arr)),
                peak_angular_max=float(peaks_w_arr.max()),
                n_fast=int(np.sum((peaks_arr > 3.0 * demo_speed) | (peaks_w_arr > 3.0 * demo_w))),
                n_paths=n_starts,
                moved_step_max_m=moved_step,
                final_error_max_m=max(err_p),
                final_error_max_rad=max(err_q),
            )
        )
    return demo_speed, demo_w, rows


def format_far_starts(
    offset_m: float, angle_rad: float, demo_speed: float, demo_angular_speed: float, rows: list[FarStartFigures]
) -> str:
    """The table printed by ``sdsrm-sim far-starts``."""
    n = rows[0].n_paths if rows else 0
    lines = [
        f"{n} starts {offset_m:g} m and {angle_rad:g} rad beside the stacking demos' starts; fastest demonstration"
        f" {demo_speed:.3f} m/s, {demo_angular_speed:.2f} rad/s",
        f"{'setting':32s} {'demo RMSE':>9s} {'peak v median / max':>21s} {'peak w median / max':>23s}"
        f" {'> 3x demo':>9s} {'moved rack step':>15s} {'final err':>18s}",
    ]
    for r in rows:
        lines.append(
            f"{r.label:32s} {r.rmse_m * 1e3:6.1f} mm {r.peak_speed_median:6.3f} / {r.peak_speed_max:6.3f} m/s"
            f" {r.peak_angular_median:6.2f} / {r.peak_angular_max:5.2f} rad/s {r.n_fast:4d}/{r.n_paths:<4d}"
            f" {r.moved_step_max_m * 1e3:12.1f} mm {r.final_error_max_m * 1e3:7.3f} mm "
            f"{np.degrees(r.final_error_max_rad):5.3f} deg"
        )
    return "\n".join(lines)
