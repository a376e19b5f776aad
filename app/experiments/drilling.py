"""The drilling experiment of the paper (Section 7, Fig. 11) in simulation.

The robot takes a wooden plate from a container on the table and brings it to a drilling pose,
compliant on the way and at maximum stiffness at the goal; there a co-worker drills the plate
and the robot keeps the pose against the drill's push and torque.

Scene (``"drill"``, :mod:`app.robot.panda`)
    The container stands on the table at :data:`app.robot.panda.CONTAINER_CENTER`; the plate
    (16 x 12 x 1.2 cm) stands in it and is held by its top edge between the fingers. At the
    drilling pose :data:`~app.robot.panda.DRILL_GOAL_P`, :data:`~app.robot.panda.DRILL_GOAL_Q` the
    hand points down and the plate normal (the hand's finger axis) is the base x axis; the
    co-worker stands in front of the robot and drills along the plate normal, towards the
    robot: the drilling direction ``d`` is ``-x`` (:func:`app.robot.panda.drill_axis`). The hole
    is the plate's centre, 4.5 cm below the TCP.

Demonstrations (:func:`record_drilling_demos`)
    Recorded the way the stacking ones are (:mod:`app.robot.kinesthetic`): a human-like reference
    executed by the simulated Panda. Each starts at a different grasp: the plate stands at a
    different place in the container (up to 7 cm along it, 1 cm across) and turned by a
    different angle about the vertical (up to 10 degrees, plus a small tilt). The path pulls
    the plate straight up out of the container, swings it over to the drilling pose (a random
    via point), and approaches the pose from the robot's side and slightly from above; the
    plate is turned by 90 degrees about the vertical once it is out of the container. All end
    at rest at the drilling pose: the variability is large at the start and vanishes at the
    goal.

Skill
    :class:`sdsrm.skill.PoseSkill` (10 Gaussians per system) with the stiffness of eq. 24 from
    the demonstrations' variability, at most ``k_p = 1000 N/m`` and ``k_o = 150 Nm/rad``
    (the paper's values) where the demonstrations agree: at the drilling pose.

Execution and load (:func:`run_drilling`)
    The skill runs on the robot with the one skill runner :func:`app.robot.runner.execute` (closed
    loop at 50 Hz, controller at 1 kHz), from the first demonstration's grasp. At the drilling
    pose the drill loads the plate at the hole: a push along ``d`` (default 31 N) and a torque
    about ``d`` (default 4.7 Nm, a right-hand drill turning the plate with the bit), held for
    some seconds, then released. Moved to the TCP, the load is the force plus the drill torque
    plus the push's moment about the TCP (the hole is below the TCP, so the push also tilts the
    plate about the horizontal axis perpendicular to ``d``). While the load acts, and for
    :data:`HOLD_AFTER_LOAD_S` after its release, the skill is stepped without the measured pose:
    the deflection is the controller's doing, and the closed loop would otherwise take the
    deflection (more than its 2 cm re-anchoring distance) for a new start and give way.

Figures (see :func:`run_drilling`)
    Deviations of the executed TCP from the drilling pose: along ``d`` (position) and about
    ``d`` (orientation, full angle); the *reaction* is the controller's restoring spring term
    of eq. 20 along / about ``d``, ``-d . K_p (p_d - p)`` and ``-d . K_o e_o`` with the commanded
    stiffness at that instant (the damping term vanishes at rest); at steady state it equals
    the applied load. The paper's figures, 3.1 cm / 31 N and 1.8 deg / 4.7 Nm with 1000 N/m and
    150 Nm/rad, are the same products (:data:`PAPER`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from app.robot.defaults import RUNTIME
from app.robot.kinesthetic import PoseDemos, human_reference, random_unit, record_demos
from app.robot.panda import (
    DRILL_GOAL_P,
    DRILL_GOAL_Q,
    DRILL_START_JOINTS,
    DRILL_START_P,
    DRILL_START_Q,
    drill_axis,
)
from app.robot.runner import RunResult, RunSpec, angle_deg, execute, reach_time
from app.robot.simulation import PandaSim
from sdsrm.bench.plots import pyplot
from sdsrm.manifolds import quat_from_rotvec, quat_multiply, quat_rotation_vector
from sdsrm.skill import PoseSkill

__all__ = [
    "DRILL_FORCE_N",
    "DRILL_TORQUE_NM",
    "HOLD_AFTER_LOAD_S",
    "NOMINAL_GRASPS",
    "PAPER",
    "DrillingResults",
    "drilling_to_json",
    "format_drilling",
    "record_drilling_demos",
    "run_drilling",
    "save_drilling_plots",
]

Array = NDArray[np.float64]

#: Grasps of the first three demonstrations: the plate's offset along and across the container
#: from its middle (m), and its turn about the vertical (deg).
NOMINAL_GRASPS: tuple[tuple[float, float, float], ...] = (
    (-0.07, 0.008, 10.0),
    (0.06, -0.008, -8.0),
    (0.0, 0.0, 3.0),
)

DRILL_FORCE_N = 31.0
"""Default push of the drill along the drilling direction (N): the paper's reaction force."""
DRILL_TORQUE_NM = 4.7
"""Default drill torque about the drilling direction (Nm): the paper's reaction torque."""
HOLD_AFTER_LOAD_S = 1.0
"""How long after the release the skill still runs without the measured pose (s)."""

