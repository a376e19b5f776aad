"""The bottle-stacking experiment of the paper (Section 7) in simulation.

:func:`run_stacking` records three demonstrations (:mod:`app.sim.stacking`), trains a
:class:`sdsrm.skill.PoseSkill` on them (10 Gaussians per system: position, orientation, position
stiffness, orientation stiffness), and executes it on the simulated Panda under the Cartesian
impedance controller at 1 kHz. The skill runs online: it is stepped every ``1 / skill_rate_hz``
s with the measured TCP pose (closed loop; it re-anchors only when the robot is more than
2 cm / 0.05 rad off, e.g. blocked), and between two skill steps the desired pose is extrapolated
with the skill's desired velocity (``p + v t``, ``exp(w t / 2) q``), so the controller receives a
smooth desired pose, velocity and stiffness every millisecond.

Runs (:data:`RUNS`):

``original``  the demonstrated stacking pose;
``moved``     the moved rack, ``p_g = [0.385, 0.143, 0.172]`` (goal switching, position);
``rotated``   the rotated rack, ``p_g = [0.469, 0.200, 0.165]``, ``q_g ~ (-0.58, 0.37, 0.63, 0.35)``;
``push``      the original goal with a push on the hand during the motion (default 25 N along
              +y for 0.3 s at t = 3 s); the skill's plan runs on (no re-anchoring), so the
              deflection from the unpushed run can be compared with ``K_p^-1 F``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sdsrm.skill import PoseSkill

from .panda import STACK_GOAL_P, STACK_GOAL_Q
from .simulation import PandaSim
from .stacking import StackingDemos, record_stacking_demos

__all__ = [
    "RUNS",
    "TARGETS",
    "RunResult",
    "RunSpec",
    "StackingResults",
    "execute",
    "format_table",
    "results_to_json",
    "run_stacking",
    "save_plots",
]

Array = NDArray[np.float64]


def _unit(q: Sequence[float]) -> Array:
    a = np.asarray(q, dtype=float)
    return a / np.linalg.norm(a)


@dataclass(frozen=True)
class RunSpec:
    """One execution of the stacking skill.

    Attributes
    ----------
    name : str
    goal_p : array, shape (3,)
        Position goal (m).
    goal_q : array, shape (4,)
        Orientation goal ``(w, x, y, z)``.
    push_force : array, shape (3,), optional
        Force (N, base frame) pushed on the hand, or None.
    push_start_s, push_duration_s : float
        When and how long the push acts (s).
    feedback : bool
        Whether the skill is stepped with the measured pose (closed loop).
    """

    name: str
    goal_p: Array
    goal_q: Array
    push_force: Array | None = None
    push_start_s: float = 3.0
    push_duration_s: float = 0.3
    feedback: bool = True


ROTATED_RACK_Q = _unit([-0.58, 0.37, 0.63, 0.35])
RUNS: dict[str, RunSpec] = {
    "original": RunSpec("original", STACK_GOAL_P.copy(), STACK_GOAL_Q.copy()),
    "moved": RunSpec("moved", np.array([0.385, 0.143, 0.172]), STACK_GOAL_Q.copy()),
    "rotated": RunSpec("rotated", np.array([0.469, 0.200, 0.165]), ROTATED_RACK_Q),
    "push": RunSpec("push", STACK_GOAL_P.copy(), STACK_GOAL_Q.copy(), np.array([0.0, 25.0, 0.0]), feedback=False),
}
"""The runs of ``sdsrm-sim stack``."""

TARGETS: dict[str, float] = {
    "final_pos_err_m": 5e-3,
    "final_ori_err_deg": 1.0,
    "unit_norm_dev": 1e-12,
    "real_time_factor": 5.0,
}
"""Targets of issue 4: upper bounds, except the real-time factor (a lower bound)."""


@dataclass
class RunResult:
    """Trajectories (1 kHz) and figures of one run.

    Attributes
    ----------
    spec : RunSpec
    t : array, shape (N,)
        Time (s).
    p_d, q_d : array, shape (N, 3), (N, 4)
        Desired pose sent to the controller.
    p, q : array, shape (N, 3), (N, 4)
        Executed TCP pose.
    K_p_eig, K_o_eig : array, shape (N, 3)
        Eigenvalues of the commanded stiffness (N/m, Nm/rad), ascending.
    metrics : dict
        See :func:`run_stacking`.
    """

    spec: RunSpec
    t: Array
    p_d: Array
    q_d: Array
    p: Array
    q: Array
    K_p_eig: Array
    K_o_eig: Array
    metrics: dict[str, Any] = field(default_factory=dict)


@dataclass
class StackingResults:
    """Everything :func:`run_stacking` produced.

    Attributes
    ----------
    demos : StackingDemos
    skill : PoseSkill
    runs : dict of RunResult
        Keyed by run name.
    settings : dict
        Parameters of the experiment and the demo/training times.
    """

    demos: StackingDemos
    skill: PoseSkill
    runs: dict[str, RunResult]
    settings: dict[str, Any]

    def passed(self) -> dict[str, dict[str, bool]]:
        """Per run, whether each target of :data:`TARGETS` is met."""
        out = {}
        for name, r in self.runs.items():
            m = r.metrics
            out[name] = {
                "final_pos_err_m": m["final_pos_err_m"] <= TARGETS["final_pos_err_m"],
                "final_ori_err_deg": m["final_ori_err_deg"] <= TARGETS["final_ori_err_deg"],
                "unit_norm_dev": m["unit_norm_dev"] <= TARGETS["unit_norm_dev"],
                "real_time_factor": m["real_time_factor"] >= TARGETS["real_time_factor"],
            }
        return out


def _angle_deg(q: Array, g: Array) -> Array:
    """Rotation angle (deg) between unit quaternions (rows of ``q``) and ``g``."""
    c = np.clip(np.abs(q @ g), 0.0, 1.0)
    return np.degrees(2.0 * np.arccos(c))


def _rotate(q: Array, w: Array, tau: float) -> Array:
    """``exp(w tau / 2) * q``: ``q`` turned by the full-angle angular velocity ``w`` for ``tau`` s.

    Plain floats: for one quaternion this is several times faster than the array functions.
    """
    wx, wy, wz = float(w[0]), float(w[1]), float(w[2])
    speed = math.sqrt(wx * wx + wy * wy + wz * wz)
    half = 0.5 * speed * tau
    if half < 1e-12:
        return q
    c, s = math.cos(half), math.sin(half) / speed
    ax, ay, az = s * wx, s * wy, s * wz
    qw, qx, qy, qz = float(q[0]), float(q[1]), float(q[2]), float(q[3])
    return np.array(
        [
            c * qw - ax * qx - ay * qy - az * qz,
            c * qx + ax * qw + ay * qz - az * qy,
            c * qy - ax * qz + ay * qw + az * qx,
            c * qz + ax * qy - ay * qx + az * qw,
        ]
    )


def _reach_time(t: Array, ok: Array) -> float | None:
    """First time from which ``ok`` holds until the end (None if it never does)."""
    if not ok[-1]:
        return None
    bad = np.flatnonzero(~ok)
    return float(t[0] if len(bad) == 0 else t[min(bad[-1] + 1, len(t) - 1)])


def execute(
    sim: PandaSim,
    skill: PoseSkill,
    spec: RunSpec,
    start_joints: ArrayLike,
    duration_s: float = 10.0,
    skill_rate_hz: float = 50.0,
) -> RunResult:
    """Execute ``skill`` towards ``spec``'s goal in ``sim`` (reset at ``start_joints``).

    Parameters
    ----------
    sim : PandaSim
    skill : PoseSkill
        Fitted; its goals are set to the run's goal.
    spec : RunSpec
    start_joints : array, shape (7,)
        Arm configuration at the start (also the null-space posture).
    duration_s : float
        Simulated time (s).
    skill_rate_hz : float
        How often the skill is stepped (Hz), a divisor of 1000.

    Returns
    -------
    RunResult
    """
    every = 1.0 / (skill_rate_hz * sim.dt)
    if not (np.isfinite(every) and every >= 1.0 - 1e-9 and abs(every - round(every)) < 1e-9):
        raise ValueError(f"skill_rate_hz must divide the physics rate {1 / sim.dt:g} Hz, got {skill_rate_hz}")
    every = int(round(every))
    if not (np.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f"duration_s must be positive, got {duration_s}")
    n = int(round(duration_s / sim.dt))
    dt_skill = every * sim.dt

    skill.goal_position = spec.goal_p
    skill.goal_orientation = spec.goal_q
    sim.reset(start_joints)
    p0, q0 = sim.ee_pose()
    t_wall, t_cpu = time.perf_counter(), time.process_time()
    rep = skill.start(p0, q0)
    d = rep.current
    norm_dev = abs(np.linalg.norm(d.q) - 1.0)
    cmd_norm_dev = 0.0
    T = np.empty(n)
    P_d, Q_d, P, Q = np.empty((n, 3)), np.empty((n, 4)), np.empty((n, 3)), np.empty((n, 4))
    KP, KO = np.empty((n, 3)), np.empty((n, 3))
    K_at_push: Array | None = None
    kp_eig, ko_eig = np.linalg.eigvalsh(d.K_p), np.linalg.eigvalsh(d.K_o)
    k_push = int(round(spec.push_start_s / sim.dt)) if spec.push_force is not None else -1
    k_push_end = k_push + int(round(spec.push_duration_s / sim.dt)) if k_push >= 0 else -1
    K_at_push_end: Array | None = None
    for k in range(n):
        p, q = sim.ee_pose()
        if k > 0 and k % every == 0:
            if spec.feedback:
                d = rep.step(dt_skill, measured_p=p, measured_q=q)
            else:
                d = rep.step(dt_skill)
            norm_dev = max(norm_dev, abs(np.linalg.norm(d.q) - 1.0))
            kp_eig, ko_eig = np.linalg.eigvalsh(d.K_p), np.linalg.eigvalsh(d.K_o)
        tau = (k % every) * sim.dt
        if tau > 0.0:
            # Between skill steps: extrapolate with the desired twist; the stiffness is kept.
            p_cmd = d.p + tau * d.v
            q_cmd = _rotate(d.q, d.w, tau)
            with sim.lock:
                sim.controller.set_target(p_cmd, q_cmd, d.v, d.w)
        else:
            p_cmd, q_cmd = d.p, d.q
            sim.set_target(p_cmd, q_cmd, d.v, d.w, d.K_p, d.K_o)
        cmd_norm_dev = max(cmd_norm_dev, abs(math.sqrt(float(q_cmd @ q_cmd)) - 1.0))
        if k == k_push:
            sim.apply_push(spec.push_force, spec.push_duration_s)
            K_at_push = d.K_p.copy()
        if k == k_push_end:
            K_at_push_end = d.K_p.copy()
        T[k] = sim.time
        P_d[k], Q_d[k], P[k], Q[k] = p_cmd, q_cmd, p, q
        KP[k], KO[k] = kp_eig, ko_eig
        sim.step(1)
    wall = time.perf_counter() - t_wall
    cpu = time.process_time() - t_cpu
    p_end, q_end = sim.ee_pose()
    # The last rows: the state after the final step.
    T = np.append(T, sim.time)
    P, Q = np.vstack([P, p_end]), np.vstack([Q, q_end])
    P_d, Q_d = np.vstack([P_d, P_d[-1]]), np.vstack([Q_d, Q_d[-1]])
    KP, KO = np.vstack([KP, KP[-1]]), np.vstack([KO, KO[-1]])

    goal_p, goal_q = spec.goal_p, spec.goal_q
    pos_err = np.linalg.norm(P - goal_p, axis=1)
    ori_err = _angle_deg(Q, goal_q)
    des_pos_err = np.linalg.norm(P_d - goal_p, axis=1)
    des_ori_err = _angle_deg(Q_d, goal_q)
    track = np.linalg.norm(P_d - P, axis=1)
    track_o = np.degrees(np.array([2 * np.arccos(min(1.0, abs(a @ b))) for a, b in zip(Q_d, Q)]))
    metrics: dict[str, Any] = {
        "goal_p": goal_p.tolist(),
        "goal_q": goal_q.tolist(),
        "duration_s": float(T[-1]),
        "skill_rate_hz": float(skill_rate_hz),
        "feedback": spec.feedback,
        "final_pos_err_m": float(pos_err[-1]),
        "final_ori_err_deg": float(ori_err[-1]),
        "final_desired_pos_err_m": float(des_pos_err[-1]),
        "final_desired_ori_err_deg": float(des_ori_err[-1]),
        "rms_tracking_err_m": float(np.sqrt(np.mean(track**2))),
        "max_tracking_err_m": float(track.max()),
        "rms_tracking_err_deg": float(np.sqrt(np.mean(track_o**2))),
        "unit_norm_dev": float(norm_dev),
        "unit_norm_dev_commanded": float(cmd_norm_dev),
        "K_p_start_eig": KP[0].tolist(),
        "K_p_goal_eig": KP[-1].tolist(),
        "K_o_start_eig": KO[0].tolist(),
        "K_o_goal_eig": KO[-1].tolist(),
        "reach_time_s": _reach_time(T, (pos_err <= 5e-3) & (ori_err <= 1.0)),
        "desired_reach_time_s": _reach_time(T, (des_pos_err <= 5e-3) & (des_ori_err <= 1.0)),
        "settle_time_s": _reach_time(T, (pos_err <= 1e-3) & (ori_err <= 0.2)),
        "wall_time_s": wall,
        "real_time_factor": float(T[-1] / wall),
        "real_time_factor_cpu": float(T[-1] / cpu) if cpu > 0 else float("inf"),
    }
    if spec.push_force is not None and K_at_push is not None:
        f = np.asarray(spec.push_force, dtype=float)
        metrics.update(
            {
                "push_force_n": f.tolist(),
                "push_start_s": spec.push_start_s,
                "push_duration_s": spec.push_duration_s,
                "push_K_p_eig": np.linalg.eigvalsh(K_at_push).tolist(),
                "predicted_deflection_m": np.linalg.solve(K_at_push, f).tolist(),
            }
        )
        if K_at_push_end is not None:
            metrics["push_end_K_p_eig"] = np.linalg.eigvalsh(K_at_push_end).tolist()
            metrics["predicted_deflection_push_end_m"] = np.linalg.solve(K_at_push_end, f).tolist()
    return RunResult(spec, T, P_d, Q_d, P, Q, KP, KO, metrics)


def _push_analysis(push: RunResult, reference: RunResult) -> None:
    """Deflection of the pushed run from the unpushed one (same start, goal and plan)."""
    m = push.metrics
    t = push.t
    t0, t1 = m["push_start_s"], m["push_start_s"] + m["push_duration_s"]
    dev = push.p - reference.p
    window = (t >= t0) & (t <= t1)
    f = np.asarray(m["push_force_n"])
    u = f / np.linalg.norm(f)
    along = dev @ u
    i_max = int(np.argmax(np.where(window, np.linalg.norm(dev, axis=1), -1.0)))
    late = (t >= t1 - 0.05) & (t <= t1)  # the end of the push: near steady state
    predicted = np.asarray(m["predicted_deflection_m"])
    after = t >= t1
    back = np.linalg.norm(dev, axis=1) <= 1e-3
    recovered = _reach_time(t[after], back[after])
    m.update(
        {
            "max_deflection_m": float(np.linalg.norm(dev[i_max])),
            "deflection_end_of_push_m": dev[late].mean(axis=0).tolist(),
            "deflection_along_force_m": float(along[late].mean()),
            "predicted_deflection_along_force_m": float(predicted @ u),
            "deflection_ratio": float(along[late].mean() / (predicted @ u)),
            "predicted_deflection_along_force_push_end_m": (
                float(np.asarray(m["predicted_deflection_push_end_m"]) @ u) if "predicted_deflection_push_end_m" in m else None
            ),
            "recovered_within_1mm_s": None if recovered is None else float(recovered - t1),
        }
    )


def run_stacking(
    runs: Sequence[str] = ("original", "moved", "rotated", "push"),
    duration_s: float = 10.0,
    skill_rate_hz: float = 50.0,
    seed: int = 0,
    n_components: int = 10,
    demo_rate_hz: float = 50.0,
    push_force: ArrayLike | None = None,
    push_start_s: float | None = None,
    push_duration_s: float | None = None,
    progress: bool = False,
) -> StackingResults:
    """The bottle-stacking experiment in simulation.

    Parameters
    ----------
    runs : sequence of str
        Names from :data:`RUNS`; ``"push"`` needs ``"original"`` (it is compared with it) and
        adds it if missing.
    duration_s : float
        Simulated time of each run (s).
    skill_rate_hz : float
        How often the skill is stepped (Hz); the controller runs at 1 kHz regardless.
    seed : int
        Seed of the demonstrations and of the skill's GMM initialisation.
    n_components : int
        Gaussians per system.
    demo_rate_hz : float
        Recording rate of the demonstrations (Hz).
    push_force, push_start_s, push_duration_s : optional
        Override the push run's force (N), start (s) and duration (s).
    progress : bool
        Print a line per stage.

    Returns
    -------
    StackingResults
        Per run ``metrics``: ``final_pos_err_m``, ``final_ori_err_deg`` (executed TCP vs goal at
        the end), ``final_desired_*``, ``rms_tracking_err_m`` / ``_deg`` and
        ``max_tracking_err_m`` (desired vs executed, every ms), ``unit_norm_dev`` (max
        ``| ||q_d|| - 1 |`` of the skill's desired quaternions; ``unit_norm_dev_commanded`` of
        the extrapolated ones sent every ms), ``K_p_start_eig`` ... ``K_o_goal_eig``
        (stiffness eigenvalues), ``reach_time_s`` (from when the TCP stays within 5 mm and
        1 deg of the goal), ``desired_reach_time_s`` (the same for the desired pose),
        ``settle_time_s`` (1 mm, 0.2 deg), ``real_time_factor`` (simulated / wall time of the
        whole loop: skill, controller, physics, logging) and ``real_time_factor_cpu``; the push
        run also ``predicted_deflection_m`` (``K_p^-1 F`` with the stiffness at the push),
        ``deflection_along_force_m`` (pushed minus unpushed run at the end of the push),
        ``deflection_ratio`` and ``recovered_within_1mm_s``.
    """
    unknown = [r for r in runs if r not in RUNS]
    if unknown:
        raise ValueError(f"unknown runs {unknown}; available: {list(RUNS)}")
    runs = list(dict.fromkeys(runs))
    if "push" in runs and "original" not in runs:
        runs.insert(0, "original")
    log = print if progress else (lambda *a, **k: None)

    sim = PandaSim("stack")
    t = time.perf_counter()
    demos = record_stacking_demos(3, seed=seed, rate_hz=demo_rate_hz, sim=sim)
    demo_time = time.perf_counter() - t
    log(f"demos: {len(demos.positions)} recorded in {demo_time:.1f} s ({[len(p) for p in demos.positions]} samples)")
    skill = PoseSkill(n_components=n_components, seed=seed).fit(demos.positions, demos.orientations, demos.dt)
    log(f"skill: trained in {skill.fit_report['train_time_s']:.2f} s")
    start = demos.joints[0][0]

    results: dict[str, RunResult] = {}
    for name in runs:
        spec = RUNS[name]
        if name == "push":
            spec = RunSpec(
                spec.name,
                spec.goal_p,
                spec.goal_q,
                spec.push_force if push_force is None else np.asarray(push_force, dtype=float),
                spec.push_start_s if push_start_s is None else float(push_start_s),
                spec.push_duration_s if push_duration_s is None else float(push_duration_s),
                spec.feedback,
            )
        results[name] = execute(sim, skill, spec, start, duration_s, skill_rate_hz)
        m = results[name].metrics
        log(f"run {name}: {m['final_pos_err_m'] * 1e3:.2f} mm, {m['final_ori_err_deg']:.3f} deg, RTF {m['real_time_factor']:.1f}")
    if "push" in results:
        _push_analysis(results["push"], results["original"])
    # Back to the demonstrated goal.
    skill.goal_position, skill.goal_orientation = RUNS["original"].goal_p, RUNS["original"].goal_q
    settings = {
        "duration_s": duration_s,
        "skill_rate_hz": skill_rate_hz,
        "seed": seed,
        "n_components": n_components,
        "demo_rate_hz": demo_rate_hz,
        "demo_record_time_s": demo_time,
        "demo_samples": [len(p) for p in demos.positions],
        "fit_report": skill.fit_report,
        "start_pose_p": demos.positions[0][0].tolist(),
        "start_pose_q": demos.orientations[0][0].tolist(),
    }
    return StackingResults(demos, skill, results, settings)


# ------------------------------------------------------------------------------ report
def results_to_json(results: StackingResults) -> dict[str, Any]:
    """The figures of :func:`run_stacking` as plain JSON data: settings, targets and runs."""
    passed = results.passed()
    runs = {}
    for name, r in results.runs.items():
        runs[name] = {**r.metrics, "passed": passed[name], "pass": all(passed[name].values())}
    return {"settings": results.settings, "targets": TARGETS, "runs": runs}


def _eig_str(values: Sequence[float]) -> str:
    return "/".join(f"{x:.0f}" for x in values)


def format_table(results: StackingResults) -> str:
    """A plain-text table of the per-run figures with the targets and PASS/FAIL."""
    passed = results.passed()
    head = (
        f"{'run':9s} {'pos err':>9s} {'ori err':>9s} {'RMS track':>10s} {'unit-norm':>9s} "
        f"{'reach':>6s} {'settle':>6s} {'RTF':>5s} {'RTF cpu':>7s}  {'K_p start -> goal (N/m)':28s} "
        f"{'K_o start -> goal (Nm/rad)':26s} result"
    )
    lines = [head, f"{'target':9s} {'<= 5 mm':>9s} {'<= 1 deg':>9s} {'':>10s} {'<= 1e-12':>9s} {'':>6s} {'':>6s} {'>= 5':>5s}", "-" * len(head)]
    for name, r in results.runs.items():
        m = r.metrics
        ok = passed[name]
        reach = "-" if m["reach_time_s"] is None else f"{m['reach_time_s']:.2f}"
        settle = "-" if m["settle_time_s"] is None else f"{m['settle_time_s']:.2f}"
        flags = "".join("" if v else f" {k}" for k, v in ok.items())
        lines.append(
            f"{name:9s} {m['final_pos_err_m'] * 1e3:6.3f} mm {m['final_ori_err_deg']:5.3f} deg {m['rms_tracking_err_m'] * 1e3:7.2f} mm "
            f"{m['unit_norm_dev']:9.1e} {reach:>6s} {settle:>6s} {m['real_time_factor']:5.1f} {m['real_time_factor_cpu']:7.1f}  "
            f"{_eig_str(m['K_p_start_eig']) + ' -> ' + _eig_str(m['K_p_goal_eig']):28s} "
            f"{_eig_str(m['K_o_start_eig']) + ' -> ' + _eig_str(m['K_o_goal_eig']):26s} "
            f"{'PASS' if all(ok.values()) else 'FAIL:' + flags}"
        )
    if "push" in results.runs:
        m = results.runs["push"].metrics
        f = np.asarray(m["push_force_n"])
        lines.append("")
        lines.append(
            f"push: {np.linalg.norm(f):.0f} N along {np.round(f / np.linalg.norm(f), 2).tolist()} for {m['push_duration_s']:.2f} s at "
            f"t = {m['push_start_s']:.2f} s; K_p eigenvalues then {np.round(m['push_K_p_eig'], 0).tolist()} N/m"
        )
        lines.append(
            f"      deflection along F (pushed - unpushed run, end of push) {m['deflection_along_force_m'] * 1e3:.1f} mm; "
            f"K_p^-1 F along F {m['predicted_deflection_along_force_m'] * 1e3:.1f} mm (ratio {m['deflection_ratio']:.2f}); "
            + (
                ""
                if m.get("predicted_deflection_along_force_push_end_m") is None
                else f"with the stiffness at the end of the push {m['predicted_deflection_along_force_push_end_m'] * 1e3:.1f} mm; "
            )
            + f"max deflection {m['max_deflection_m'] * 1e3:.1f} mm; back within 1 mm "
            + ("never" if m["recovered_within_1mm_s"] is None else f"{m['recovered_within_1mm_s']:.2f} s after the push")
        )
    s = results.settings
    lines.append("")
    lines.append(
        f"demos: {len(s['demo_samples'])} x {s['demo_samples']} samples at {s['demo_rate_hz']:g} Hz, recorded in "
        f"{s['demo_record_time_s']:.1f} s; skill ({s['n_components']} Gaussians per system) trained in "
        f"{s['fit_report']['train_time_s']:.2f} s; skill stepped at {s['skill_rate_hz']:g} Hz, controller and physics at 1 kHz; "
        f"{s['duration_s']:g} s simulated per run"
    )
    lines.append("reach: TCP stays within 5 mm and 1 deg of the goal from then on; settle: within 1 mm and 0.2 deg (s)")
    return "\n".join(lines)


def save_plots(results: StackingResults, out_dir: str | Path) -> list[Path]:
    """Write PNG plots (matplotlib, Agg) of every run to ``out_dir``.

    Per run ``stack_<run>.png``: desired vs executed position and quaternion components, and the
    stiffness eigenvalues over time; ``stack_paths_3d.png``: the demonstrations and every run in
    3-D; ``stack_push_deflection.png``: the push run's deflection against ``K_p^-1 F``.

    Returns
    -------
    list of Path
        The files written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    colors = ("tab:red", "tab:green", "tab:blue", "tab:purple")
    for name, r in results.runs.items():
        fig, ax = plt.subplots(2, 2, figsize=(12, 7), sharex=True)
        for i, c in enumerate("xyz"):
            ax[0, 0].plot(r.t, r.p_d[:, i], "--", color=colors[i], label=f"{c} desired")
            ax[0, 0].plot(r.t, r.p[:, i], "-", color=colors[i], alpha=0.7, label=f"{c} executed")
            ax[0, 0].axhline(r.spec.goal_p[i], color=colors[i], lw=0.5, ls=":")
        ax[0, 0].set_ylabel("position (m)")
        ax[0, 0].legend(ncol=3, fontsize=7)
        sign = np.where((r.q_d @ r.spec.goal_q)[:, None] < 0, -1.0, 1.0)
        for i, c in enumerate("wxyz"):
            ax[0, 1].plot(r.t, sign[:, 0] * r.q_d[:, i], "--", color=colors[i], label=f"{c} desired")
            ax[0, 1].plot(r.t, sign[:, 0] * r.q[:, i] * np.sign(np.sum(r.q * r.q_d, axis=1)), "-", color=colors[i], alpha=0.7, label=f"{c} executed")
        ax[0, 1].set_ylabel("quaternion")
        ax[0, 1].legend(ncol=4, fontsize=7)
        for i in range(3):
            ax[1, 0].plot(r.t, r.K_p_eig[:, i], color=colors[i], label=f"lambda {i + 1}")
            ax[1, 1].plot(r.t, r.K_o_eig[:, i], color=colors[i], label=f"lambda {i + 1}")
        ax[1, 0].set_ylabel("K_p eigenvalues (N/m)")
        ax[1, 1].set_ylabel("K_o eigenvalues (Nm/rad)")
        for a in ax[1]:
            a.set_xlabel("time (s)")
            a.legend(fontsize=7)
        if r.spec.push_force is not None:
            for a in ax.ravel():
                a.axvspan(r.spec.push_start_s, r.spec.push_start_s + r.spec.push_duration_s, color="orange", alpha=0.2)
        m = r.metrics
        fig.suptitle(
            f"stacking run '{name}': final error {m['final_pos_err_m'] * 1e3:.2f} mm, {m['final_ori_err_deg']:.3f} deg; "
            f"RMS tracking {m['rms_tracking_err_m'] * 1e3:.1f} mm"
        )
        fig.tight_layout()
        path = out / f"stack_{name}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)

    fig = plt.figure(figsize=(8, 7))
    ax3 = fig.add_subplot(projection="3d")
    for i, p in enumerate(results.demos.positions):
        ax3.plot(*p.T, color="0.5", lw=1, label="demonstrations" if i == 0 else None)
    for (name, r), c in zip(results.runs.items(), colors):
        ax3.plot(*r.p_d.T, "--", color=c, lw=1)
        ax3.plot(*r.p.T, "-", color=c, lw=1.5, label=f"{name} (executed; dashed: desired)")
        ax3.scatter(*r.spec.goal_p, color=c, marker="x", s=50)
    ax3.set_xlabel("x (m)")
    ax3.set_ylabel("y (m)")
    ax3.set_zlabel("z (m)")
    ax3.legend(fontsize=7)
    ax3.set_title("bottle stacking: demonstrations and executions")
    path = out / "stack_paths_3d.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    written.append(path)

    if "push" in results.runs and "original" in results.runs:
        r, ref = results.runs["push"], results.runs["original"]
        m = r.metrics
        f = np.asarray(m["push_force_n"])
        u = f / np.linalg.norm(f)
        dev = r.p - ref.p
        fig, ax = plt.subplots(figsize=(8, 4))
        ax.plot(r.t, dev @ u * 1e3, label="deflection along F (pushed - unpushed)")
        ax.plot(r.t, np.linalg.norm(dev, axis=1) * 1e3, label="|deflection|")
        ax.axhline(m["predicted_deflection_along_force_m"] * 1e3, color="k", ls="--", label="K_p^-1 F along F (at the push)")
        ax.axvspan(m["push_start_s"], m["push_start_s"] + m["push_duration_s"], color="orange", alpha=0.2, label="push")
        ax.set_xlim(m["push_start_s"] - 0.5, m["push_start_s"] + m["push_duration_s"] + 1.5)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("mm")
        ax.legend(fontsize=8)
        ax.set_title(f"push of {np.linalg.norm(f):.0f} N for {m['push_duration_s']:.1f} s during the stacking motion")
        fig.tight_layout()
        path = out / "stack_push_deflection.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)
    return written
