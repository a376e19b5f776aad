"""Reproduction: the learned skill drives the simulated Panda under Cartesian impedance control.

:class:`Playback` is a controller that the simulation loop ticks after every physics step. Every
``control_dt`` of simulation time it asks the skill's online generator for the next desired
pose, velocity and stiffness (:meth:`sdsrm.skill.PoseSkill.start`, ``step``), closing the loop
on the *measured* hand pose, and hands them to the impedance controller. It keeps the desired
and executed paths and the stiffness over time for drawing and plotting.

Phases
------
``"approach"``
    Only when starting from a demo's start that is away from the hand: the hand is brought to
    the start along a smooth (minimum-jerk) path under constant stiffness.
``"running"``
    The skill is in control. The goal may be switched at any time.
``"done"``
    Stopped (by :meth:`Playback.stop` or the optional time limit); the controller keeps holding
    the last desired pose. Convergence alone does not end a playback: the skill keeps the hand
    at the goal, so a switched goal or a push is answered at once (see ``converged``).
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from app.robot.defaults import RUNTIME
from app.robot.kinesthetic import min_jerk, min_jerk_rate
from app.robot.runner import TIME_SLACK_S, SkillStepper
from sdsrm.manifolds import UnitQuaternion, quat_angle, quat_conjugate, quat_log, quat_multiply, quat_slerp
from sdsrm.skill import DesiredPose

_ROTATIONS = UnitQuaternion()


class SimLike(Protocol):
    """What the app needs of a simulation (see :class:`app.robot.simlink.SimLink`)."""

    @property
    def time(self) -> float: ...

    def ee_pose(self) -> tuple[np.ndarray, np.ndarray]: ...

    def ee_velocity(self) -> tuple[np.ndarray, np.ndarray]: ...

    def set_target(
        self,
        p: np.ndarray,
        q: np.ndarray,
        v: np.ndarray | None = None,
        w: np.ndarray | None = None,
        K_p: np.ndarray | None = None,
        K_o: np.ndarray | None = None,
    ) -> None: ...


@dataclass
class Trace:
    """Sampled history of a reproduction (simulation time, desired and executed poses)."""

    t: list[float] = field(default_factory=list)
    p_des: list[np.ndarray] = field(default_factory=list)
    q_des: list[np.ndarray] = field(default_factory=list)
    p_act: list[np.ndarray] = field(default_factory=list)
    q_act: list[np.ndarray] = field(default_factory=list)
    K_p: list[np.ndarray] = field(default_factory=list)
    K_o: list[np.ndarray] = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        """The trace as arrays: ``t`` (n,), ``p_des``/``p_act`` (n, 3), ``q_*`` (n, 4), ``K_*`` (n, 3, 3)."""
        n = len(self.t)
        return {
            "t": np.array(self.t[:n]),
            "p_des": np.array(self.p_des[:n]).reshape(-1, 3),
            "q_des": np.array(self.q_des[:n]).reshape(-1, 4),
            "p_act": np.array(self.p_act[:n]).reshape(-1, 3),
            "q_act": np.array(self.q_act[:n]).reshape(-1, 4),
            "K_p": np.array(self.K_p[:n]).reshape(-1, 3, 3),
            "K_o": np.array(self.K_o[:n]).reshape(-1, 3, 3),
        }


class Playback:
    """Run a learned pose skill on a simulation.

    Parameters
    ----------
    skill : PoseSkill-like
        Fitted; ``skill.start(p0, q0)`` returns a generator with ``step(dt, measured_p, measured_q)``.
    sim : SimLike
        The simulation (its current hand pose is the start when ``start_pose`` is None).
    start_pose : (p, q) or None
        Where the reproduction starts: a demo's first pose, or None for the current hand pose.
    control_dt : float
        Period of the skill's generator in simulation seconds.
    log_dt : float
        Period of the trace samples.
    time_limit : float or None
        The reproduction stops after this many simulation seconds; None: it runs until
        :meth:`stop` (the skill keeps holding the goal, which may still be moved).
    max_trace : int
        The trace keeps at most this many samples; when full, every other one is dropped and
        the logging period doubles, so the trace always covers the whole playback.
    approach_stiffness : (float, float)
        Translational and rotational stiffness of the approach phase.
    converge_tol : (float, float)
        Position (m) and orientation (rad) errors below which the hand counts as at the goal.
    """

    def __init__(
        self,
        skill: Any,
        sim: SimLike,
        *,
        start_pose: tuple[np.ndarray, np.ndarray] | None = None,
        control_dt: float = RUNTIME.app_control_dt_s,
        log_dt: float = 0.02,
        time_limit: float | None = None,
        max_trace: int = 3000,
        approach_stiffness: tuple[float, float] = RUNTIME.approach_stiffness,
        converge_tol: tuple[float, float] = (0.002, 0.02),
    ) -> None:
        self.skill = skill
        self.sim = sim
        self.control_dt = control_dt
        self.log_dt = log_dt
        self.time_limit = time_limit
        self.max_trace = max_trace
        self.converged = False
        self.converged_after: float | None = None
        self.goal_error: tuple[float, float] | None = None
        self.moved_wall: float | None = None
        self.converge_tol = converge_tol
        self._t_desired = sim.time
        self._approach_K = approach_stiffness
        self._lock = threading.RLock()
        self.trace = Trace()
        self.phase = "approach"
        self.message = ""
        self.desired: Any = None
        p_now, q_now = sim.ee_pose()
        self._t0 = sim.time
        self._next_control = sim.time
        self._next_log = sim.time
        self._converged_since: float | None = None
        self.moved_at: float | None = None  # simulation time of the first command
        self._paused_at: float | None = None
        self._message_before_pause = ""
        self._t_skill0 = sim.time  # set again when the skill takes over from the approach
        self._speed = 1.0
        self._stepper: SkillStepper | None = None  # the skill's clock and extrapolation, once it runs
        if start_pose is None:
            self.start_p, self.start_q = np.array(p_now), np.array(q_now)
            self._begin_skill()
        else:
            self.start_p = np.asarray(start_pose[0], dtype=float)
            self.start_q = np.asarray(start_pose[1], dtype=float)
            dist_p = float(np.linalg.norm(self.start_p - p_now))
            dist_q = float(quat_angle(self.start_q, q_now))
            if dist_p < 0.005 and dist_q < 0.03:
                self._begin_skill()
            else:
                self._approach_from = (np.array(p_now), np.array(q_now))
                self._approach_T = float(np.clip(max(dist_p / 0.25, dist_q / 1.0), 0.6, 3.0))
                self.message = f"Moving to the start ({self._approach_T:.1f} s)"

    # ------------------------------------------------------------------------------------------
    def _begin_skill(self) -> None:
        # The generator starts at the measured hand pose: the skill closes the loop from there.
        p, q = self.sim.ee_pose()
        rep = self.skill.start(np.asarray(p, float), np.asarray(q, float))
        # The first skill step is on the control clock; until then the approach's last desired
        # pose is held (none when starting at once: the first step is due now).
        self._stepper = SkillStepper(
            rep,
            self.control_dt,
            start_time=self._t_desired,
            first_step_at=self._next_control,
            desired=self.desired,
            speed=self._speed,
        )
        self.phase = "running"
        self._t_skill0 = self.sim.time
        self.message = "Reproducing the skill"

    @property
    def running(self) -> bool:
        """Whether the playback still commands motion (approach or running)."""
        return self.phase in ("approach", "running")

    @property
    def elapsed(self) -> float:
        """Simulation seconds since the playback started."""
        return self.sim.time - self._t0

    @property
    def speed(self) -> float:
        """Seconds of the skill per simulated second (1: the demonstrated pace)."""
        return self._speed

    @speed.setter
    def speed(self, value: float) -> None:
        with self._lock:
            self._speed = float(value)
            if self._stepper is not None:
                self._stepper.speed = self._speed

    @property
    def paused(self) -> bool:
        """Whether the playback holds the hand (see :meth:`pause`)."""
        return self._paused_at is not None

    def pause(self) -> None:
        """Hold the hand at the pose commanded now, at the skill's stiffness, until :meth:`resume`."""
        with self._lock:
            if not self.running or self._paused_at is not None:
                return
            self._paused_at = self.sim.time
            self._message_before_pause = self.message
            d = self.desired
            if d is not None:
                zero = np.zeros(3)
                self.sim.set_target(np.asarray(d.p, float), np.asarray(d.q, float), zero, zero, d.K_p, d.K_o)
            self.message = "Paused: press Resume to go on"

    def resume(self) -> None:
        """Go on after :meth:`pause`: the skill continues from its state, the clocks skip the pause."""
        with self._lock:
            if self._paused_at is None:
                return
            held = self.sim.time - self._paused_at
            self._paused_at = None
            # The pause is not part of the motion: approach, convergence and trace times skip it.
            self._t0 += held
            self._t_skill0 += held
            self._t_desired += held
            if self._converged_since is not None:
                self._converged_since += held
            self._next_control = self._next_log = self.sim.time
            if self._stepper is not None:
                self._stepper.skip_pause(held, self.sim.time)
            self.message = self._message_before_pause

    def stop(self, message: str = "Stopped") -> None:
        """End the playback; the controller keeps holding the last desired pose."""
        with self._lock:
            if self.running:
                self.phase = "done"
                self.message = message

    def tick(self) -> None:
        """Advance the controller after a physics step (call after every ``sim.step``).

        Every ``control_dt`` the skill's generator gives the next desired pose; in between, the
        desired pose is extrapolated with the desired velocity, so the impedance controller sees
        a smooth reference. The measured pose is always handed to the generator, which decides
        whether the hand is far enough off the plan (a push) to continue from where it is.
        """
        with self._lock:
            t = self.sim.time
            if self.phase == "done" or self._paused_at is not None:
                return
            if self.phase == "approach":
                if t + TIME_SLACK_S >= self._next_control:
                    self._next_control += self.control_dt
                    if self._next_control < t:
                        self._next_control = t + self.control_dt
                    self._tick_approach(t)
                    self._note_first_command(t)
            else:
                stepper = self._stepper
                assert stepper is not None  # set when the phase became "running"
                p, q = self.sim.ee_pose() if stepper.due(t) else (None, None)
                cmd = stepper.tick(t, p, q)
                d = self.desired = cmd.desired
                if cmd.stepped:
                    self._check_done(t, p, q)
                    self._note_first_command(t)
                if self.phase == "running":
                    self.sim.set_target(cmd.p, cmd.q, d.v, d.w, d.K_p, d.K_o)
            self._log(t)

    def _note_first_command(self, t: float) -> None:
        if self.moved_at is None:
            self.moved_at = t
            self.moved_wall = time.perf_counter()

    def _tick_approach(self, t: float) -> None:
        T = self._approach_T
        s = (t - self._t0) / T
        p0, q0 = self._approach_from
        a = float(min_jerk(s))
        da = float(min_jerk_rate(s)) / T
        p_d = (1 - a) * p0 + a * self.start_p
        v_d = da * (self.start_p - p0)
        q_d = quat_slerp(q0, self.start_q, a)
        rel = quat_multiply(self._approach_q_target(), quat_conjugate(q0))
        w_d = 2.0 * da * quat_log(rel)
        kp, ko = self._approach_K
        self.desired = DesiredPose(p_d, q_d, v_d, w_d, kp * np.eye(3), ko * np.eye(3))
        self._t_desired = t
        self.sim.set_target(p_d, q_d, v_d, w_d, kp * np.eye(3), ko * np.eye(3))
        if s >= 1.0:
            p, q = self.sim.ee_pose()
            settled = float(np.linalg.norm(p - self.start_p)) < 0.004 and quat_angle(q, self.start_q) < 0.03
            if settled or s > 2.0:
                self._begin_skill()

    def _approach_q_target(self) -> np.ndarray:
        q0 = self._approach_from[1]
        return _ROTATIONS.canonical(q0, np.asarray(self.start_q, float))

    def _check_done(self, t: float, p: np.ndarray, q: np.ndarray) -> None:
        """Track convergence; the skill stays in control (the goal may still move)."""
        goal_p = np.asarray(self.skill.goal_position, dtype=float)
        goal_q = np.asarray(self.skill.goal_orientation, dtype=float)
        err_p = float(np.linalg.norm(p - goal_p))
        err_q = float(quat_angle(q, goal_q))
        self.goal_error = (err_p, err_q)
        if err_p < self.converge_tol[0] and err_q < self.converge_tol[1]:
            if self._converged_since is None:
                self._converged_since = t
            if t - self._converged_since > 0.3 and not self.converged:
                self.converged = True
                self.converged_after = t - self._t_skill0
                self.message = (
                    f"At the goal after {self.converged_after:.1f} s "
                    f"(error {1000 * err_p:.1f} mm, {np.degrees(err_q):.1f} deg)"
                )
        else:
            self._converged_since = None
            if self.converged and (err_p > 3 * self.converge_tol[0] or err_q > 3 * self.converge_tol[1]):
                self.converged = False
                self.message = "Reproducing the skill"
        if self.time_limit is not None and t - self._t0 > self.time_limit:
            self.phase = "done"
            self.message = (
                f"Time limit {self.time_limit:.0f} s reached (goal error {1000 * err_p:.1f} mm, "
                f"{np.degrees(err_q):.1f} deg)"
            )

    def _log(self, t: float) -> None:
        if t + 1e-9 < self._next_log or self.desired is None:
            return
        self._next_log += self.log_dt
        if self._next_log < t:
            self._next_log = t + self.log_dt
        p, q = self.sim.ee_pose()
        d = self.desired
        tr = self.trace
        tr.p_des.append(np.array(d.p, float))
        tr.q_des.append(np.array(d.q, float))
        tr.p_act.append(np.array(p, float))
        tr.q_act.append(np.array(q, float))
        tr.K_p.append(np.array(d.K_p, float))
        tr.K_o.append(np.array(d.K_o, float))
        tr.t.append(t - self._t0)  # appended last: readers use len(t)
        if len(tr.t) > self.max_trace:
            # Keep the whole motion from its start: every other sample, and log half as often.
            for lst in (tr.t, tr.p_des, tr.q_des, tr.p_act, tr.q_act, tr.K_p, tr.K_o):
                del lst[1::2]
            self.log_dt *= 2.0


