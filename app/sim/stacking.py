"""Simulated kinesthetic demonstrations of the paper's bottle stacking (Section 7).

:func:`make_stacking_demos` returns pose demonstrations that start at different poses behind and
above the rack and end at the paper's stacking pose ``STACK_GOAL_P``, ``STACK_GOAL_Q``. They are
not drawn analytically: a designed, human-like reference is *executed by the simulated Panda*
(MuJoCo, Cartesian impedance control at 1 kHz, a firm hand: 1000 N/m, 150 Nm/rad) and the
recorded samples are the simulated TCP poses, as a kinesthetic recording on the real robot
would be (reachable, with the arm's own lag and smoothing).

The reference of one demonstration
----------------------------------
* Start: a nominal start (``NOMINAL_STARTS``, then random ones for more than three demos) jittered
  by up to 1.5 cm, and the goal orientation turned by 15-25 degrees about a random axis.
* Path: a cubic spline through start, a lift (3-6 cm up and a little towards the rack), a point
  16-20 cm above the rack (so the held bottle clears the rack's walls), a point 5 cm above the
  goal, and the goal: the bottle is lifted over the rack and lowered into it from above.
* Timing: a bell-shaped (minimum-jerk) speed profile along the arc length over 3.5-5 s, slightly
  modulated (a person does not move at a perfectly smooth pace).
* Orientation: from the start orientation to the goal orientation, finished when the bottle is
  above the rack (70-80 % of the duration), also minimum-jerk.
* Hand tremor: low-pass filtered noise (about 3 mm and 1 degree, 150 ms smoothing), faded in and
  out so the demonstration starts and ends at rest.

Each demonstration is recorded from rest at its start until the arm rests at the goal (the
reference ends, then up to 1 s of holding until the TCP speed falls below 1 mm/s). Everything is
deterministic for a given ``seed``; three demos take about 1.3 s of wall time (2 s on a
busy machine).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline
from scipy.ndimage import gaussian_filter1d

from sdsrm.manifolds import quat_conjugate, quat_exp, quat_log, quat_multiply

from .panda import STACK_GOAL_P, STACK_GOAL_Q, STACK_START_JOINTS
from .simulation import PandaSim

__all__ = ["NOMINAL_STARTS", "StackingDemos", "make_stacking_demos", "record_stacking_demos"]

Array = NDArray[np.float64]

#: Start positions of the first three demonstrations relative to the goal (m), and the angles (deg)
#: by which their start orientation differs from the goal orientation.
NOMINAL_STARTS: tuple[tuple[tuple[float, float, float], float], ...] = (
    ((-0.05, -0.20, 0.15), 15.0),
    ((0.06, -0.22, 0.10), 20.0),
    ((-0.14, -0.10, 0.19), 25.0),
)

_PHYSICS_DT = 1e-3
_TRACK_K_P = 1000.0  # a firm hand guiding the robot: N/m
_TRACK_K_O = 150.0  # Nm/rad


@dataclass(frozen=True)
class StackingDemos:
    """Recorded stacking demonstrations.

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
        The stacking pose the demonstrations end at.
    """

    positions: list[Array]
    orientations: list[Array]
    joints: list[Array]
    reference_positions: list[Array]
    dt: float
    goal_p: Array
    goal_q: Array


def _min_jerk(s: Array) -> Array:
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s**2)


def _rotvec_quat(rotvec: Array) -> Array:
    """Unit quaternion(s) of full-angle rotation vector(s)."""
    return quat_exp(0.5 * np.asarray(rotvec, dtype=float))


def _random_unit(rng: np.random.Generator) -> Array:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def _smooth_noise(rng: np.random.Generator, n: int, std: float, sigma_samples: float) -> Array:
    """(n, 3) low-pass filtered noise with a per-axis standard deviation of about ``std``."""
    # Drawn at a tenth of the rate and interpolated: the same spectrum below ~10 Hz, 10x cheaper.
    n_coarse = max(n // 10 + 2, 4)
    white = rng.normal(size=(n_coarse, 3))
    coarse = gaussian_filter1d(white, sigma_samples / 10.0, axis=0, mode="reflect")
    x = np.linspace(0.0, 1.0, n)
    xc = np.linspace(0.0, 1.0, n_coarse)
    smooth = np.stack([np.interp(x, xc, coarse[:, i]) for i in range(3)], axis=1)
    scale = smooth.std(axis=0)
    return smooth * (std / np.where(scale > 0, scale, 1.0))


def _design_reference(
    rng: np.random.Generator,
    p_start: Array,
    q_start: Array,
    goal_p: Array,
    goal_q: Array,
) -> tuple[Array, Array]:
    """A human-like reference at 1 kHz: positions (N, 3) and orientations (N, 4)."""
    duration = rng.uniform(3.5, 5.0)
    n = int(round(duration / _PHYSICS_DT)) + 1
    t = np.linspace(0.0, duration, n)

    # Path: lift, over the rack, lower into it from above.
    towards = goal_p - p_start
    towards[2] = 0.0
    lift = p_start + 0.15 * towards + np.array([0.0, 0.0, rng.uniform(0.03, 0.06)])
    above = goal_p + np.array([*rng.uniform(-0.015, 0.015, size=2), rng.uniform(0.16, 0.20)])
    pre = goal_p + np.array([0.0, 0.0, 0.05])
    waypoints = np.stack([p_start, lift, above, pre, goal_p])
    chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(waypoints, axis=0), axis=1))])
    spline = CubicSpline(chord / chord[-1], waypoints, bc_type="natural")
    u_dense = np.linspace(0.0, 1.0, 4001)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(spline(u_dense), axis=0), axis=1))])

    # Timing: minimum jerk along the arc length, with a gentle pace modulation.
    tau = t / duration
    modulation = 1.0 + rng.uniform(0.05, 0.12) * np.sin(2 * np.pi * tau) * np.sin(np.pi * tau)
    tau_mod = np.clip(tau * modulation, 0.0, 1.0)
    tau_mod = np.maximum.accumulate(tau_mod)
    s = arc[-1] * _min_jerk(tau_mod)
    u = np.interp(s, arc, u_dense)
    positions = spline(u)

    # Orientation: done by the time the bottle is above the rack.
    t_rot = rng.uniform(0.70, 0.80)
    if np.dot(q_start, goal_q) < 0:
        goal_q = -goal_q
    delta = quat_log(quat_multiply(goal_q, quat_conjugate(q_start)))  # half-angle
    frac = _min_jerk(tau / t_rot)[:, None]
    orientations = quat_multiply(quat_exp(frac * delta[None]), q_start[None])

    # Hand tremor, faded in and out (and zero over the last 15 %: the placing is careful).
    window = np.sin(np.pi * np.clip(tau / 0.85, 0.0, 1.0)) ** 2
    sigma = 0.15 / _PHYSICS_DT
    positions = positions + window[:, None] * _smooth_noise(rng, n, 0.003, sigma)
    tremor = window[:, None] * _smooth_noise(rng, n, np.deg2rad(1.0), sigma)
    orientations = quat_multiply(_rotvec_quat(tremor), orientations)
    return positions, orientations


def _twist(positions: Array, orientations: Array, dt: float) -> tuple[Array, Array]:
    """Finite-difference linear and (full-angle, base-frame) angular velocities."""
    v = np.gradient(positions, dt, axis=0)
    w = np.zeros_like(v)
    rel = quat_multiply(orientations[1:], quat_conjugate(orientations[:-1]))
    rel = np.where(rel[:, :1] < 0, -rel, rel)
    w[:-1] = 2.0 * quat_log(rel) / dt
    w[-1] = w[-2] if len(w) > 1 else 0.0
    return v, w


def _drive(sim: PandaSim, positions: Array, orientations: Array) -> None:
    """Track a 1 kHz reference with velocity feed-forward, one physics step per sample."""
    v, w = _twist(positions, orientations, _PHYSICS_DT)
    sim.set_target(positions[0], orientations[0], v[0], w[0], _TRACK_K_P, _TRACK_K_O)
    with sim.lock:  # constant stiffness: set once, then only the pose and twist
        for k in range(len(positions)):
            sim.controller.set_target(positions[k], orientations[k], v[k], w[k])
            sim.step(1)


def record_stacking_demos(
    n_demos: int = 3,
    seed: int = 0,
    rate_hz: float = 50.0,
    goal_p: ArrayLike = STACK_GOAL_P,
    goal_q: ArrayLike = STACK_GOAL_Q,
    sim: PandaSim | None = None,
) -> StackingDemos:
    """Record simulated kinesthetic stacking demonstrations (see the module docstring).

    Parameters
    ----------
    n_demos : int
        Number of demonstrations (>= 1). The first three start at :data:`NOMINAL_STARTS`
        (jittered), further ones at random starts behind and above the rack.
    seed : int
        Seed of all random choices: the same seed gives the same demonstrations.
    rate_hz : float
        Recording rate (Hz); must divide 1000 Hz (e.g. 50, 100, 200, 1000).
    goal_p : array, shape (3,)
        Stacking position (m); default the paper's.
    goal_q : array, shape (4,)
        Stacking orientation ``(w, x, y, z)``; default the paper's.
    sim : PandaSim, optional
        A simulation to record in (it is reset); default a new one with the stacking scene.

    Returns
    -------
    StackingDemos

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
    every = 1.0 / (rate_hz * _PHYSICS_DT)
    if abs(every - round(every)) > 1e-9:
        raise ValueError(f"rate_hz must divide 1000 Hz (the physics rate), got {rate_hz}")
    every = int(round(every))
    goal_p = np.asarray(goal_p, dtype=float)
    goal_q = np.asarray(goal_q, dtype=float)
    if goal_p.shape != (3,) or goal_q.shape != (4,) or abs(np.linalg.norm(goal_q) - 1.0) > 1e-3:
        raise ValueError("goal_p must have shape (3,) and goal_q be a unit quaternion (w, x, y, z)")
    goal_q = goal_q / np.linalg.norm(goal_q)
    rng = np.random.default_rng(seed)
    sim = PandaSim("stack") if sim is None else sim

    out_p: list[Array] = []
    out_q: list[Array] = []
    out_j: list[Array] = []
    out_r: list[Array] = []
    for d in range(int(n_demos)):
        if d < len(NOMINAL_STARTS):
            offset, angle = NOMINAL_STARTS[d]
            p_start = goal_p + np.asarray(offset) + rng.uniform(-0.015, 0.015, size=3)
        else:
            offset = np.array([rng.uniform(-0.15, 0.08), rng.uniform(-0.24, -0.08), rng.uniform(0.09, 0.20)])
            angle = rng.uniform(15.0, 25.0)
            p_start = goal_p + offset
        q_start = quat_multiply(_rotvec_quat(np.deg2rad(angle + rng.uniform(-3, 3)) * _random_unit(rng)), goal_q)

        # Bring the arm to the demonstration's start (not recorded), and let it come to rest.
        sim.reset(STACK_START_JOINTS)
        p0, q0 = sim.ee_pose()
        if np.dot(q_start, q0) < 0:
            q_start = -q_start
        n_pre = 1000
        s = _min_jerk(np.linspace(0.0, 1.0, n_pre))[:, None]
        pre_p = p0 + s * (p_start - p0)
        pre_q = quat_multiply(quat_exp(s * quat_log(quat_multiply(q_start, quat_conjugate(q0)))[None]), q0[None])
        _drive(sim, pre_p, pre_q)
        sim.set_target(p_start, q_start, K_p=_TRACK_K_P, K_o=_TRACK_K_O)
        sim.step(300)

        ref_p, ref_q = _design_reference(rng, p_start, q_start, goal_p, goal_q)
        v, w = _twist(ref_p, ref_q, _PHYSICS_DT)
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
        err_q = np.degrees(2 * np.arccos(min(1.0, abs(float(ori[-1] @ goal_q)))))
        if err_p > 5e-3 or err_q > 1.0:
            raise ValueError(f"demo {d} ended {err_p * 1e3:.1f} mm / {err_q:.2f} deg from the goal: reference not reachable")
        out_p.append(pos)
        out_q.append(ori)
        out_j.append(np.array(rec_j))
        out_r.append(np.array(rec_r))
    return StackingDemos(out_p, out_q, out_j, out_r, 1.0 / rate_hz, goal_p.copy(), goal_q.copy())


def make_stacking_demos(n_demos: int = 3, seed: int = 0, rate_hz: float = 50.0) -> tuple[list[Array], list[Array], float]:
    """Three (by default) realistic bottle-stacking demonstrations, recorded in simulation.

    See the module docstring for how they are made; deterministic for a given ``seed``.

    Parameters
    ----------
    n_demos : int
        Number of demonstrations.
    seed : int
        Random seed.
    rate_hz : float
        Recording rate (Hz), a divisor of 1000.

    Returns
    -------
    positions : list of array, shape (L_d, 3)
        TCP positions (m), ending at :data:`app.sim.STACK_GOAL_P` (within a few mm).
    orientations : list of array, shape (L_d, 4)
        Unit quaternions ``(w, x, y, z)``, ending at :data:`app.sim.STACK_GOAL_Q` (up to sign).
    dt : float
        Sampling time ``1 / rate_hz`` (s).

    Examples
    --------
    >>> positions, orientations, dt = make_stacking_demos()
    >>> skill = PoseSkill(n_components=10).fit(positions, orientations, dt)  # doctest: +SKIP
    """
    demos = record_stacking_demos(n_demos, seed, rate_hz)
    return demos.positions, demos.orientations, demos.dt
