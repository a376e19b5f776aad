"""The one skill runner: a :class:`sdsrm.skill.PoseSkill` executed on the simulated Panda.

:func:`execute` is how the paper's robot experiments (:mod:`app.experiments.experiment`, stacking;
:mod:`app.experiments.drilling`, drilling) run a skill. The skill runs online: it is stepped every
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

:class:`SkillStepper` is the part both robot loops share, the teaching app's playback
(:class:`app.teaching.playback.Playback`) and :func:`execute`: it owns the skill's control period, the
latest desired pose, the extrapolation between two skill steps and the optional window in which
the plan is held against a load.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sdsrm.manifolds import quat_angle, quat_exp, quat_multiply
from sdsrm.skill import DesiredPose, PoseSkill

from .defaults import RUNTIME

if TYPE_CHECKING:
    from .simulation import PandaSim

__all__ = ["RunResult", "RunSpec", "SkillCommand", "SkillStepper", "angle_deg", "execute", "reach_time"]

Array = NDArray[np.float64]

#: Slack (s) when comparing simulated times: a sum of 1 ms steps is not exactly a multiple of 1 ms.
TIME_SLACK_S = 1e-9


class ReproductionLike(Protocol):
    """What the stepper needs of a skill's online generator (:meth:`sdsrm.skill.PoseSkill.start`)."""

    def step(
        self, dt: float | None = None, measured_p: ArrayLike | None = None, measured_q: ArrayLike | None = None
    ) -> DesiredPose: ...


@dataclass(frozen=True)
class SkillCommand:
    """What the impedance controller is sent at one instant.

    Attributes
    ----------
    p, q : array, shape (3,), (4,)
        Desired position (m) and orientation ``(w, x, y, z)``, extrapolated to the instant.
    desired : DesiredPose
        The skill's latest step: its velocity ``v``, ``w`` and stiffness ``K_p``, ``K_o`` are
        sent unchanged.
    stepped : bool
        Whether the skill was stepped at this instant (so the stiffness may have changed).
    """

    p: Array
    q: Array
    desired: DesiredPose
    stepped: bool