PAPER: dict[str, float] = {
    "max_pos_dev_m": 0.031,
    "reaction_force_n": 31.0,
    "max_ori_dev_deg": 1.8,
    "reaction_torque_nm": 4.7,
    "k_p_goal": 1000.0,
    "k_o_goal": 150.0,
}
"""The paper's drilling figures (Section 7): deviations and reactions at 1000 N/m, 150 Nm/rad."""


# ------------------------------------------------------------------------------ demonstrations
def _grasp(d: int, rng: np.random.Generator, goal_p: Array, goal_q: Array) -> tuple[Array, Array]:
    """Start of demo ``d``: the TCP holding the plate where it stands in the container."""
    if d < len(NOMINAL_GRASPS):
        along, across, turn = NOMINAL_GRASPS[d]
        along += rng.uniform(-0.01, 0.01)
        across += rng.uniform(-0.003, 0.003)
        turn += rng.uniform(-3.0, 3.0)
    else:
        along, across, turn = rng.uniform(-0.08, 0.08), rng.uniform(-0.01, 0.01), rng.uniform(-12.0, 12.0)
    p_start = DRILL_START_P + np.array([along, across, 0.0])
    # The plate stands turned about the vertical and leans a little (it rests on the container).
    turn_q = quat_from_rotvec(np.deg2rad(turn) * np.array([0.0, 0.0, 1.0]))
    lean_q = quat_from_rotvec(np.deg2rad(rng.uniform(0.5, 3.0)) * random_unit(rng))
    return p_start, quat_multiply(lean_q, quat_multiply(turn_q, DRILL_START_Q))


def _drilling_reference(
    rng: np.random.Generator, p_start: Array, q_start: Array, goal_p: Array, goal_q: Array
) -> tuple[Array, Array]:
    """A human-like reference from the container to the drilling pose at 1 kHz."""
    duration = rng.uniform(4.0, 5.5)
    # Straight up out of the container (the plate's bottom clears the walls), over to the
    # drilling pose through a random via point, in from the robot's side and slightly above.
    up = p_start + np.array([0.0, 0.0, rng.uniform(0.04, 0.05)])
    out = p_start + np.array([0.0, 0.0, rng.uniform(0.13, 0.16)])
    pre = goal_p + np.array([rng.uniform(-0.09, -0.06), rng.uniform(-0.02, 0.02), rng.uniform(0.03, 0.06)])
    via = 0.5 * (out + pre) + np.array([*rng.uniform(-0.04, 0.04, size=2), rng.uniform(0.04, 0.09)])
    waypoints = np.stack([p_start, up, out, via, pre, goal_p])
    # The plate turns once it is out of the container, and is square to the drill before the approach.
    return human_reference(rng, waypoints, q_start, goal_q, duration, rotation_start=0.2, rotation_end=(0.70, 0.80))


