"""One Franka Panda description for both views: the browser (yourdfpy) and the physics (MuJoCo).

Both are built from the URDF shipped in the ``example-robot-data`` wheel, so link names, joint
names and forward kinematics agree (to ~1e-15 m). Nothing is downloaded at run time.

* :func:`load_visual_urdf` loads the URDF with its ``.dae`` visual meshes for
  ``viser.extras.ViserUrdf``.
* :func:`build_mujoco_model` rewrites the same URDF in memory (collision ``.stl`` meshes, no
  visuals), then adds torque actuators, joint damping and armature, the finger mimic as an
  equality, a TCP site, a floor and, for ``scene="stack"``, the table, rack and bottle of the
  paper's stacking task, for ``scene="drill"`` the table, the container and the held plate of its
  drilling task.
* :func:`scene_objects` gives that scene geometry as plain data so the browser can draw the same
  boxes and cylinders.

Frames: the robot base frame (``panda_link0``) is the MuJoCo world frame. Quaternions are
``(w, x, y, z)``.
"""

from __future__ import annotations

import functools
import importlib.metadata
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import mujoco
import numpy as np
from numpy.typing import NDArray

from sdsrm.manifolds import quat_from_axis_angle

from .defaults import RUNTIME

__all__ = [
    "ARM_JOINT_NAMES",
    "CONTAINER_CENTER",
    "DRILL_DIRECTION",
    "DRILL_GOAL_JOINTS",
    "DRILL_GOAL_P",
    "DRILL_GOAL_Q",
    "DRILL_POINT_OFFSET",
    "DRILL_START_JOINTS",
    "DRILL_START_P",
    "DRILL_START_Q",
    "FINGER_JOINT_NAMES",
    "FINGER_OPENING",
    "HAND_BODY",
    "HOME_Q",
    "JOINT_ARMATURE",
    "JOINT_DAMPING",
    "PLATE_HALF_SIZE",
    "SCENES",
    "STACK_GOAL_JOINTS",
    "STACK_GOAL_P",
    "STACK_MOVED_GOAL_P",
    "STACK_GOAL_Q",
    "STACK_START_JOINTS",
    "STACK_START_P",
    "TCP_SITE",
    "TIMESTEP",
    "TORQUE_LIMITS",
    "SceneObject",
    "build_mujoco_model",
    "drill_axis",
    "load_visual_urdf",
    "panda_urdf_path",
    "scene_objects",
]

if TYPE_CHECKING:
    import yourdfpy

Array = NDArray[np.float64]
Scene = Literal["stack", "drill", "empty"]
SCENES: tuple[str, ...] = ("stack", "drill", "empty")

ARM_JOINT_NAMES: tuple[str, ...] = tuple(f"panda_joint{i}" for i in range(1, 8))
"""The seven arm joints, in kinematic order (also the order of ``qpos[:7]`` and ``ctrl[:7]``)."""

FINGER_JOINT_NAMES: tuple[str, str] = ("panda_finger_joint1", "panda_finger_joint2")

HOME_Q: Array = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
"""Home configuration (rad), shape (7,): Franka's "ready" pose, hand pointing down."""
HOME_Q.setflags(write=False)

TORQUE_LIMITS: Array = np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])
"""Symmetric joint torque limits (Nm), shape (7,), from Franka's datasheet (= URDF ``effort``)."""
TORQUE_LIMITS.setflags(write=False)

# The URDF's damping (0.003) is far below a real Panda's joint friction; these values give a
# hand-guided arm in gravity-compensation mode a plausible "feel" without slowing the controller.
JOINT_DAMPING: Array = np.array([1.0, 1.0, 1.0, 1.0, 0.5, 0.5, 0.5])
"""Viscous joint damping (Nm s/rad), shape (7,)."""
JOINT_DAMPING.setflags(write=False)