def predict_path(
    skill: Any, p0: np.ndarray, q0: np.ndarray, *, dt: float = 0.02, max_time: float = 12.0, tol: float = 1e-3
) -> dict[str, np.ndarray]:
    """Roll the skill out without a robot (open loop) from ``(p0, q0)``, for drawing.

    Returns
    -------
    dict
        ``t`` (n,), ``p`` (n, 3), ``q`` (n, 4), ``K_p`` (n, 3, 3); it stops once the desired
        pose is within ``tol`` of the goal and nearly still, or after ``max_time`` seconds.
    """
    rep = skill.start(np.asarray(p0, float), np.asarray(q0, float))
    goal = np.asarray(skill.goal_position, float)
    ts, ps, qs, ks = [0.0], [np.asarray(p0, float)], [np.asarray(q0, float)], []
    d = None
    for i in range(1, int(max_time / dt) + 1):
        d = rep.step(dt)
        if not ks:
            ks.append(np.array(d.K_p, float))
        ts.append(i * dt)
        ps.append(np.array(d.p, float))
        qs.append(np.array(d.q, float))
        ks.append(np.array(d.K_p, float))
        if np.linalg.norm(ps[-1] - goal) < tol and np.linalg.norm(d.v) < 0.01:
            break
    if not ks:
        ks.append(np.eye(3))
    return {"t": np.array(ts), "p": np.array(ps), "q": np.array(qs), "K_p": np.array(ks)}