def record_drilling_demos(
    n_demos: int = 3, seed: int = 0, rate_hz: float = RUNTIME.demo_rate_hz, sim: PandaSim | None = None
) -> PoseDemos:
    """Record simulated kinesthetic drilling demonstrations (see the module docstring).

    Parameters
    ----------
    n_demos : int
        Number of demonstrations (>= 1). The first three start at :data:`NOMINAL_GRASPS`
        (jittered), further ones at random grasps in the container.
    seed : int
        Seed of all random choices: the same seed gives the same demonstrations.
    rate_hz : float
        Recording rate (Hz); must divide 1000 Hz.
    sim : PandaSim, optional
        A simulation to record in (it is reset); default a new one with the drilling scene.

    Returns
    -------
    PoseDemos
        Ending at rest at :data:`app.robot.panda.DRILL_GOAL_P`, :data:`app.robot.panda.DRILL_GOAL_Q`.
    """
    sim = PandaSim("drill") if sim is None else sim
    return record_demos(
        sim,
        n_demos=n_demos,
        seed=seed,
        rate_hz=rate_hz,
        goal_p=DRILL_GOAL_P,
        goal_q=DRILL_GOAL_Q,
        rest_joints=DRILL_START_JOINTS,
        start=_grasp,
        design=_drilling_reference,
    )


# ------------------------------------------------------------------------------ experiment
@dataclass
class DrillingResults:
    """Everything :func:`run_drilling` produced.

    Attributes
    ----------
    demos : PoseDemos
    skill : PoseSkill
    run : RunResult
        The execution with the load (1 kHz trajectories, stiffness matrices).
    figures : dict
        See :func:`run_drilling`.
    settings : dict
        Parameters of the experiment and the demo/training times.
    """

    demos: PoseDemos
    skill: PoseSkill
    run: RunResult
    figures: dict[str, Any]
    settings: dict[str, Any]

    def passed(self) -> dict[str, bool]:
        """The checks: at the goal before the load, deviations ``F / K`` within 10 %, back after it."""
        f = self.figures
        return {
            "at_goal_before_load": f["reach_time_s"] is not None and f["reach_time_s"] < f["load_start_s"],
            "pos_dev_matches_F_over_K": abs(f["pos_dev_ratio"] - 1.0) <= 0.1,
            "ori_dev_matches_tau_over_K": abs(f["ori_dev_ratio"] - 1.0) <= 0.1,
            "back_at_goal": f["final_pos_err_m"] <= 1e-3 and f["final_ori_err_deg"] <= 0.2,
        }