# Armature (reflected rotor inertia) keeps the light wrist stable under explicit stiffness at 1 ms.
JOINT_ARMATURE: Array = np.array([0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1])
"""Joint armature (kg m^2), shape (7,)."""
JOINT_ARMATURE.setflags(write=False)

TCP_SITE = "panda_hand_tcp"
"""Name of the MuJoCo site at the URDF frame ``panda_hand_tcp`` (the controlled point)."""
HAND_BODY = "panda_hand"
TIMESTEP = RUNTIME.physics_dt_s
"""Physics time step (s)."""

STACK_GOAL_P: Array = np.array([0.474, 0.185, 0.155])
"""The paper's stacking goal position (m) in the robot base frame, shape (3,)."""
STACK_GOAL_P.setflags(write=False)
STACK_GOAL_Q: Array = np.array([-0.520, 0.542, 0.442, 0.491]) / np.linalg.norm([-0.520, 0.542, 0.442, 0.491])
"""The paper's stacking goal orientation ``(w, x, y, z)``, normalised, shape (4,)."""
STACK_GOAL_Q.setflags(write=False)
STACK_MOVED_GOAL_P: Array = np.array([0.385, 0.143, 0.172])
"""The paper's moved rack (goal switching, position only), shape (3,)."""
STACK_MOVED_GOAL_P.setflags(write=False)

# From home, the short way to the goal orientation (hand horizontal) drives joint 2 into its limit;
# these configurations (damped least-squares IK on this model, rounded) put the elbow where the
# stacking demonstrations can start and end comfortably.
STACK_GOAL_JOINTS: Array = np.array([-0.0434, 0.5089, -0.0139, -2.2970, 1.5965, 1.5490, -1.8904])
"""Arm configuration (rad), shape (7,), with the TCP at the stacking goal (within 1e-3 m / rad)."""
STACK_GOAL_JOINTS.setflags(write=False)
STACK_START_P: Array = STACK_GOAL_P + np.array([-0.05, -0.20, 0.15])
"""A start position (m) for stacking demonstrations: back from the rack and above it, shape (3,)."""
STACK_START_P.setflags(write=False)
STACK_START_JOINTS: Array = np.array([-0.2990, 0.1556, -0.2612, -2.3516, 1.2040, 1.2405, -1.6528])
"""Arm configuration (rad), shape (7,), with the TCP at :data:`STACK_START_P`, goal orientation."""
STACK_START_JOINTS.setflags(write=False)