class SkillStepper:
    """Step a skill's reproduction at its control rate; extrapolate the desired pose in between.

    Every ``control_dt`` of simulated time the reproduction is stepped by ``control_dt``, with the
    measured pose (closed loop) when ``feedback`` and outside a hold window (see
    :meth:`hold_plan`); in between, the latest desired pose ``(p, q)`` with twist ``(v, w)``
    (``w`` full angle) is extrapolated to ``h`` seconds after that step as ``p + v h`` and
    ``exp(w h / 2) q`` (the project's half-angle :func:`sdsrm.manifolds.quat_exp`).

    Parameters
    ----------
    reproduction : ReproductionLike
        The skill's generator, ``skill.start(p0, q0)``.
    control_dt : float
        Period of the skill steps (s of simulated time), positive.
    start_time : float
        Simulated time at which ``desired`` holds (s).
    first_step_at : float, optional
        Simulated time of the first skill step; default ``start_time + control_dt``.
    desired : DesiredPose, optional
        The desired pose until the first step (``reproduction.current`` of a new generator);
        None when the first step is due at once.
    feedback : bool
        Whether the steps are given the measured pose.
    speed : float
        Seconds of the skill per simulated second, positive: each step advances the skill by
        ``speed * control_dt`` and its twist is scaled alike, so 0.5 moves along the same path
        at half the pace. May be changed between ticks.

    Attributes
    ----------
    desired : DesiredPose or None
        The latest desired pose (its twist already scaled by ``speed``).
    desired_time : float
        The simulated time at which it holds.
    """

    def __init__(
        self,
        reproduction: ReproductionLike,
        control_dt: float,
        *,
        start_time: float,
        first_step_at: float | None = None,
        desired: DesiredPose | None = None,
        feedback: bool = True,
        speed: float = 1.0,
    ) -> None:
        if not (math.isfinite(control_dt) and control_dt > 0.0):
            raise ValueError(f"control_dt must be a positive number of seconds, got {control_dt}")
        if not (math.isfinite(speed) and speed > 0.0):
            raise ValueError(f"speed must be a positive number, got {speed}")
        self.speed = float(speed)
        self.reproduction = reproduction
        self.control_dt = float(control_dt)
        self.feedback = bool(feedback)
        self.desired = desired
        self.desired_time = float(start_time)
        self._next_step = float(start_time + control_dt if first_step_at is None else first_step_at)
        if desired is None and self._next_step > start_time + TIME_SLACK_S:
            raise ValueError("a stepper whose first step is not due at once needs the desired pose until then")
        self._hold: tuple[float, float] | None = None

    def hold_plan(self, start: float, end: float) -> None:
        """Step without the measured pose from ``start`` until before ``end`` (simulated s).

        For a load the robot is meant to resist: the closed loop would take the deflection it
        causes for a push and let the skill yield.
        """
        self._hold = (float(start), float(end))

    def skip_pause(self, held: float, now: float) -> None:
        """Leave out a pause of ``held`` seconds that ends at ``now`` (simulated s).

        The extrapolation goes on from where the pause stopped it, and the next step is due at once.
        """
        self.desired_time += float(held)
        self._next_step = float(now)

    def due(self, t: float) -> bool:
        """Whether a skill step is due at simulated time ``t``."""
        return t + TIME_SLACK_S >= self._next_step

    def tick(self, t: float, measured_p: ArrayLike | None = None, measured_q: ArrayLike | None = None) -> SkillCommand:
        """The command at simulated time ``t``, stepping the skill first if a step is due.

        Parameters
        ----------
        t : float
            Simulated time (s), not decreasing between calls.
        measured_p, measured_q : array, shape (3,), (4,), optional
            The measured hand pose, handed to the step when ``feedback`` and outside the hold
            window.

        Returns
        -------
        SkillCommand
        """
        stepped = self.due(t)
        if stepped:
            self._next_step += self.control_dt
            if self._next_step < t:  # fell behind: the next step one period from now
                self._next_step = t + self.control_dt
            dt = self.control_dt * self.speed
            if self.feedback and not self._holding(t):
                d = self.reproduction.step(dt, measured_p=measured_p, measured_q=measured_q)
            else:
                d = self.reproduction.step(dt)
            if self.speed != 1.0:  # the same path at another pace: the twist scales with it
                d = replace(d, v=self.speed * np.asarray(d.v, float), w=self.speed * np.asarray(d.w, float))
            self.desired = d
            self.desired_time = t
        p, q = self.extrapolate(t - self.desired_time)
        return SkillCommand(p, q, self.desired, stepped)

    def extrapolate(self, h: float) -> tuple[Array, Array]:
        """The latest desired pose moved on by ``h`` seconds with its twist.

        Returns
        -------
        p : array, shape (3,)
            ``p + v h``.
        q : array, shape (4,)
            ``exp(w h / 2) q``; ``q`` itself at ``h = 0``.
        """
        d = self.desired
        if d is None:
            raise RuntimeError("no desired pose yet: the first skill step has not been taken")
        p = np.asarray(d.p, dtype=float)
        q = np.asarray(d.q, dtype=float)
        if h == 0.0:
            return p, q
        return p + h * np.asarray(d.v, dtype=float), quat_multiply(
            quat_exp((0.5 * h) * np.asarray(d.w, dtype=float)), q
        )

    def _holding(self, t: float) -> bool:
        return self._hold is not None and self._hold[0] - TIME_SLACK_S <= t < self._hold[1] - TIME_SLACK_S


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
    return np.degrees(quat_angle(q, g))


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
    skill_rate_hz: float = RUNTIME.experiment_skill_rate_hz,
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
        times, real-time factors (listed in :func:`app.experiments.experiment.run_stacking`); with a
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
    if spec.push_torque is not None and spec.push_force is None:
        raise ValueError("push_torque needs push_force (zeros for a pure torque)")
    sim.reset(start_joints)
    p0, q0 = sim.ee_pose()  # either sign: the skill turns the short way
    t_wall, t_cpu = time.perf_counter(), time.process_time()
    rep = skill.start(p0, q0)
    stepper = SkillStepper(rep, dt_skill, start_time=sim.time, desired=rep.current, feedback=spec.feedback)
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
    if spec.hold_plan_after_push_s is not None and k_push >= 0:
        k_hold_end = k_push_end + int(round(spec.hold_plan_after_push_s / sim.dt))
        stepper.hold_plan(sim.time + k_push * sim.dt, sim.time + k_hold_end * sim.dt)
    for k in range(n):
        p, q = sim.ee_pose()
        cmd = stepper.tick(sim.time, p, q)
        d = cmd.desired
        p_cmd, q_cmd = cmd.p, cmd.q
        if cmd.stepped:
            norm_dev = max(norm_dev, abs(np.linalg.norm(d.q) - 1.0))
            kp_eig, ko_eig = np.linalg.eigvalsh(d.K_p), np.linalg.eigvalsh(d.K_o)
        if cmd.stepped or k == 0:
            sim.set_target(p_cmd, q_cmd, d.v, d.w, d.K_p, d.K_o)
        else:
            # Between skill steps the stiffness is kept: only the pose and twist change.
            with sim.lock:
                sim.controller.set_target(p_cmd, q_cmd, d.v, d.w)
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

    result = RunResult(spec, T, P_d, Q_d, P, Q, KP, KO, KP_mat, KO_mat)
    result.metrics.update(_run_metrics(result, skill_rate_hz, norm_dev, cmd_norm_dev, wall, cpu))
    if spec.push_force is not None and K_at_push is not None:
        result.metrics.update(_push_metrics(spec, K_at_push, K_at_push_end))
    return result