def _load_figures(run: RunResult, direction: Array, t_on: float, t_off: float) -> dict[str, Any]:
    """Deviations from the goal and the controller's reaction while the load acts, and the return."""
    t = run.t
    goal_p, goal_q = run.spec.goal_p, run.spec.goal_q
    dev_p = (run.p - goal_p) @ direction  # along the drilling direction (m)
    dev_o = quat_rotation_vector(run.q, np.broadcast_to(goal_q, run.q.shape)) @ direction  # about it (rad)
    # The spring terms of eq. 20, with the commanded stiffness at each instant.
    force = np.einsum("nij,nj->ni", run.K_p, run.p_d - run.p)
    torque = np.einsum("nij,nj->ni", run.K_o, quat_rotation_vector(run.q_d, run.q))
    reaction_f = -(force @ direction)
    reaction_t = -(torque @ direction)
    tilt = quat_rotation_vector(run.q, np.broadcast_to(goal_q, run.q.shape))
    tilt = tilt - np.outer(tilt @ direction, direction)  # rotation about the axes across d

    on = (t >= t_on) & (t < t_off)
    steady = (t >= t_off - 0.5) & (t < t_off)
    i_p = int(np.argmax(np.where(on, dev_p, -np.inf)))
    i_o = int(np.argmax(np.where(on, dev_o, -np.inf)))
    k_on = int(np.searchsorted(t, t_on))
    kp_d = float(direction @ run.K_p[k_on] @ direction)
    ko_d = float(direction @ run.K_o[k_on] @ direction)
    load = run.metrics
    f_along = float(np.asarray(load["push_force_n"]) @ direction)
    tau_along = float(np.asarray(load["push_torque_nm"]) @ direction)
    pred_p = float(direction @ np.linalg.solve(run.K_p[k_on], np.asarray(load["push_force_n"])))
    pred_o = float(direction @ np.linalg.solve(run.K_o[k_on], np.asarray(load["push_torque_nm"])))

    pos_err = np.linalg.norm(run.p - goal_p, axis=1)
    ori_err = angle_deg(run.q, goal_q)
    before, after = t < t_on, t >= t_off
    reached = reach_time(t[before], (pos_err[before] <= 5e-3) & (ori_err[before] <= 1.0))
    back = reach_time(t[after], (pos_err[after] <= 1e-3) & (ori_err[after] <= 0.2))
    desired_off = np.linalg.norm(run.p_d[on] - goal_p, axis=1)
    return {
        "max_pos_dev_m": float(dev_p[i_p]),
        "reaction_force_n": float(reaction_f[i_p]),
        "max_ori_dev_deg": float(np.degrees(dev_o[i_o])),
        "reaction_torque_nm": float(reaction_t[i_o]),
        "pos_dev_steady_m": float(dev_p[steady].mean()),
        "reaction_force_steady_n": float(reaction_f[steady].mean()),
        "ori_dev_steady_deg": float(np.degrees(dev_o[steady].mean())),
        "reaction_torque_steady_nm": float(reaction_t[steady].mean()),
        "max_tilt_across_deg": float(np.degrees(np.linalg.norm(tilt[on], axis=1).max())),
        "load_force_along_n": f_along,
        "load_torque_about_nm": tau_along,
        "K_p_along_at_load": kp_d,
        "K_o_about_at_load": ko_d,
        "K_p_eig_at_load": run.K_p_eig[k_on].tolist(),
        "K_o_eig_at_load": run.K_o_eig[k_on].tolist(),
        "K_p_eig_max_over_run": float(run.K_p_eig.max()),
        "K_o_eig_max_over_run": float(run.K_o_eig.max()),
        "K_p_eig_min_over_run": float(run.K_p_eig.min()),
        "K_o_eig_min_over_run": float(run.K_o_eig.min()),
        "predicted_pos_dev_m": pred_p,
        "predicted_ori_dev_deg": float(np.degrees(pred_o)),
        "pos_dev_ratio": float(dev_p[i_p] / pred_p),
        "ori_dev_ratio": float(dev_o[i_o] / pred_o),
        "desired_max_off_goal_during_load_m": float(desired_off.max()),
        "back_within_1mm_s": None if back is None else float(back - t_off),
        "reach_time_s": reached,
    }