# The drilling task: a wooden plate is taken from a container on the table and held up for a
# co-worker who drills it horizontally. At the drilling pose the hand points down and its finger
# axis (the plate normal) is the base x axis; the co-worker stands in front of the robot.
DRILL_GOAL_P: Array = np.array([0.55, 0.05, 0.40])
"""TCP position (m) of the drilling pose, shape (3,)."""
DRILL_GOAL_P.setflags(write=False)
DRILL_GOAL_Q: Array = np.array([0.0, np.sqrt(0.5), np.sqrt(0.5), 0.0])
"""TCP orientation ``(w, x, y, z)`` of the drilling pose, shape (4,): hand z down, hand y along +x."""
DRILL_GOAL_Q.setflags(write=False)
DRILL_DIRECTION: Array = np.array([-1.0, 0.0, 0.0])
"""Direction (base frame) in which the drill advances at the drilling pose: along the plate normal."""
DRILL_DIRECTION.setflags(write=False)
CONTAINER_CENTER: Array = np.array([0.40, -0.38, 0.0])
"""Centre of the container's floor on the table (m), shape (3,)."""
CONTAINER_CENTER.setflags(write=False)
PLATE_HALF_SIZE = (0.08, 0.006, 0.06)
"""Half extents (m) of the wooden plate in the TCP frame: width (hand x), thickness, height."""
_PLATE_GRIP_DEPTH = 0.015  # the fingers hold the plate this far below its top edge
DRILL_POINT_OFFSET: Array = np.array([0.0, 0.0, PLATE_HALF_SIZE[2] - _PLATE_GRIP_DEPTH])
"""The hole (the plate's centre) in the TCP frame (m), shape (3,): below the fingers."""
DRILL_POINT_OFFSET.setflags(write=False)
_CONTAINER_FLOOR = 0.01  # thickness of the container's bottom (m)
DRILL_START_P: Array = CONTAINER_CENTER + np.array(
    [0.0, 0.0, _CONTAINER_FLOOR + 2 * PLATE_HALF_SIZE[2] - _PLATE_GRIP_DEPTH]
)
"""TCP position (m) grasping the plate standing in the middle of the container, shape (3,)."""
DRILL_START_P.setflags(write=False)
DRILL_START_Q: Array = np.array([0.0, 1.0, 0.0, 0.0])
"""TCP orientation at the grasp, shape (4,): hand down, plate normal along the base y axis."""
DRILL_START_Q.setflags(write=False)
# Damped least-squares IK on this model, rounded (as the stacking configurations).
DRILL_START_JOINTS: Array = np.array([-0.5962, 0.3515, -0.1591, -2.2165, 0.0997, 2.5616, -0.0438])
"""Arm configuration (rad), shape (7,), with the TCP at :data:`DRILL_START_P`, :data:`DRILL_START_Q`."""
DRILL_START_JOINTS.setflags(write=False)
DRILL_GOAL_JOINTS: Array = np.array([0.0813, -0.0280, 0.0092, -1.9144, 0.0003, 1.8864, -0.6949])
"""Arm configuration (rad), shape (7,), with the TCP at the drilling pose."""
DRILL_GOAL_JOINTS.setflags(write=False)

BOTTLE_RADIUS = 0.033
BOTTLE_HALF_HEIGHT = 0.10
FINGER_OPENING = BOTTLE_RADIUS
"""Default finger joint position (m): each finger touches the held bottle."""

TABLE_HEIGHT = 0.75
TABLE_HALF_SIZE = (0.6, 0.6, 0.02)
TABLE_CENTER_XY = (0.3, 0.0)

_PACKAGE_PREFIX = "package://example-robot-data/"


@dataclass(frozen=True)
class SceneObject:
    """A simple shape of the scene, as both MuJoCo and the browser draw it.

    Attributes
    ----------
    name : str
        Unique name (also the MuJoCo geom name).
    kind : {"box", "cylinder", "plane"}
        Shape. The cylinder's axis is its local z axis.
    size : tuple of float
        ``box``: half extents ``(hx, hy, hz)``; ``cylinder``: ``(radius, half_height)``;
        ``plane``: ``(half_x, half_y)`` of the drawn area (infinite in MuJoCo).
    pos : array, shape (3,)
        Position (m) in the ``parent`` frame.
    quat : array, shape (4,)
        Orientation ``(w, x, y, z)`` in the ``parent`` frame.
    rgba : tuple of float
        Colour, 4 values in [0, 1].
    parent : str
        ``"world"`` (the robot base frame) or a URDF link name the object is rigidly attached to
        (the bottle is held by the hand: ``"panda_hand_tcp"``).
    collides : bool
        Whether the robot collides with it in MuJoCo. The rack and bottle are markers only, so
        demonstrations and reproductions never get stuck on the simplified shapes.
    """

    name: str
    kind: Literal["box", "cylinder", "plane"]
    size: tuple[float, ...]
    pos: Array
    quat: Array
    rgba: tuple[float, float, float, float]
    parent: str = "world"
    collides: bool = False

    def world_pose(
        self,
        parent_p: NDArray[np.floating] | None = None,
        parent_q: NDArray[np.floating] | None = None,
    ) -> tuple[Array, Array]:
        """Pose in the base frame, given the parent frame's pose (e.g. ``sim.ee_pose()``).

        Parameters
        ----------
        parent_p : array, shape (3,), optional
            Position of the ``parent`` frame; ignored (may be None) when ``parent == "world"``.
        parent_q : array, shape (4,), optional
            Orientation ``(w, x, y, z)`` of the ``parent`` frame.

        Returns
        -------
        pos : array, shape (3,)
        quat : array, shape (4,)
        """
        if self.parent == "world":
            return self.pos.copy(), self.quat.copy()
        if parent_p is None or parent_q is None:
            raise ValueError(f"{self.name!r} is attached to {self.parent!r}: pass that frame's pose")
        from sdsrm.manifolds import quat_multiply, quat_to_matrix

        p = _check_vector(parent_p, 3, "parent_p")
        q = _check_quat(parent_q, "parent_q")
        return p + quat_to_matrix(q) @ self.pos, quat_multiply(q, self.quat)

    @property
    def full_size(self) -> tuple[float, ...]:
        """Full extents: box ``(lx, ly, lz)``, cylinder ``(diameter, height)``, plane ``(lx, ly)``."""
        return tuple(2.0 * s for s in self.size)


