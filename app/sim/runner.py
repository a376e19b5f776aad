"""The one skill runner: a :class:`sdsrm.skill.PoseSkill` executed on the simulated Panda.

:func:`execute` is how the paper's robot experiments (:mod:`app.sim.experiment`, stacking;
:mod:`app.sim.drilling`, drilling) run a skill. The skill runs online: it is stepped every
``1 / skill_rate_hz`` s with the measured TCP pose (closed loop; it re-anchors only when the
robot is more than 2 cm / 0.05 rad off, e.g. blocked), and between two skill steps the desired
pose is extrapolated with the skill's desired velocity (``p + v t``, ``exp(w t / 2) q``), so the
Cartesian impedance controller receives a smooth desired pose, velocity and stiffness every
millisecond.

A run may include an external load on the hand (:class:`RunSpec`): a force at the TCP and a
torque, for a while. A load the robot is meant to resist (a co-worker drilling) would be taken
for a push by the closed loop once it deflects the hand by more than the re-anchoring distance,
and the skill would yield; ``hold_plan_after_push_s`` keeps the skill on its plan (no measured
pose) while the load acts and for that long after it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sdsrm.manifolds import quat_exp, quat_multiply
from sdsrm.skill import PoseSkill

from .simulation import PandaSim

__all__ = ["RunResult", "RunSpec", "angle_deg", "execute", "reach_time"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class RunSpec:
    """One execution of a skill, towards a goal, optionally with a load on the hand.

    Attributes
    ----------
    name : str
    goal_p : array, shape (3,)
        Position goal (m).
    goal_q : array, shape (4,)
        Orientation goal ``(w, x, y, z)``.
    push_force : array, shape (3,), optional
        Force (N, base frame) pushed on the hand at the TCP, or None (no load).
    push_start_s, push_duration_s : float
        When and how long the push acts (s).
    feedback : bool
        Whether the skill is stepped with the measured pose (closed loop).
    push_torque : array, shape (3,), optional
        Torque (Nm, base frame) on the hand while the push acts, or None (a pure force). Needs
        ``push_force`` (use zeros for a pure torque).
    hold_plan_after_push_s : float, optional
        With ``feedback``: the skill is stepped without the measured pose from the start of the
        push until this long after its end (a load the robot resists, not a push to yield to);
        None: feedback throughout.
    """

    name: str
    goal_p: Array
    goal_q: Array
    push_force: Array | None = None
    push_start_s: float = 3.0
    push_duration_s: float = 0.3
    feedback: bool = True
    push_torque: Array | None = None
    hold_plan_after_push_s: float | None = None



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
    K_p, K_o : array, shape (N, 3, 3)
        The commanded stiffness matrices.
    metrics : dict
        See :func:`execute`.
    """

    spec: RunSpec
    t: Array
    p_d: Array
    q_d: Array
    p: Array
    q: Array
    K_p_eig: Array
    K_o_eig: Array
    K_p: Array
    K_o: Array
    metrics: dict[str, Any] = field(default_factory=dict)



def angle_deg(q: Array, g: Array) -> Array:
    """Rotation angle (deg) between unit quaternions (rows of ``q``) and ``g``."""
    c = np.clip(np.abs(q @ g), 0.0, 1.0)
    return np.degrees(2.0 * np.arccos(c))