def run_drilling(
    *,
    n_demos: int = 3,
    seed: int = 0,
    force_n: float = DRILL_FORCE_N,
    torque_nm: float = DRILL_TORQUE_NM,
    load_start_s: float = 7.0,
    load_duration_s: float = 4.0,
    after_load_s: float = 3.0,
    hold_plan: bool = True,
    skill_rate_hz: float = RUNTIME.experiment_skill_rate_hz,
    n_components: int = 10,
    demo_rate_hz: float = RUNTIME.demo_rate_hz,
    progress: bool = False,
) -> DrillingResults:
    """The drilling experiment in simulation (see the module docstring).

    Parameters
    ----------
    n_demos : int
        Number of demonstrations.
    seed : int
        Seed of the demonstrations and of the skill's GMM initialisation.
    force_n : float
        Push of the drill along the drilling direction (N), at the hole.
    torque_nm : float
        Drill torque about the drilling direction (Nm).
    load_start_s, load_duration_s : float
        When the drill starts loading the plate (s from the start of the motion; the robot
        should be at the goal by then) and for how long (s).
    after_load_s : float
        Simulated time after the release (s).
    hold_plan : bool
        Whether the skill runs without the measured pose while the load acts and
        :data:`HOLD_AFTER_LOAD_S` after it (default); False: closed loop throughout.
    skill_rate_hz : float
        How often the skill is stepped (Hz); the controller runs at 1 kHz regardless.
    n_components : int
        Gaussians per system.
    demo_rate_hz : float
        Recording rate of the demonstrations (Hz).
    progress : bool
        Print a line per stage.

    Returns
    -------
    DrillingResults
        ``figures``: ``max_pos_dev_m`` (largest deviation of the TCP from the drilling position
        along the drilling direction during the load) and ``reaction_force_n`` (the
        controller's spring force against the drill at that instant, ``-d . K_p (p_d - p)``);
        ``max_ori_dev_deg`` (largest rotation from the drilling orientation about the drilling
        direction) and ``reaction_torque_nm`` (``-d . K_o e_o`` then); ``*_steady_*`` (means over
        the last 0.5 s of the load); ``predicted_*`` (``K^-1`` load with the stiffness at the
        load's start) and the ratios; ``max_tilt_across_deg`` (rotation about the axes across
        ``d``, from the push's moment about the TCP); the stiffness along / about ``d`` and its
        eigenvalues at the load, their extremes over the run; ``final_pos_err_m`` and
        ``final_ori_err_deg`` (at the end, after the release), ``back_within_1mm_s`` (from the
        release until the TCP stays within 1 mm and 0.2 deg of the goal), ``reach_time_s``
        (before the load), ``desired_max_off_goal_during_load_m`` (the skill keeps the goal).
    """
    for name, value in (
        ("load_start_s", load_start_s),
        ("load_duration_s", load_duration_s),
        ("after_load_s", after_load_s),
    ):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be positive, got {value}")
    if not (np.isfinite(force_n) and np.isfinite(torque_nm)):
        raise ValueError("force_n and torque_nm must be finite")
    log = print if progress else (lambda *a, **k: None)

    sim = PandaSim("drill")
    t = time.perf_counter()
    demos = record_drilling_demos(n_demos, seed=seed, rate_hz=demo_rate_hz, sim=sim)
    demo_time = time.perf_counter() - t
    log(f"demos: {len(demos.positions)} recorded in {demo_time:.1f} s ({[len(p) for p in demos.positions]} samples)")
    skill = PoseSkill(n_components=n_components, seed=seed, k_p_goal=PAPER["k_p_goal"], k_o_goal=PAPER["k_o_goal"])
    skill.fit(demos.positions, demos.orientations, demos.dt)
    log(f"skill: trained in {skill.fit_report['train_time_s']:.2f} s")

    goal_p, goal_q = demos.goal_p, demos.goal_q
    hole, direction = drill_axis(goal_p, goal_q)
    force = force_n * direction
    # The drill's wrench at the hole, moved to the TCP (where the runner applies forces).
    torque_at_tcp = torque_nm * direction + np.cross(hole - goal_p, force)
    spec = RunSpec(
        "drill",
        goal_p,
        goal_q,
        push_force=force,
        push_start_s=load_start_s,
        push_duration_s=load_duration_s,
        feedback=True,
        push_torque=torque_at_tcp,
        hold_plan_after_push_s=HOLD_AFTER_LOAD_S if hold_plan else None,
    )
    duration = load_start_s + load_duration_s + after_load_s
    run = execute(sim, skill, spec, demos.joints[0][0], duration, skill_rate_hz)
    m = run.metrics
    log(f"run: {duration:g} s simulated, RTF {m['real_time_factor']:.1f}")

    figures = {
        **_load_figures(run, direction, load_start_s, load_start_s + load_duration_s),
        "final_pos_err_m": m["final_pos_err_m"],
        "final_ori_err_deg": m["final_ori_err_deg"],
        "load_start_s": load_start_s,
        "load_end_s": load_start_s + load_duration_s,
        "rms_tracking_err_m": m["rms_tracking_err_m"],
        "unit_norm_dev": m["unit_norm_dev"],
        "real_time_factor": m["real_time_factor"],
    }
    settings = {
        "n_demos": n_demos,
        "seed": seed,
        "force_n": force_n,
        "torque_nm": torque_nm,
        "drilling_direction": direction.tolist(),
        "hole_p": hole.tolist(),
        "load_force_at_tcp_n": force.tolist(),
        "load_torque_at_tcp_nm": torque_at_tcp.tolist(),
        "load_start_s": load_start_s,
        "load_duration_s": load_duration_s,
        "after_load_s": after_load_s,
        "hold_plan": hold_plan,
        "hold_after_load_s": HOLD_AFTER_LOAD_S if hold_plan else None,
        "goal_p": goal_p.tolist(),
        "goal_q": goal_q.tolist(),
        "k_p_goal": skill.k_p_goal,
        "k_o_goal": skill.k_o_goal,
        "k_p_min": skill.k_p_min,
        "k_o_min": skill.k_o_min,
        "skill_rate_hz": skill_rate_hz,
        "n_components": n_components,
        "demo_rate_hz": demo_rate_hz,
        "demo_record_time_s": demo_time,
        "demo_samples": [len(p) for p in demos.positions],
        "fit_report": skill.fit_report,
        "start_pose_p": demos.positions[0][0].tolist(),
        "start_pose_q": demos.orientations[0][0].tolist(),
        "reaction": "controller spring term of eq. 20 along/about d, K (desired - measured), at the largest deviation",
    }
    return DrillingResults(demos, skill, run, figures, settings)