def panda_urdf_path() -> Path:
    """Path of the Panda URDF inside the installed ``example-robot-data`` wheel.

    Raises
    ------
    FileNotFoundError
        If the package is missing or does not contain the URDF.
    """
    return _data_root() / "robots/panda_description/urdf/panda.urdf"


@functools.cache
def _data_root() -> Path:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as err:
        raise FileNotFoundError(
            "package 'example-robot-data' is not installed (pip install example-robot-data)"
        ) from err
    root = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data")))
    urdf = root / "robots/panda_description/urdf/panda.urdf"
    if not urdf.is_file():
        raise FileNotFoundError(f"Panda URDF not found at {urdf}")
    return root


def _resolve_package(fname: str) -> str:
    """Map ``package://example-robot-data/...`` (or a plain path) to an absolute file path."""
    if fname.startswith(_PACKAGE_PREFIX):
        return str(_data_root() / fname[len(_PACKAGE_PREFIX) :])
    if fname.startswith("package://"):
        raise FileNotFoundError(f"cannot resolve {fname!r}: only {_PACKAGE_PREFIX} is known")
    return fname


@functools.cache
def load_visual_urdf() -> yourdfpy.URDF:  # import kept lazy: MuJoCo-only users skip trimesh
    """The Panda URDF with its ``.dae`` visual meshes, for ``viser.extras.ViserUrdf`` (cached).

    Returns
    -------
    yourdfpy.URDF
        Loaded with visual meshes and without collision meshes; the same object is returned on
        every call, so do not mutate its configuration from several threads.
    """
    import yourdfpy

    return yourdfpy.URDF.load(
        str(panda_urdf_path()),
        filename_handler=lambda fname: _resolve_package(fname),
        load_meshes=True,
        build_scene_graph=True,
        load_collision_meshes=False,
        build_collision_scene_graph=False,
    )


