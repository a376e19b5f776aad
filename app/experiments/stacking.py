"""Simulated kinesthetic demonstrations of the paper's bottle stacking (Section 7).

:func:`make_stacking_demos` returns pose demonstrations that start at different poses behind and
above the rack and end at the paper's stacking pose ``STACK_GOAL_P``, ``STACK_GOAL_Q``. They are
not drawn analytically: a designed, human-like reference is *executed by the simulated Panda*
(MuJoCo, Cartesian impedance control at 1 kHz, a firm hand: 1000 N/m, 150 Nm/rad) and the
recorded samples are the simulated TCP poses, as a kinesthetic recording on the real robot
would be (reachable, with the arm's own lag and smoothing). This module chooses the starts and
the waypoints; the reference, its timing and tremor and the recording loop are
:mod:`app.robot.kinesthetic`'s, shared with the drilling task.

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

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.robot.defaults import RUNTIME
from app.robot.kinesthetic import PoseDemos, human_reference, random_unit, record_demos
from app.robot.panda import STACK_GOAL_P, STACK_GOAL_Q, STACK_START_JOINTS
from app.robot.simulation import PandaSim
from sdsrm.manifolds import quat_from_rotvec, quat_multiply

__all__ = ["NOMINAL_STARTS", "StackingDemos", "make_stacking_demos", "record_stacking_demos"]

Array = NDArray[np.float64]

#: Start positions of the first three demonstrations relative to the goal (m), and the angles (deg)
#: by which their start orientation differs from the goal orientation.
NOMINAL_STARTS: tuple[tuple[tuple[float, float, float], float], ...] = (
    ((-0.05, -0.20, 0.15), 15.0),
    ((0.06, -0.22, 0.10), 20.0),
    ((-0.14, -0.10, 0.19), 25.0),
)

StackingDemos = PoseDemos
"""Recorded stacking demonstrations (:class:`app.robot.kinesthetic.PoseDemos`)."""


def _start_pose(d: int, rng: np.random.Generator, goal_p: Array, goal_q: Array) -> tuple[Array, Array]:
    """Start of demo ``d``: behind and above the rack, turned 15-25 degrees from the goal orientation."""
    if d < len(NOMINAL_STARTS):
        offset, angle = NOMINAL_STARTS[d]
        p_start = goal_p + np.asarray(offset) + rng.uniform(-0.015, 0.015, size=3)
    else:
        offset = np.array([rng.uniform(-0.15, 0.08), rng.uniform(-0.24, -0.08), rng.uniform(0.09, 0.20)])
        angle = rng.uniform(15.0, 25.0)
        p_start = goal_p + offset
    q_start = quat_multiply(quat_from_rotvec(np.deg2rad(angle + rng.uniform(-3, 3)) * random_unit(rng)), goal_q)
    return p_start, q_start


def _design_reference(
    rng: np.random.Generator,
    p_start: Array,
    q_start: Array,
    goal_p: Array,
    goal_q: Array,
) -> tuple[Array, Array]:
    """A human-like stacking reference at 1 kHz: positions (N, 3) and orientations (N, 4)."""
    duration = rng.uniform(3.5, 5.0)
    # Path: lift, over the rack, lower into it from above.
    towards = goal_p - p_start
    towards[2] = 0.0
    lift = p_start + 0.15 * towards + np.array([0.0, 0.0, rng.uniform(0.03, 0.06)])
    above = goal_p + np.array([*rng.uniform(-0.015, 0.015, size=2), rng.uniform(0.16, 0.20)])
    pre = goal_p + np.array([0.0, 0.0, 0.05])
    waypoints = np.stack([p_start, lift, above, pre, goal_p])
    # The orientation is done by the time the bottle is above the rack.
    return human_reference(rng, waypoints, q_start, goal_q, duration, rotation_end=(0.70, 0.80))


def record_stacking_demos(
    n_demos: int = 3,
    seed: int = 0,
    rate_hz: float = RUNTIME.demo_rate_hz,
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
    sim = PandaSim("stack") if sim is None else sim
    return record_demos(
        sim,
        n_demos=n_demos,
        seed=seed,
        rate_hz=rate_hz,
        goal_p=goal_p,
        goal_q=goal_q,
        rest_joints=STACK_START_JOINTS,
        start=_start_pose,
        design=_design_reference,
    )


def make_stacking_demos(
    n_demos: int = 3, seed: int = 0, rate_hz: float = RUNTIME.demo_rate_hz
) -> tuple[list[Array], list[Array], float]:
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
        TCP positions (m), ending at :data:`app.robot.STACK_GOAL_P` (within a few mm).
    orientations : list of array, shape (L_d, 4)
        Unit quaternions ``(w, x, y, z)``, ending at :data:`app.robot.STACK_GOAL_Q` (up to sign).
    dt : float
        Sampling time ``1 / rate_hz`` (s).

    Examples
    --------
    >>> positions, orientations, dt = make_stacking_demos()
    >>> skill = PoseSkill(n_components=10).fit(positions, orientations, dt)  # doctest: +SKIP
    """
    demos = record_stacking_demos(n_demos, seed, rate_hz)
    return demos.positions, demos.orientations, demos.dt