# ------------------------------------------------------------------------------ report
def drilling_to_json(results: DrillingResults) -> dict[str, Any]:
    """The figures as plain JSON data: the figures at the top level, ``settings``, ``paper``, ``passed``."""
    passed = results.passed()
    return {
        **results.figures,
        "passed": passed,
        "pass": all(passed.values()),
        "paper": PAPER,
        "settings": results.settings,
    }


def format_drilling(results: DrillingResults) -> str:
    """The printed table: the simulation's figures beside the paper's, and the checks."""
    f, s = results.figures, results.settings
    d = np.round(s["drilling_direction"], 3).tolist()
    rows = [
        ("stiffness along d at the load (N/m)", f"{f['K_p_along_at_load']:.0f}", f"{PAPER['k_p_goal']:.0f}"),
        ("stiffness about d at the load (Nm/rad)", f"{f['K_o_about_at_load']:.1f}", f"{PAPER['k_o_goal']:.0f}"),
        (
            "max position deviation along d",
            f"{f['max_pos_dev_m'] * 100:.2f} cm",
            f"{PAPER['max_pos_dev_m'] * 100:.1f} cm",
        ),
        ("reaction force (spring term)", f"{f['reaction_force_n']:.1f} N", f"{PAPER['reaction_force_n']:.0f} N"),
        (
            "max orientation deviation about d",
            f"{f['max_ori_dev_deg']:.2f} deg",
            f"{PAPER['max_ori_dev_deg']:.1f} deg (about z)",
        ),
        ("reaction torque (spring term)", f"{f['reaction_torque_nm']:.2f} Nm", f"{PAPER['reaction_torque_nm']:.1f} Nm"),
    ]
    width = max(len(r[0]) for r in rows)
    lines = [
        f"drill load: {s['force_n']:g} N along d = {d} and {s['torque_nm']:g} Nm about d at the hole "
        f"{np.linalg.norm(np.subtract(s['hole_p'], s['goal_p'])) * 100:.1f} cm below the TCP, "
        f"t = {s['load_start_s']:g}-{s['load_start_s'] + s['load_duration_s']:g} s"
        + ("; skill on its plan during the load" if s["hold_plan"] else "; skill closed loop during the load"),
        f"{'':{width}s}  {'simulation':>12s}  {'paper':>20s}",
        "-" * (width + 36),
    ]
    lines += [f"{a:{width}s}  {b:>12s}  {c:>20s}" for a, b, c in rows]
    lines.append("")
    lines.append(
        f"K^-1 load: {f['predicted_pos_dev_m'] * 100:.2f} cm, {f['predicted_ori_dev_deg']:.2f} deg (measured / "
        "predicted "
        f"{f['pos_dev_ratio']:.3f}, {f['ori_dev_ratio']:.3f}); steady (last 0.5 s of the load): "
        f"{f['pos_dev_steady_m'] * 100:.2f} cm / {f['reaction_force_steady_n']:.1f} N, "
        f"{f['ori_dev_steady_deg']:.2f} deg / {f['reaction_torque_steady_nm']:.2f} Nm"
    )
    lines.append(
        f"tilt across d (the push's moment about the TCP) up to {f['max_tilt_across_deg']:.2f} deg; desired "
        "pose within "
        f"{f['desired_max_off_goal_during_load_m'] * 1e3:.2f} mm of the goal during the load"
    )
    kp, ko = f["K_p_eig_at_load"], f["K_o_eig_at_load"]
    lines.append(
        f"stiffness eigenvalues: K_p {f['K_p_eig_min_over_run']:.0f} .. {f['K_p_eig_max_over_run']:.0f} N/m "
        "over the run, "
        f"{'/'.join(f'{x:.0f}' for x in kp)} at the load; K_o {f['K_o_eig_min_over_run']:.1f} .. "
        f"{f['K_o_eig_max_over_run']:.1f} Nm/rad, {'/'.join(f'{x:.1f}' for x in ko)} at the load"
    )
    reach = "never" if f["reach_time_s"] is None else f"{f['reach_time_s']:.2f} s"
    back = "never" if f["back_within_1mm_s"] is None else f"{f['back_within_1mm_s']:.2f} s after the release"
    lines.append(
        f"at the goal (5 mm, 1 deg) from {reach}; back within 1 mm and 0.2 deg {back}; final error "
        f"{f['final_pos_err_m'] * 1e3:.3f} mm, {f['final_ori_err_deg']:.3f} deg"
    )
    lines.append(
        f"demos: {len(s['demo_samples'])} x {s['demo_samples']} samples at {s['demo_rate_hz']:g} Hz, recorded in "
        f"{s['demo_record_time_s']:.1f} s; skill ({s['n_components']} Gaussians per system) trained in "
        f"{s['fit_report']['train_time_s']:.2f} s; RTF {f['real_time_factor']:.1f}"
    )
    passed = results.passed()
    lines.append("checks: " + ", ".join(f"{k} {'PASS' if v else 'FAIL'}" for k, v in passed.items()))
    return "\n".join(lines)