def scene_objects(
    scene: Scene = "stack",
    goal_p: NDArray[np.floating] | None = None,
    goal_q: NDArray[np.floating] | None = None,
) -> list[SceneObject]:
    """Geometry of a scene in the robot base frame, shared by MuJoCo and the browser.

    Parameters
    ----------
    scene : {"stack", "drill", "empty"}
        ``"empty"``: the floor only (at z = 0, under the robot). ``"stack"`` and ``"drill"``: the
        robot stands on a table (its top at z = 0, the floor at z = -0.75 m). ``"stack"``: a rack
        on the table holds the bottle, which stands upright in the hand when the TCP is at
        ``goal_p, goal_q``. ``"drill"``: a container on the table (at
        :data:`CONTAINER_CENTER`) in which the wooden plate stands at the start, the plate held
        by its top edge between the fingers, and the drill bit on the drill axis in front of
        the plate's centre when the TCP is at the drilling pose ``goal_p, goal_q``.
    goal_p : array, shape (3,), optional
        TCP position (m) of placing the bottle in the rack (default :data:`STACK_GOAL_P`) or of
        the drilling pose (default :data:`DRILL_GOAL_P`).
    goal_q : array, shape (4,), optional
        TCP orientation ``(w, x, y, z)`` there; default :data:`STACK_GOAL_Q` or
        :data:`DRILL_GOAL_Q`. For the rack, only its approach direction (hand z axis) projected
        onto the table turns the rack.

    Returns
    -------
    list of SceneObject
        The floor first; for ``"stack"`` and ``"drill"`` also the table (top and legs); then
        for ``"stack"`` the rack (base, back wall, two side posts) and the bottle, for
        ``"drill"`` the container (bottom and four walls), the plate and the drill bit. The
        bottle and the plate have the parent ``"panda_hand_tcp"``.
    """
    if scene not in SCENES:
        raise ValueError(f"unknown scene {scene!r}; available: {', '.join(map(repr, SCENES))}")
    identity = np.array([1.0, 0.0, 0.0, 0.0])
    floor_rgba = (0.85, 0.85, 0.85, 1.0)
    if scene == "empty":
        return [SceneObject("floor", "plane", (2.0, 2.0), np.zeros(3), identity, floor_rgba, collides=True)]
    objects = _table_objects()
    if scene == "drill":
        gp = DRILL_GOAL_P if goal_p is None else _check_vector(goal_p, 3, "goal_p")
        gq = DRILL_GOAL_Q if goal_q is None else _check_quat(goal_q, "goal_q")
        return objects + _drill_objects(gp, gq)
    return objects + _stack_objects(
        STACK_GOAL_P if goal_p is None else _check_vector(goal_p, 3, "goal_p"),
        STACK_GOAL_Q if goal_q is None else _check_quat(goal_q, "goal_q"),
    )


def _table_objects() -> list[SceneObject]:
    """The floor, the table top (z = 0 at its top) and the four legs."""
    identity = np.array([1.0, 0.0, 0.0, 0.0])
    floor_rgba = (0.85, 0.85, 0.85, 1.0)
    objects = [
        SceneObject(
            "floor", "plane", (2.0, 2.0), np.array([0.0, 0.0, -TABLE_HEIGHT]), identity, floor_rgba, collides=True
        ),
        SceneObject(
            "table_top",
            "box",
            TABLE_HALF_SIZE,
            np.array([TABLE_CENTER_XY[0], TABLE_CENTER_XY[1], -TABLE_HALF_SIZE[2]]),
            identity,
            (0.55, 0.57, 0.60, 1.0),
            collides=True,
        ),
    ]
    leg_h = (TABLE_HEIGHT - 2 * TABLE_HALF_SIZE[2]) / 2
    for i, (sx, sy) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)]):
        objects.append(
            SceneObject(
                f"table_leg{i}",
                "box",
                (0.025, 0.025, leg_h),
                np.array(
                    [
                        TABLE_CENTER_XY[0] + sx * (TABLE_HALF_SIZE[0] - 0.05),
                        TABLE_CENTER_XY[1] + sy * (TABLE_HALF_SIZE[1] - 0.05),
                        -2 * TABLE_HALF_SIZE[2] - leg_h,
                    ]
                ),
                identity,
                (0.35, 0.35, 0.38, 1.0),
            )
        )
    return objects