def _run_metrics(
    run: RunResult, skill_rate_hz: float, norm_dev: float, cmd_norm_dev: float, wall: float, cpu: float
) -> dict[str, Any]:
    """The metrics of a finished run (see :func:`execute`): errors, tracking, stiffness, times."""
    spec, T = run.spec, run.t
    goal_p, goal_q = spec.goal_p, spec.goal_q
    pos_err = np.linalg.norm(run.p - goal_p, axis=1)
    ori_err = angle_deg(run.q, goal_q)
    des_pos_err = np.linalg.norm(run.p_d - goal_p, axis=1)
    des_ori_err = angle_deg(run.q_d, goal_q)
    track = np.linalg.norm(run.p_d - run.p, axis=1)
    track_o = np.degrees(quat_angle(run.q_d, run.q))
    KP, KO = run.K_p_eig, run.K_o_eig
    return {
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


def _push_metrics(spec: RunSpec, K_at_push: Array, K_at_push_end: Array | None) -> dict[str, Any]:
    """The metrics of a run's push (see :func:`execute`), from the stiffness at its start and end."""
    f = np.asarray(spec.push_force, dtype=float)
    metrics: dict[str, Any] = {
        "push_force_n": f.tolist(),
        "push_start_s": spec.push_start_s,
        "push_duration_s": spec.push_duration_s,
        "push_K_p_eig": np.linalg.eigvalsh(K_at_push).tolist(),
        "predicted_deflection_m": np.linalg.solve(K_at_push, f).tolist(),
    }
    if spec.push_torque is not None:
        metrics["push_torque_nm"] = np.asarray(spec.push_torque, dtype=float).tolist()
    if K_at_push_end is not None:
        metrics["push_end_K_p_eig"] = np.linalg.eigvalsh(K_at_push_end).tolist()
        metrics["predicted_deflection_push_end_m"] = np.linalg.solve(K_at_push_end, f).tolist()
    return metrics