def save_drilling_plots(results: DrillingResults, out_dir: str | Path) -> list[Path]:
    """Write the Fig. 11-style plots (matplotlib, Agg) to ``out_dir``.

    ``drill_stiffness_load.png``: the commanded stiffness eigenvalues over the run (position and
    orientation), and during the load the deviation along / about the drilling direction with
    the reaction force / torque; ``drill_paths_3d.png``: the demonstrations and the execution.

    Returns
    -------
    list of Path
        The files written.
    """
    plt = pyplot()

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    r, f, s = results.run, results.figures, results.settings
    direction = np.asarray(s["drilling_direction"])
    t = r.t
    t_on, t_off = f["load_start_s"], f["load_end_s"]
    goal_p, goal_q = r.spec.goal_p, r.spec.goal_q
    dev_p = (r.p - goal_p) @ direction
    dev_o = quat_rotation_vector(r.q, np.broadcast_to(goal_q, r.q.shape)) @ direction
    reaction_f = -(np.einsum("nij,nj->ni", r.K_p, r.p_d - r.p) @ direction)
    reaction_t = -(np.einsum("nij,nj->ni", r.K_o, quat_rotation_vector(r.q_d, r.q)) @ direction)
    colors = ("tab:red", "tab:green", "tab:blue")
    written: list[Path] = []

    fig, ax = plt.subplots(2, 2, figsize=(12, 7))
    for i in range(3):
        ax[0, 0].plot(t, r.K_p_eig[:, i], color=colors[i], label=f"lambda {i + 1}")
        ax[0, 1].plot(t, r.K_o_eig[:, i], color=colors[i], label=f"lambda {i + 1}")
    ax[0, 0].set_ylabel("K_p eigenvalues (N/m)")
    ax[0, 1].set_ylabel("K_o eigenvalues (Nm/rad)")
    for a in ax[0]:
        a.axvspan(t_on, t_off, color="orange", alpha=0.2, label="drill load")
        a.set_xlabel("time (s)")
        a.legend(fontsize=7)
    window = (t >= t_on - 0.5) & (t <= t_off + 1.5)
    for a, dev, react, dev_label, react_label, scale in (
        (ax[1, 0], dev_p * 100, reaction_f, "deviation along d (cm)", "reaction force (N)", 1.0),
        (ax[1, 1], np.degrees(dev_o), reaction_t, "deviation about d (deg)", "reaction torque (Nm)", 1.0),
    ):
        a.plot(t[window], dev[window], color="tab:blue", label=dev_label)
        a.set_ylabel(dev_label, color="tab:blue")
        twin = a.twinx()
        twin.plot(t[window], scale * react[window], color="tab:red", ls="--", label=react_label)
        twin.set_ylabel(react_label, color="tab:red")
        a.axvspan(t_on, t_off, color="orange", alpha=0.2)
        a.set_xlabel("time (s)")
    ax[1, 0].set_title(
        f"max {f['max_pos_dev_m'] * 100:.2f} cm, {f['reaction_force_n']:.1f} N (paper: 3.1 cm, 31 N)", fontsize=9
    )
    ax[1, 1].set_title(
        f"max {f['max_ori_dev_deg']:.2f} deg, {f['reaction_torque_nm']:.2f} Nm (paper: 1.8 deg, 4.7 Nm)", fontsize=9
    )
    fig.suptitle(
        f"drilling: stiffness along the motion and the drill load ({s['force_n']:g} N, {s['torque_nm']:g} Nm); "
        f"back within 1 mm {f['back_within_1mm_s']:.2f} s after the release"
        if f["back_within_1mm_s"] is not None
        else "drilling: stiffness along the motion and the drill load"
    )
    fig.tight_layout()
    path = out / "drill_stiffness_load.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    written.append(path)

    fig = plt.figure(figsize=(8, 7))
    ax3 = fig.add_subplot(projection="3d")
    for i, p in enumerate(results.demos.positions):
        ax3.plot(*p.T, color="0.5", lw=1, label="demonstrations" if i == 0 else None)
    ax3.plot(*r.p_d.T, "--", color="tab:blue", lw=1, label="desired")
    ax3.plot(*r.p.T, "-", color="tab:red", lw=1.5, label="executed")
    ax3.scatter(*goal_p, color="k", marker="x", s=50, label="drilling pose")
    hole = np.asarray(s["hole_p"])
    ax3.plot(*np.stack([hole - 0.12 * direction, hole]).T, color="k", lw=2, label="drill axis")
    ax3.set_xlabel("x (m)")
    ax3.set_ylabel("y (m)")
    ax3.set_zlabel("z (m)")
    ax3.legend(fontsize=7)
    ax3.set_title("drilling: from the container to the drilling pose")
    path = out / "drill_paths_3d.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    written.append(path)
    return written