def _stack_objects(gp: Array, gq: Array) -> list[SceneObject]:
    """The rack for placing at ``gp, gq`` and the held bottle."""
    w, x, y, z = gq
    # Hand z axis (the approach direction) in the base frame: third column of R(q).
    approach = np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 0.0])
    if np.linalg.norm(approach) < 1e-6:  # pointing straight down/up: keep the default heading
        approach = np.array([0.0, 1.0, 0.0])
    approach /= np.linalg.norm(approach)
    yaw = np.arctan2(approach[1], approach[0]) - np.pi / 2  # rack local +y = approach direction
    rack_q = quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), yaw)
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    bottle_bottom = gp[2] - BOTTLE_HALF_HEIGHT
    base_h = float(max(bottle_bottom, 0.01)) / 2  # the rack's shelf carries the bottle at the goal
    wall_h = 0.14
    wood = (0.62, 0.45, 0.30, 1.0)

    def rack_part(name: str, local: tuple[float, float, float], half: tuple[float, float, float]) -> SceneObject:
        pos = np.array([gp[0], gp[1], 0.0]) + rot @ np.asarray(local)
        return SceneObject(name, "box", half, pos, rack_q, wood)

    gap = BOTTLE_RADIUS + 0.012  # clearance between the bottle and the rack
    return [
        rack_part("rack_base", (0.0, 0.0, base_h), (0.08, 0.07, base_h)),
        rack_part("rack_back", (0.0, gap + 0.006, 2 * base_h + wall_h / 2), (0.08, 0.006, wall_h / 2)),
        rack_part("rack_post_left", (-0.074, 0.0, 2 * base_h + wall_h / 2), (0.006, 0.05, wall_h / 2)),
        rack_part("rack_post_right", (0.074, 0.0, 2 * base_h + wall_h / 2), (0.006, 0.05, wall_h / 2)),
        # Held upright between the fingers: its axis is the hand x axis (up at the goal).
        SceneObject(
            "bottle",
            "cylinder",
            (BOTTLE_RADIUS, BOTTLE_HALF_HEIGHT),
            np.zeros(3),
            quat_from_axis_angle(np.array([0.0, 1.0, 0.0]), np.pi / 2),
            (0.20, 0.55, 0.30, 0.9),
            parent=TCP_SITE,
        ),
    ]


def drill_axis(goal_p: Array, goal_q: Array) -> tuple[Array, Array]:
    """The hole and the drilling direction when the TCP is at ``goal_p, goal_q``.

    Parameters
    ----------
    goal_p : array, shape (3,)
        TCP position (m).
    goal_q : array, shape (4,)
        TCP orientation ``(w, x, y, z)``.

    Returns
    -------
    point : array, shape (3,)
        The hole, the plate's centre (:data:`DRILL_POINT_OFFSET` in the TCP frame), base frame.
    direction : array, shape (3,)
        Unit vector in which the drill advances: against the plate normal (the hand y axis), so
        that the co-worker drills from the side the normal faces. :data:`DRILL_DIRECTION` at
        :data:`DRILL_GOAL_Q`.
    """
    from sdsrm.manifolds import quat_to_matrix

    rot = quat_to_matrix(_check_quat(goal_q, "goal_q"))
    return _check_vector(goal_p, 3, "goal_p") + rot @ DRILL_POINT_OFFSET, -rot[:, 1]


