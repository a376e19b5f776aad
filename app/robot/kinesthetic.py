"""Simulated kinesthetic demonstrations, shared by the paper's robot tasks (stacking, drilling).

A task describes *where* a demonstration goes: where it starts and through which waypoints it
passes to the goal. This module does the rest, the same way for every task:

* :func:`human_reference` turns the waypoints into a human-like reference at 1 kHz: a cubic
  spline through them, a bell-shaped (minimum-jerk) speed profile along the arc length with a
  gentle pace modulation, the orientation turned from the start to the goal orientation within
  a window of the motion (also minimum-jerk), and low-pass filtered hand tremor, faded in and
  out so the demonstration starts and ends at rest.
* :func:`record_demos` *executes* each reference on the simulated Panda (MuJoCo, Cartesian
  impedance control at 1 kHz with a firm hand: 1000 N/m, 150 Nm/rad) and records the simulated
  TCP poses, as a kinesthetic recording on the real robot would be (reachable, with the arm's
  own lag and smoothing). Each demonstration is recorded from rest at its start until the arm
  rests at the goal (the reference ends, then up to 1 s of holding until the TCP speed falls
  below 1 mm/s).

Everything is deterministic for a given seed: the task's choices and the ones made here draw
from one random generator, in a fixed order.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline
from scipy.ndimage import gaussian_filter1d

from sdsrm.manifolds import (
    quat_angle,
    quat_conjugate,
    quat_exp,
    quat_from_rotvec,
    quat_log,
    quat_multiply,
    quat_rotation_vector,
)

from .defaults import RUNTIME
from .simulation import PandaSim

__all__ = [
    "PHYSICS_DT",
    "PoseDemos",
    "StartPose",
    "ReferenceDesign",
    "human_reference",
    "min_jerk",
    "min_jerk_rate",
    "random_unit",
    "record_demos",
    "smooth_noise",
]

Array = NDArray[np.float64]

PHYSICS_DT = RUNTIME.physics_dt_s
"""Rate of the references and of the recording loop (s): the physics step."""
_TRACK_K_P, _TRACK_K_O = RUNTIME.goal_stiffness  # a firm hand guiding the robot: N/m, Nm/rad

StartPose = Callable[[int, np.random.Generator, Array, Array], tuple[Array, Array]]
"""``start(d, rng, goal_p, goal_q) -> (p_start (3,), q_start (4,))`` of demonstration ``d``."""
ReferenceDesign = Callable[[np.random.Generator, Array, Array, Array, Array], tuple[Array, Array]]
"""``design(rng, p_start, q_start, goal_p, goal_q) -> (positions (N, 3), orientations (N, 4))`` at 1 kHz."""


@dataclass(frozen=True)
class PoseDemos:
    """Recorded pose demonstrations.

    Attributes
    ----------
    positions : list of array, shape (L_d, 3)
        Simulated TCP positions (m), base frame.
    orientations : list of array, shape (L_d, 4)
        Simulated TCP orientations ``(w, x, y, z)``, sign-continuous.
    joints : list of array, shape (L_d, 7)
        Arm joint positions (rad) at the same samples (``joints[d][0]`` resets a simulation to the
        start of demo ``d``).
    reference_positions : list of array, shape (L_d, 3)
        The designed reference at the same samples (for plots; held at the goal at the end).
    dt : float
        Sampling time (s).
    goal_p : array, shape (3,)
    goal_q : array, shape (4,)
        The pose the demonstrations end at.
    """

    positions: list[Array]
    orientations: list[Array]
    joints: list[Array]
    reference_positions: list[Array]
    dt: float
    goal_p: Array
    goal_q: Array


def min_jerk(s: ArrayLike) -> Array:
    """Minimum-jerk profile ``10 s^3 - 15 s^4 + 6 s^5`` of the phase ``s`` (clipped to [0, 1])."""
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s**2)


def min_jerk_rate(s: ArrayLike) -> Array:
    """Derivative ``30 s^2 (1 - s)^2`` of :func:`min_jerk` with respect to ``s``; zero outside (0, 1).

    Divide by the duration for the rate in time.
    """
    s = np.asarray(s, dtype=float)
    inside = (s > 0.0) & (s < 1.0)
    return np.where(inside, 30.0 * s**2 * (1.0 - s) ** 2, 0.0)


def random_unit(rng: np.random.Generator) -> Array:
    """A random direction, shape (3,)."""
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def smooth_noise(rng: np.random.Generator, n: int, std: float, sigma_samples: float) -> Array:
    """Low-pass filtered noise, shape (n, 3), with a per-axis standard deviation of ``std``.

    Parameters
    ----------
    rng : numpy.random.Generator
    n : int
        Number of samples.
    std : float
        Standard deviation per axis.
    sigma_samples : float
        Width (samples) of the Gaussian smoothing.
    """
    # Drawn at a tenth of the rate and interpolated: the same spectrum below ~10 Hz, 10x cheaper.
    n_coarse = max(n // 10 + 2, 4)
    white = rng.normal(size=(n_coarse, 3))
    coarse = gaussian_filter1d(white, sigma_samples / 10.0, axis=0, mode="reflect")
    x = np.linspace(0.0, 1.0, n)
    xc = np.linspace(0.0, 1.0, n_coarse)
    smooth = np.stack([np.interp(x, xc, coarse[:, i]) for i in range(3)], axis=1)
    scale = smooth.std(axis=0)
    return smooth * (std / np.where(scale > 0, scale, 1.0))


def human_reference(
    rng: np.random.Generator,
    waypoints: ArrayLike,
    q_start: ArrayLike,
    goal_q: ArrayLike,
    duration_s: float,
    *,
    rotation_start: float = 0.0,
    rotation_end: tuple[float, float] = (0.70, 0.80),
    pace_modulation: tuple[float, float] = (0.05, 0.12),
    tremor_m: float = 0.003,
    tremor_rad: float = np.deg2rad(1.0),
    tremor_smoothing_s: float = 0.15,
    careful_end: float = 0.15,
) -> tuple[Array, Array]:
    """A human-like reference through ``waypoints`` at 1 kHz (see the module docstring).

    Parameters
    ----------
    rng : numpy.random.Generator
        Draws, in this order: the pace modulation, the end of the rotation, the position
        tremor, the orientation tremor.
    waypoints : array, shape (W, 3)
        From the start position to the goal position (m), W >= 2.
    q_start, goal_q : array, shape (4,)
        Start and goal orientation ``(w, x, y, z)``.
    duration_s : float
        Duration of the motion (s).
    rotation_start : float
        Fraction of the duration at which the rotation to the goal orientation begins.
    rotation_end : (float, float)
        Range of the fraction at which it is finished (drawn uniformly).
    pace_modulation : (float, float)
        Range of the relative amplitude of the pace modulation.
    tremor_m, tremor_rad : float
        Standard deviation of the position (m) and orientation (rad) tremor.
    tremor_smoothing_s : float
        Smoothing of the tremor (s).
    careful_end : float
        Fraction of the duration at the end without tremor (the placing is careful).

    Returns
    -------
    positions : array, shape (N, 3)
    orientations : array, shape (N, 4)
        ``N = round(duration_s / 1 ms) + 1`` samples; the last is the last waypoint and
        ``goal_q`` (up to sign).
    """
    waypoints = np.asarray(waypoints, dtype=float)
    q_start = np.asarray(q_start, dtype=float)
    goal_q = np.asarray(goal_q, dtype=float)
    n = int(round(duration_s / PHYSICS_DT)) + 1
    t = np.linspace(0.0, duration_s, n)

    chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(waypoints, axis=0), axis=1))])
    spline = CubicSpline(chord / chord[-1], waypoints, bc_type="natural")
    u_dense = np.linspace(0.0, 1.0, 4001)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(spline(u_dense), axis=0), axis=1))])

    # Timing: minimum jerk along the arc length, with a gentle pace modulation.
    tau = t / duration_s
    modulation = 1.0 + rng.uniform(*pace_modulation) * np.sin(2 * np.pi * tau) * np.sin(np.pi * tau)
    tau_mod = np.clip(tau * modulation, 0.0, 1.0)
    tau_mod = np.maximum.accumulate(tau_mod)
    s = arc[-1] * min_jerk(tau_mod)
    u = np.interp(s, arc, u_dense)
    positions = spline(u)

    t_rot = rng.uniform(*rotation_end)
    if np.dot(q_start, goal_q) < 0:
        goal_q = -goal_q
    delta = quat_log(quat_multiply(goal_q, quat_conjugate(q_start)))  # half-angle
    frac = min_jerk((tau - rotation_start) / (t_rot - rotation_start))[:, None]
    orientations = quat_multiply(quat_exp(frac * delta[None]), q_start[None])

    # Hand tremor, faded in and out.
    window = np.sin(np.pi * np.clip(tau / (1.0 - careful_end), 0.0, 1.0)) ** 2
    sigma = tremor_smoothing_s / PHYSICS_DT
    positions = positions + window[:, None] * smooth_noise(rng, n, tremor_m, sigma)
    tremor = window[:, None] * smooth_noise(rng, n, tremor_rad, sigma)
    orientations = quat_multiply(quat_from_rotvec(tremor), orientations)
    return positions, orientations


def _twist(positions: Array, orientations: Array, dt: float) -> tuple[Array, Array]:
    """Finite-difference linear and (full-angle, base-frame) angular velocities."""
    v = np.gradient(positions, dt, axis=0)
    w = np.zeros_like(v)
    w[:-1] = quat_rotation_vector(orientations[1:], orientations[:-1]) / dt
    w[-1] = w[-2] if len(w) > 1 else 0.0
    return v, w


def _drive(sim: PandaSim, positions: Array, orientations: Array) -> None:
    """Track a 1 kHz reference with velocity feed-forward, one physics step per sample."""
    v, w = _twist(positions, orientations, PHYSICS_DT)
    sim.set_target(positions[0], orientations[0], v[0], w[0], _TRACK_K_P, _TRACK_K_O)
    with sim.lock:  # constant stiffness: set once, then only the pose and twist
        for k in range(len(positions)):
            sim.controller.set_target(positions[k], orientations[k], v[k], w[k])
            sim.step(1)


def record_demos(
    sim: PandaSim,
    *,
    n_demos: int,
    seed: int,
    rate_hz: float,
    goal_p: ArrayLike,
    goal_q: ArrayLike,
    rest_joints: ArrayLike,
    start: StartPose,
    design: ReferenceDesign,
) -> PoseDemos:
    """Record simulated kinesthetic demonstrations of a task (see the module docstring).

    For each demonstration ``d``: ``start(d, rng, goal_p, goal_q)`` gives its start pose; the arm,
    reset at rest at ``rest_joints``, is brought there (1 s, not recorded) and left to settle;
    ``design(rng, p_start, q_start, goal_p, goal_q)`` gives the 1 kHz reference (usually
    :func:`human_reference` through the task's waypoints), which the arm executes while the
    TCP pose is recorded every ``1 / rate_hz`` s.

    Parameters
    ----------
    sim : PandaSim
        The simulation to record in (reset before each demonstration).
    n_demos : int
        Number of demonstrations (>= 1).
    seed : int
        Seed of the one random generator passed to ``start`` and ``design``.
    rate_hz : float
        Recording rate (Hz); must divide 1000 Hz (e.g. 50, 100, 200, 1000).
    goal_p : array, shape (3,)
        Goal position (m).
    goal_q : array, shape (4,)
        Goal orientation ``(w, x, y, z)``.
    rest_joints : array, shape (7,)
        Arm configuration the arm starts from (and its null-space posture), near the starts.
    start, design : callable
        See :data:`StartPose` and :data:`ReferenceDesign`.

    Returns
    -------
    PoseDemos

    Raises
    ------
    ValueError
        Bad arguments, or a demonstration that does not come to rest at the goal (within 5 mm
        and 1 degree), which would mean the reference was not reachable.
    """
    if int(n_demos) != n_demos or n_demos < 1:
        raise ValueError(f"n_demos must be a positive integer, got {n_demos}")
    if not (np.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"rate_hz must be positive, got {rate_hz}")
    every = 1.0 / (rate_hz * PHYSICS_DT)
    if abs(every - round(every)) > 1e-9:
        raise ValueError(f"rate_hz must divide 1000 Hz (the physics rate), got {rate_hz}")
    every = int(round(every))
    goal_p = np.asarray(goal_p, dtype=float)
    goal_q = np.asarray(goal_q, dtype=float)
    if goal_p.shape != (3,) or goal_q.shape != (4,) or abs(np.linalg.norm(goal_q) - 1.0) > RUNTIME.unit_norm_tolerance:
        raise ValueError("goal_p must have shape (3,) and goal_q be a unit quaternion (w, x, y, z)")
    goal_q = goal_q / np.linalg.norm(goal_q)
    rng = np.random.default_rng(seed)

    out_p: list[Array] = []
    out_q: list[Array] = []
    out_j: list[Array] = []
    out_r: list[Array] = []
    for d in range(int(n_demos)):
        p_start, q_start = start(d, rng, goal_p, goal_q)

        # Bring the arm to the demonstration's start (not recorded), and let it come to rest.
        sim.reset(rest_joints)
        p0, q0 = sim.ee_pose()
        if np.dot(q_start, q0) < 0:
            q_start = -q_start
        n_pre = 1000
        s = min_jerk(np.linspace(0.0, 1.0, n_pre))[:, None]
        pre_p = p0 + s * (p_start - p0)
        pre_q = quat_multiply(quat_exp(s * quat_log(quat_multiply(q_start, quat_conjugate(q0)))[None]), q0[None])
        _drive(sim, pre_p, pre_q)
        sim.set_target(p_start, q_start, K_p=_TRACK_K_P, K_o=_TRACK_K_O)
        sim.step(300)

        ref_p, ref_q = design(rng, p_start, q_start, goal_p, goal_q)
        v, w = _twist(ref_p, ref_q, PHYSICS_DT)
        rec_p, rec_q, rec_j, rec_r = [], [], [], []

        def record(k: int, ref: Array) -> None:
            if k % every == 0:
                p, q = sim.ee_pose()
                rec_p.append(p)
                rec_q.append(q)
                rec_j.append(sim.qpos)
                rec_r.append(ref.copy())

        k = 0
        sim.set_target(ref_p[0], ref_q[0], v[0], w[0], _TRACK_K_P, _TRACK_K_O)
        for i in range(len(ref_p)):
            record(k, ref_p[i])
            with sim.lock:
                sim.controller.set_target(ref_p[i], ref_q[i], v[i], w[i])
            sim.step(1)
            k += 1
        # Hold at the goal until the arm rests (at most 1 s), ending on a recorded sample.
        sim.set_target(ref_p[-1], ref_q[-1], K_p=_TRACK_K_P, K_o=_TRACK_K_O)
        for _ in range(1000):
            record(k, ref_p[-1])
            sim.step(1)
            k += 1
            if k % every == 0 and np.linalg.norm(sim.ee_velocity()[0]) < 1e-3 and len(rec_p) > 1:
                record(k, ref_p[-1])
                break
        pos, ori = np.array(rec_p), np.array(rec_q)
        err_p = np.linalg.norm(pos[-1] - goal_p)
        err_q = np.degrees(quat_angle(ori[-1], goal_q))
        if err_p > 5e-3 or err_q > 1.0:
            raise ValueError(
                f"demo {d} ended {err_p * 1e3:.1f} mm / {err_q:.2f} deg from the goal: reference not reachable"
            )
        out_p.append(pos)
        out_q.append(ori)
        out_j.append(np.array(rec_j))
        out_r.append(np.array(rec_r))
    return PoseDemos(out_p, out_q, out_j, out_r, 1.0 / rate_hz, goal_p.copy(), goal_q.copy())