def reach_time(t: Array, ok: Array) -> float | None:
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
        Fitted; its goals are set to the run's goal (the orientation with the sign nearer its
        current goal).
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
        Its ``metrics``: final errors of the executed and the desired pose, tracking errors,
        unit-norm deviations, stiffness eigenvalues at the start and the end, reach and settle
        times, real-time factors (listed in :func:`app.sim.experiment.run_stacking`); with a
        push also ``push_force_n`` (and ``push_torque_nm``), ``push_start_s``,
        ``push_duration_s``, ``push_K_p_eig`` and ``predicted_deflection_m`` (``K_p^-1 F`` with
        the stiffness at the start of the push; ``*_push_end*`` at its end).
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
    skill.goal_orientation = spec.goal_q  # the skill takes q or -q, whichever is nearer its learned goal
    sim.reset(start_joints)
    p0, q0 = sim.ee_pose()  # either sign: the skill turns the short way
    t_wall, t_cpu = time.perf_counter(), time.process_time()
    rep = skill.start(p0, q0)
    d = rep.current
    norm_dev = abs(np.linalg.norm(d.q) - 1.0)
    cmd_norm_dev = 0.0
    T = np.empty(n)
    P_d, Q_d, P, Q = np.empty((n, 3)), np.empty((n, 4)), np.empty((n, 3)), np.empty((n, 4))
    KP, KO = np.empty((n, 3)), np.empty((n, 3))
    KP_mat, KO_mat = np.empty((n, 3, 3)), np.empty((n, 3, 3))
    K_at_push: Array | None = None
    kp_eig, ko_eig = np.linalg.eigvalsh(d.K_p), np.linalg.eigvalsh(d.K_o)
    k_push = int(round(spec.push_start_s / sim.dt)) if spec.push_force is not None else -1
    k_push_end = k_push + int(round(spec.push_duration_s / sim.dt)) if k_push >= 0 else -1
    K_at_push_end: Array | None = None
    if spec.push_torque is not None and spec.push_force is None:
        raise ValueError("push_torque needs push_force (zeros for a pure torque)")
    k_hold_end = -1
    if spec.hold_plan_after_push_s is not None and k_push >= 0:
        k_hold_end = k_push_end + int(round(spec.hold_plan_after_push_s / sim.dt))
    for k in range(n):
        p, q = sim.ee_pose()
        if k > 0 and k % every == 0:
            if spec.feedback and not (k_push <= k < k_hold_end):
                d = rep.step(dt_skill, measured_p=p, measured_q=q)
            else:
                d = rep.step(dt_skill)
            norm_dev = max(norm_dev, abs(np.linalg.norm(d.q) - 1.0))
            kp_eig, ko_eig = np.linalg.eigvalsh(d.K_p), np.linalg.eigvalsh(d.K_o)
        tau = (k % every) * sim.dt
        if tau > 0.0:
            # Between skill steps: extrapolate with the desired twist; the stiffness is kept.
            p_cmd = d.p + tau * d.v
            q_cmd = quat_multiply(quat_exp((0.5 * tau) * d.w), d.q)
            with sim.lock:
                sim.controller.set_target(p_cmd, q_cmd, d.v, d.w)
        else:
            p_cmd, q_cmd = d.p, d.q
            sim.set_target(p_cmd, q_cmd, d.v, d.w, d.K_p, d.K_o)
        cmd_norm_dev = max(cmd_norm_dev, abs(math.sqrt(float(q_cmd @ q_cmd)) - 1.0))
        if k == k_push:
            sim.apply_push(spec.push_force, spec.push_duration_s, torque=spec.push_torque)
            K_at_push = d.K_p.copy()
        if k == k_push_end:
            K_at_push_end = d.K_p.copy()
        T[k] = sim.time
        P_d[k], Q_d[k], P[k], Q[k] = p_cmd, q_cmd, p, q
        KP[k], KO[k] = kp_eig, ko_eig
        KP_mat[k], KO_mat[k] = d.K_p, d.K_o
        sim.step(1)
    wall = time.perf_counter() - t_wall
    cpu = time.process_time() - t_cpu
    p_end, q_end = sim.ee_pose()
    # The last rows: the state after the final step.
    T = np.append(T, sim.time)
    P, Q = np.vstack([P, p_end]), np.vstack([Q, q_end])
    P_d, Q_d = np.vstack([P_d, P_d[-1]]), np.vstack([Q_d, Q_d[-1]])
    KP, KO = np.vstack([KP, KP[-1]]), np.vstack([KO, KO[-1]])
    KP_mat, KO_mat = np.concatenate([KP_mat, KP_mat[-1:]]), np.concatenate([KO_mat, KO_mat[-1:]])

    goal_p, goal_q = spec.goal_p, spec.goal_q
    pos_err = np.linalg.norm(P - goal_p, axis=1)
    ori_err = angle_deg(Q, goal_q)
    des_pos_err = np.linalg.norm(P_d - goal_p, axis=1)
    des_ori_err = angle_deg(Q_d, goal_q)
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
        "reach_time_s": reach_time(T, (pos_err <= 5e-3) & (ori_err <= 1.0)),
        "desired_reach_time_s": reach_time(T, (des_pos_err <= 5e-3) & (des_ori_err <= 1.0)),
        "settle_time_s": reach_time(T, (pos_err <= 1e-3) & (ori_err <= 0.2)),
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
                **({} if spec.push_torque is None else {"push_torque_nm": np.asarray(spec.push_torque, dtype=float).tolist()}),
                "push_K_p_eig": np.linalg.eigvalsh(K_at_push).tolist(),
                "predicted_deflection_m": np.linalg.solve(K_at_push, f).tolist(),
            }
        )
        if K_at_push_end is not None:
            metrics["push_end_K_p_eig"] = np.linalg.eigvalsh(K_at_push_end).tolist()
            metrics["predicted_deflection_push_end_m"] = np.linalg.solve(K_at_push_end, f).tolist()
    return RunResult(spec, T, P_d, Q_d, P, Q, KP, KO, KP_mat, KO_mat, metrics)
