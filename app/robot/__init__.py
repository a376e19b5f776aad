"""Simulated Franka Panda: one URDF for the browser and MuJoCo, Cartesian impedance control.

Frames and units: the robot base frame (``panda_link0``) is MuJoCo's world frame; metres,
radians, newtons, seconds; quaternions ``(w, x, y, z)``. The controlled point is the URDF frame
``panda_hand_tcp`` (between the fingertips).

Model (:mod:`app.robot.panda`)
----------------------------
``panda_urdf_path() -> Path``
    The URDF in the installed ``example-robot-data`` wheel (nothing is downloaded).
``load_visual_urdf() -> yourdfpy.URDF``
    With ``.dae`` visual meshes, for ``viser.extras.ViserUrdf(server, load_visual_urdf(), ...)``
    (cached; ~1 s the first time).
``build_mujoco_model(scene="stack") -> mujoco.MjModel`` (scenes ``"stack"``, ``"drill"``, ``"empty"``)
    Same URDF with collision meshes; 7 torque motors (±87 Nm joints 1-4, ±12 Nm 5-7), a finger
    position servo, finger mimic equality, site ``panda_hand_tcp``, implicitfast, dt = 1 ms.
    ``nq = nv = 9``: arm joints first, then the two fingers.
``scene_objects(scene="stack", goal_p=None, goal_q=None) -> list[SceneObject]``
    The floor, table, rack and bottle as boxes/cylinders/plane (``name, kind, size`` (half
    sizes), ``pos, quat`` in the ``parent`` frame, ``rgba, parent, collides``), to draw the same
    scene in the browser: a ``SceneObject`` with ``parent == "panda_hand_tcp"`` (the held bottle)
    moves with that URDF frame: ``obj.world_pose(*sim.ee_pose()) -> (pos, quat)`` gives its pose
    in the base frame. Pass another goal to move the rack (drawing only).
Constants: ``HOME_Q`` (7,), ``ARM_JOINT_NAMES``, ``FINGER_JOINT_NAMES``, ``TORQUE_LIMITS`` (7,),
``TCP_SITE``, ``TIMESTEP``, ``STACK_GOAL_P`` (3,), ``STACK_GOAL_Q`` (4,), and joint
configurations for the stacking task ``STACK_START_JOINTS`` (7,) (TCP at ``STACK_START_P``,
goal orientation) and ``STACK_GOAL_JOINTS`` (7,) (TCP at the goal). From ``HOME_Q`` the short
way to the goal orientation runs joint 2 into its limit: start stacking demos from
``STACK_START_JOINTS``.
Scene ``"drill"`` (the paper's drilling task): the table, a container (``CONTAINER_CENTER``) the
plate starts in, the plate held by its top edge (parent ``panda_hand_tcp``) and the drill at the
drilling pose ``DRILL_GOAL_P`` (3,), ``DRILL_GOAL_Q`` (4,) (hand down, plate normal along x);
``drill_axis(goal_p, goal_q) -> (hole (3,), direction (3,))`` (``DRILL_DIRECTION`` = -x at the
default pose); ``DRILL_START_P``, ``DRILL_START_Q``, ``DRILL_START_JOINTS`` (7,) (the grasp in the
container), ``DRILL_GOAL_JOINTS`` (7,).

Controller (:mod:`app.robot.controller`)
--------------------------------------
``CartesianImpedanceController(model, *, site="panda_hand_tcp", damping_ratio=1.0,
null_stiffness=10.0, null_damping=None, q_null=HOME_Q, min_inverse_inertia=1e-6)``
    ``.set_target(p_d, q_d, v_d=None, w_d=None, K_p=None, K_o=None)`` (None keeps the stiffness;
    validated before anything changes), ``.set_stiffness(K_p, K_o)``,
    ``.set_null_posture(q_null)``, ``.compute(data) -> tau (7,)`` (also writes ``data.ctrl``);
    last values in ``.tau``, ``.error`` (6,) ``[p_d - p, e_o]``, ``.damping`` (6, 6).
    The orientation error is the full-angle rotation vector ``2 log(q_d * conj(q))`` (short way),
    so ``K_o`` is in Nm per radian of rotation. Damping by double diagonalisation.
``orientation_error(q_d, q) -> (3,)``, ``check_stiffness(k, name) -> (3, 3)``.

Simulation (:mod:`app.robot.simulation`), no viser
------------------------------------------------
``sim = PandaSim(scene="stack", **controller_options)``
    ``sim.reset(q=HOME_Q, gripper=0.033, q_null=None)``: at rest at ``q``, holding that pose,
    default stiffness, null-space posture ``q_null`` (default ``q``).
    ``sim.step(n=1)``: ``n`` physics steps of 1 ms, controller before each (≈ 20x real time;
    ≈ 10x with a new target and an ``ee_pose()`` every 1 ms).
    ``sim.ee_pose() -> (p (3,), q (4,))``, ``sim.ee_velocity() -> (v (3,), w (3,))``.
    ``sim.set_target(p_d, q_d, v_d=None, w_d=None, K_p=1000.0, K_o=150.0)``: stiffness a float
    or an SPD (3, 3) matrix, may change every call (variable impedance); raises ValueError.
    ``sim.set_compliant_target(p, q, K_p=500.0, K_o=40.0)`` (alias ``sim.follow_handle``):
    hand-guiding mode for kinesthetic recording; call it on each gizmo drag update.
    ``sim.apply_push(force (3,), duration_s, torque=None)``: external force at the TCP (and a
    torque on the hand) via ``xfrc_applied``.
    ``sim.set_gripper(opening)``: finger servo target (m per finger, 0 .. 0.04).
    ``sim.qpos`` (7,), ``sim.qvel`` (7,), ``sim.tau`` (7,), ``sim.time``, ``sim.dt``, ``sim.pushing``,
    ``sim.model``, ``sim.data``, ``sim.controller``.
    ``sim.joint_cfg() -> dict[str, float]`` keyed by URDF joint names (8 actuated joints):
    ``ViserUrdf.update_cfg(sim.joint_positions())`` (array, (8,)) or pass the dict.
    ``sim.lock``: an RLock held by every method (GUI callbacks run in other threads).

Experiments (``sdsrm-sim``)
---------------------------
:mod:`app.robot.kinesthetic` records demonstrations the way a person would give them (a designed
reference executed by the simulated robot: ``record_demos(sim, ..., start=, design=)``,
``human_reference``, ``min_jerk``); :mod:`app.robot.runner` is the one skill runner
(``execute(sim, skill, RunSpec(...), start_joints, duration_s) -> RunResult``, loads included);
:mod:`app.experiments.experiment` (``sdsrm-sim stack``), :mod:`app.experiments.drilling` (``sdsrm-sim drill``) and
:mod:`app.experiments.far_starts` (``sdsrm-sim far-starts``) are the paper's experiments and one of ours.

Benchmark: ``python -m app.robot.bench`` (or ``sdsrm-sim bench``) prints the median real-time
factor per wall-clock and per CPU second; ``sdsrm-sim info`` prints a model summary.

Example
-------
>>> from app.robot import PandaSim
>>> sim = PandaSim()
>>> p, q = sim.ee_pose()
>>> sim.set_target(p + [0.0, 0.1, 0.0], q, K_p=[[800, 0, 0], [0, 800, 0], [0, 0, 2000]])
>>> sim.step(1000)
"""