def _drill_objects(gp: Array, gq: Array) -> list[SceneObject]:
    """The container, the held plate and the drill in front of the plate at the drilling pose."""
    from sdsrm.manifolds import quat_from_matrix

    identity = np.array([1.0, 0.0, 0.0, 0.0])
    blue = (0.20, 0.35, 0.75, 1.0)
    inner = (0.15, 0.035)  # half inner length (along x) and width of the container
    wall, wall_h = 0.006, 0.08
    c = CONTAINER_CENTER

    def part(name: str, offset: tuple[float, float, float], half: tuple[float, float, float]) -> SceneObject:
        return SceneObject(name, "box", half, c + np.asarray(offset), identity, blue)

    objects = [
        part(
            "container_bottom",
            (0.0, 0.0, _CONTAINER_FLOOR / 2),
            (inner[0] + wall, inner[1] + wall, _CONTAINER_FLOOR / 2),
        ),
        part("container_wall_front", (0.0, inner[1] + wall / 2, wall_h / 2), (inner[0] + wall, wall / 2, wall_h / 2)),
        part("container_wall_back", (0.0, -inner[1] - wall / 2, wall_h / 2), (inner[0] + wall, wall / 2, wall_h / 2)),
        part("container_wall_left", (-inner[0] - wall / 2, 0.0, wall_h / 2), (wall / 2, inner[1], wall_h / 2)),
        part("container_wall_right", (inner[0] + wall / 2, 0.0, wall_h / 2), (wall / 2, inner[1], wall_h / 2)),
        SceneObject(
            "plate",
            "box",
            PLATE_HALF_SIZE,
            DRILL_POINT_OFFSET.copy(),
            identity,
            (0.80, 0.62, 0.40, 1.0),
            parent=TCP_SITE,
        ),
    ]
    hole, direction = drill_axis(gp, gq)
    # A frame whose z axis is the drill axis (cylinders and the drill body are drawn along local z).
    helper = np.array([0.0, 0.0, 1.0]) if abs(direction[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x_axis = np.cross(helper, direction)
    x_axis /= np.linalg.norm(x_axis)
    axis_q = quat_from_matrix(np.column_stack([x_axis, np.cross(direction, x_axis), direction]))
    bit_half, body_half = 0.04, 0.07
    face = hole - PLATE_HALF_SIZE[1] * direction  # the face the drill touches
    grey, dark = (0.55, 0.55, 0.58, 1.0), (0.15, 0.15, 0.17, 1.0)
    objects += [
        SceneObject("drill_bit", "cylinder", (0.004, bit_half), face - bit_half * direction, axis_q, grey),
        SceneObject(
            "drill_body", "box", (0.03, 0.03, body_half), face - (2 * bit_half + body_half) * direction, axis_q, dark
        ),
    ]
    return objects


def _check_vector(v: NDArray[np.floating], n: int, name: str) -> Array:
    a = np.asarray(v, dtype=float)
    if a.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {a}")
    return a


def _check_quat(q: NDArray[np.floating], name: str) -> Array:
    a = _check_vector(q, 4, name)
    n = np.linalg.norm(a)
    if abs(n - 1.0) > RUNTIME.unit_norm_tolerance:
        raise ValueError(f"{name} must be a unit quaternion (w, x, y, z), got norm {n:.6g}")
    return a / n


def _mujoco_urdf_string() -> str:
    """The Panda URDF rewritten for MuJoCo: no visuals, absolute ``.stl`` paths, compiler tag."""
    tree = ET.parse(panda_urdf_path())
    robot = tree.getroot()
    for link in robot.iter("link"):
        for visual in link.findall("visual"):
            link.remove(visual)
    for mesh in robot.iter("mesh"):
        mesh.set("filename", _resolve_package(mesh.get("filename", "")))
    mj = ET.SubElement(robot, "mujoco")
    # fusestatic="false" keeps panda_hand_tcp (a massless welded link) as a body for the site.
    ET.SubElement(
        mj,
        "compiler",
        {"strippath": "false", "fusestatic": "false", "balanceinertia": "true", "discardvisual": "false"},
    )
    return ET.tostring(robot, encoding="unicode")


def _add_geom(parent: mujoco.MjsBody, obj: SceneObject) -> None:
    g = parent.add_geom()
    g.name = obj.name
    g.type = {
        "box": mujoco.mjtGeom.mjGEOM_BOX,
        "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
        "plane": mujoco.mjtGeom.mjGEOM_PLANE,
    }[obj.kind]
    size = list(obj.size) + [0.0] * (3 - len(obj.size))
    if obj.kind == "plane":
        size[2] = 0.05  # grid spacing for MuJoCo's own renderer
    g.size = size
    g.pos = obj.pos
    g.quat = obj.quat
    g.rgba = obj.rgba
    g.mass = 0.0  # markers only; the robot's inertias come from the URDF
    # Robot geoms have contype 1 / conaffinity 0, so only "collides" scene geoms touch the robot.
    g.contype = 0
    g.conaffinity = 1 if obj.collides else 0


def build_mujoco_model(scene: Scene = "stack") -> mujoco.MjModel:
    """Compile the Panda and a scene for MuJoCo from the same URDF as :func:`load_visual_urdf`.

    Parameters
    ----------
    scene : {"stack", "drill", "empty"}
        See :func:`scene_objects`.

    Returns
    -------
    mujoco.MjModel
        ``nq = nv = 9`` (7 arm joints, then the two fingers), ``nu = 8``: torque motors
        ``panda_joint1..7`` with ctrlrange ``±TORQUE_LIMITS`` and a position servo
        ``panda_finger`` on finger 1 (finger 2 follows by an equality). Site
        :data:`TCP_SITE`; implicitfast integrator; ``timestep = 1 ms``. The robot does not
        collide with itself, only with the floor and the table.
    """
    if scene not in SCENES:
        raise ValueError(f"unknown scene {scene!r}; available: {', '.join(map(repr, SCENES))}")
    spec = mujoco.MjSpec.from_string(_mujoco_urdf_string())
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST

    # Robot geoms: collide with the environment only (self-collision of the convex hulls of
    # neighbouring-but-not-adjacent links would only produce spurious contacts).
    for geom in spec.geoms:
        geom.contype = 1
        geom.conaffinity = 0

    for name, damping, armature, limit in zip(ARM_JOINT_NAMES, JOINT_DAMPING, JOINT_ARMATURE, TORQUE_LIMITS):
        joint = spec.joint(name)
        joint.damping = [float(damping), 0.0, 0.0]  # MjSpec 4.x: a 3-vector
        joint.armature = float(armature)
        act = spec.add_actuator()
        act.name = name
        act.target = name
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_motor()
        act.ctrllimited = True
        act.ctrlrange = [-float(limit), float(limit)]

    for name in FINGER_JOINT_NAMES:
        joint = spec.joint(name)
        joint.damping = [5.0, 0.0, 0.0]
        joint.armature = 0.01
    # MuJoCo's URDF parser turns <mimic> into a joint equality (MuJoCo >= 3.x); add it if not.
    mimic = [e for e in spec.equalities if e.type == mujoco.mjtEq.mjEQ_JOINT and e.name1 == FINGER_JOINT_NAMES[1]]
    eq = mimic[0] if mimic else spec.add_equality()
    eq.name = "finger_mimic"
    eq.type = mujoco.mjtEq.mjEQ_JOINT
    eq.name1 = FINGER_JOINT_NAMES[1]
    eq.name2 = FINGER_JOINT_NAMES[0]
    eq.data[:5] = [0.0, 1.0, 0.0, 0.0, 0.0]  # q2 = 0 + 1 * q1 (the URDF mimic, multiplier 1)
    finger = spec.add_actuator()
    finger.name = "panda_finger"
    finger.target = FINGER_JOINT_NAMES[0]
    finger.trntype = mujoco.mjtTrn.mjTRN_JOINT
    finger.set_to_position(kp=200.0)
    finger.ctrllimited = True
    finger.ctrlrange = [0.0, 0.04]
    finger.forcelimited = True
    finger.forcerange = [-70.0, 70.0]

    tcp_body = spec.body(TCP_SITE)
    site = tcp_body.add_site()
    site.name = TCP_SITE
    site.size = [0.005, 0.005, 0.005]

    world = spec.worldbody
    for obj in scene_objects(scene):
        _add_geom(world if obj.parent == "world" else spec.body(obj.parent), obj)

    home = spec.add_key()
    home.name = "home"
    home.qpos = list(HOME_Q) + [FINGER_OPENING, FINGER_OPENING]
    home.ctrl = [0.0] * 7 + [FINGER_OPENING]
    return spec.compile()