from .controller import CartesianImpedanceController, check_stiffness, orientation_error
from .panda import (
    ARM_JOINT_NAMES,
    CONTAINER_CENTER,
    DRILL_DIRECTION,
    DRILL_GOAL_JOINTS,
    DRILL_GOAL_P,
    DRILL_GOAL_Q,
    DRILL_START_JOINTS,
    DRILL_START_P,
    DRILL_START_Q,
    FINGER_JOINT_NAMES,
    HOME_Q,
    STACK_GOAL_JOINTS,
    STACK_GOAL_P,
    STACK_GOAL_Q,
    STACK_MOVED_GOAL_P,
    STACK_START_JOINTS,
    STACK_START_P,
    TCP_SITE,
    TIMESTEP,
    TORQUE_LIMITS,
    SceneObject,
    build_mujoco_model,
    drill_axis,
    load_visual_urdf,
    panda_urdf_path,
    scene_objects,
)
from .simulation import COMPLIANT_K_O, COMPLIANT_K_P, DEFAULT_K_O, DEFAULT_K_P, PandaSim

__all__ = [
    "ARM_JOINT_NAMES",
    "COMPLIANT_K_O",
    "COMPLIANT_K_P",
    "CONTAINER_CENTER",
    "DEFAULT_K_O",
    "DEFAULT_K_P",
    "DRILL_DIRECTION",
    "DRILL_GOAL_JOINTS",
    "DRILL_GOAL_P",
    "DRILL_GOAL_Q",
    "DRILL_START_JOINTS",
    "DRILL_START_P",
    "DRILL_START_Q",
    "FINGER_JOINT_NAMES",
    "HOME_Q",
    "STACK_GOAL_JOINTS",
    "STACK_GOAL_P",
    "STACK_GOAL_Q",
    "STACK_MOVED_GOAL_P",
    "STACK_START_JOINTS",
    "STACK_START_P",
    "TCP_SITE",
    "TIMESTEP",
    "TORQUE_LIMITS",
    "CartesianImpedanceController",
    "PandaSim",
    "SceneObject",
    "build_mujoco_model",
    "check_stiffness",
    "drill_axis",
    "load_visual_urdf",
    "orientation_error",
    "panda_urdf_path",
    "scene_objects",
]
