"""The 3-D scene: the Panda following the simulation, the stacking scene, demos, paths, ellipsoids.

:class:`SceneView` owns its Viser handles. Its methods are called from the simulation loop
(:meth:`update_robot`, every frame) and from the UI's slower refresh (:meth:`draw_demos`,
:meth:`draw_path`, :meth:`draw_ellipsoids`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import trimesh
import viser

from app.teaching.storage import Demo
from app.teaching.ui.meshes import DISPLAY_CELL_M, merge_by_material, simplify_mesh
from sdsrm.manifolds import quat_from_matrix, quat_multiply, quat_to_matrix

#: The scene's up direction: the robot base's z (the cameras and the framing use it too).
UP = np.array([0.0, 0.0, 1.0])

#: Demo colours (RGB), cycled.
PALETTE = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (23, 190, 207),
]

_SPHERE = trimesh.creation.icosphere(subdivisions=2)

#: Semi-axis (m) of a stiffness ellipsoid for the goal stiffness: small enough never to hide the
#: arm, the same at the hand and along the path (the legend in the GUI says so).
ELLIPSOID_RADIUS = 0.03
#: The goal's colour (RGB): the ball and the label at the goal, and the Drag hint in the GUI.
GOAL_COLOR = (255, 200, 0)


def ellipsoid_transforms(
    K: np.ndarray, *, radius: float = 0.035, k_ref: float = 1000.0, min_radius: float = 0.004
) -> tuple[np.ndarray, np.ndarray]:
    """Orientation and semi-axes of stiffness ellipsoids.

    Parameters
    ----------
    K : array, shape (..., 3, 3)
        SPD stiffness matrices.
    radius : float
        Semi-axis (m) drawn for a stiffness of ``k_ref``.

    Returns
    -------
    wxyz : array, shape (..., 4)
    scales : array, shape (..., 3)
        Semi-axes proportional to the eigenvalues (a stiffer direction is a longer axis).
    """
    K = np.asarray(K, float)
    lam, V = np.linalg.eigh(0.5 * (K + np.swapaxes(K, -1, -2)))
    det = np.linalg.det(V)
    V = V.copy()
    V[..., :, 2] *= np.sign(det)[..., None]
    wxyz = quat_from_matrix(V)
    scales = np.maximum(radius * np.clip(lam, 0.0, None) / k_ref, min_radius)
    return wxyz, scales


def _pose_apply(
    p: np.ndarray, q: np.ndarray, local_p: np.ndarray, local_q: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    return p + quat_to_matrix(q) @ local_p, quat_multiply(q, local_q)


def polyline_segments(points: np.ndarray) -> np.ndarray:
    """Consecutive points as line segments, shape (N - 1, 2, 3) (at least one segment)."""
    pts = np.asarray(points, float).reshape(-1, 3)
    if len(pts) < 2:
        pts = np.vstack([pts, pts]) if len(pts) else np.zeros((2, 3))
    return np.stack([pts[:-1], pts[1:]], axis=1)


class RobotMeshes:
    """The Panda's visual meshes in the scene, one frame per URDF link, posed as the simulation says.

    The meshes come from the URDF (``urdf.scene``: each visual geometry under its link, at its
    visual origin); every frame each link's frame is set to the pose the simulation has for
    it (:meth:`app.robot.simlink.SimLink.link_poses`), so the browser shows exactly the simulated arm
    and no forward kinematics is computed twice.

    Parameters
    ----------
    server : viser.ViserServer
    urdf : yourdfpy.URDF
        Loaded with its visual meshes (see :func:`app.robot.load_visual_urdf`).
    root : str
        Scene node under which the links are added.
    cell : float
        The meshes are drawn with their vertices clustered on a grid of this many metres
        (:func:`app.teaching.ui.meshes.simplify_mesh`; 0 draws them as they are).
    """

    def __init__(
        self, server: viser.ViserServer, urdf: Any, root: str = "/robot", *, cell: float = DISPLAY_CELL_M
    ) -> None:
        graph = urdf.scene.graph
        by_link: dict[str, list[str]] = {}
        for node in graph.nodes_geometry:
            by_link.setdefault(graph.transforms.parents[node], []).append(node)
        #: the links drawn, in the order :meth:`update` expects their poses
        self.links = [name for name in urdf.link_map if name in by_link]
        self.frames = []
        for link in self.links:
            frame = server.scene.add_frame(f"{root}/{link}", show_axes=False)
            placed = []
            for node in by_link[link]:
                local, geometry = graph.get(frame_to=node, frame_from=link)
                mesh = urdf.scene.geometry[geometry].copy()
                mesh.apply_transform(local)
                placed.append(mesh)
            # A browser draws each mesh on its own: one mesh per material of the link.
            for i, mesh in enumerate(merge_by_material(placed)):
                server.scene.add_mesh_trimesh(f"{root}/{link}/part{i}", simplify_mesh(mesh, cell))
            self.frames.append(frame)

    def update(self, poses: Mapping[str, tuple[np.ndarray, np.ndarray]]) -> None:
        """Link poses, name -> (position (3,), orientation (4,) ``(w, x, y, z)``); links not given stay."""
        for link, frame in zip(self.links, self.frames):
            pose = poses.get(link)
            if pose is not None:
                frame.position, frame.wxyz = pose


class SceneView:
    """Everything drawn in the robot scene.

    Parameters
    ----------
    server : viser.ViserServer
    urdf : yourdfpy.URDF
        The visual Panda (see :func:`app.robot.load_visual_urdf`).
    objects : list of SceneObject
        The stacking scene (see :func:`app.robot.scene_objects`).
    """

    def __init__(self, server: viser.ViserServer, urdf: Any, objects: Sequence[Any]) -> None:
        self.server = server
        sc = server.scene
        sc.set_up_direction(UP)
        self.robot = RobotMeshes(server, urdf)
        self._attached: list[tuple[Any, Any]] = []
        for obj in objects:
            self._add_object(obj)
        self.hand_frame = sc.add_frame("/hand_frame", axes_length=0.06, axes_radius=0.003, origin_radius=0.006)
        self.hand_ellipsoid = sc.add_icosphere(
            "/hand_ellipsoid",
            radius=1.0,
            color=(255, 60, 200),
            opacity=0.45,
            subdivisions=2,
            scale=(0.03, 0.03, 0.03),
            cast_shadow=False,
            receive_shadow=False,
            visible=False,
        )
        self.push_arrow = sc.add_arrows(
            "/push_arrow",
            np.zeros((1, 2, 3)),
            (255, 40, 40),
            shaft_radius=0.008,
            head_radius=0.02,
            head_length=0.04,
            visible=False,
        )
        self.goal_frame = sc.add_frame(
            "/goal_tangent",
            axes_length=0.09,
            axes_radius=0.004,
            origin_radius=0.012,
            origin_color=GOAL_COLOR,
            visible=False,
        )
        self.goal_ball = sc.add_icosphere(
            "/goal_tangent/ball", radius=0.022, color=GOAL_COLOR, opacity=0.85, cast_shadow=False, receive_shadow=False
        )
        self.goal_label = sc.add_label("/goal_tangent/label", "GOAL", position=(0.0, 0.0, 0.06))
        self.learned_goal_frame = sc.add_frame(
            "/learned_goal",
            axes_length=0.05,
            axes_radius=0.002,
            origin_radius=0.006,
            origin_color=(160, 160, 160),
            visible=False,
        )
        self.goal_link = sc.add_line_segments(
            "/goal_shift", np.zeros((1, 2, 3)), GOAL_COLOR, thickness=2.0, thickness_units="screen", visible=False
        )
        self._demo_nodes: list[Any] = []
        self._path_nodes: dict[str, Any] = {}
        self.ellipsoids: Any = None
        self.recording_line: Any = None

    # -------------------------------------------------------------------------- static scene
    def _add_object(self, obj: Any) -> None:
        sc = self.server.scene
        color = tuple(int(255 * c) for c in obj.rgba[:3])
        opacity = float(obj.rgba[3]) if obj.rgba[3] < 1.0 else None
        name = f"/stack/{obj.name}"
        if obj.kind == "box":
            h = sc.add_box(
                name, color=color, dimensions=obj.full_size, wxyz=obj.quat, position=obj.pos, opacity=opacity
            )
        elif obj.kind == "cylinder":
            h = sc.add_cylinder(
                name,
                radius=obj.size[0],
                height=2 * obj.size[1],
                color=color,
                wxyz=obj.quat,
                position=obj.pos,
                opacity=opacity,
            )
        else:  # plane: a thin box
            sx, sy = obj.full_size
            h = sc.add_box(
                name,
                color=color,
                dimensions=(sx, sy, 0.002),
                wxyz=obj.quat,
                position=np.asarray(obj.pos) - [0, 0, 0.001],
                opacity=opacity,
            )
        if obj.parent != "world":
            self._attached.append((h, obj))

    # ------------------------------------------------------------------------------ per frame
    def update_robot(
        self, link_poses: Mapping[str, tuple[np.ndarray, np.ndarray]], ee_p: np.ndarray, ee_q: np.ndarray
    ) -> None:
        """Move the Panda (each link to its pose, by URDF link name) and what its hand holds."""
        self.robot.update(link_poses)
        self.hand_frame.position = ee_p
        self.hand_frame.wxyz = ee_q
        for h, obj in self._attached:
            p, q = _pose_apply(ee_p, ee_q, np.asarray(obj.pos, float), np.asarray(obj.quat, float))
            h.position = p
            h.wxyz = q

    def update_hand_ellipsoid(self, ee_p: np.ndarray, K_p: np.ndarray | None, k_ref: float) -> None:
        """Stiffness ellipsoid at the hand (hidden when no stiffness is commanded by the skill)."""
        if K_p is None:
            self.hand_ellipsoid.visible = False
            return
        wxyz, scales = ellipsoid_transforms(K_p, radius=ELLIPSOID_RADIUS, k_ref=k_ref, min_radius=0.004)
        self.hand_ellipsoid.position = ee_p
        self.hand_ellipsoid.wxyz = wxyz
        self.hand_ellipsoid.scale = tuple(float(s) for s in scales)
        self.hand_ellipsoid.visible = True

    def update_push(self, ee_p: np.ndarray, force: np.ndarray | None) -> None:
        """An arrow showing the push force (1 cm per 2 N) while it acts."""
        if force is None:
            self.push_arrow.visible = False
            return
        tip = np.asarray(ee_p, float)
        tail = tip - np.asarray(force, float) * 0.005
        self.push_arrow.points = np.array([[tail, tip]])
        self.push_arrow.visible = True

    # ------------------------------------------------------------------------- slower updates
    def draw_demos(self, demos: Sequence[Demo], colors: dict[str, tuple[int, int, int]]) -> None:
        """Visible demos as lines with orientation frames and start/end markers."""
        for node in self._demo_nodes:
            node.remove()
        self._demo_nodes = []
        sc = self.server.scene
        for i, d in enumerate(demos):
            c = colors.get(d.uid, PALETTE[i % len(PALETTE)])
            base = f"/demos/{d.uid or i}"
            self._demo_nodes.append(
                sc.add_line_segments(f"{base}/line", polyline_segments(d.p), c, thickness=3.0, thickness_units="screen")
            )
            idx = np.unique(np.linspace(0, d.n_samples - 1, 9).round().astype(int))
            self._demo_nodes.append(
                sc.add_batched_axes(f"{base}/frames", d.q[idx], d.p[idx], axes_length=0.035, axes_radius=0.0018)
            )
            self._demo_nodes.append(sc.add_icosphere(f"{base}/start", radius=0.012, color=c, position=d.p[0]))
            self._demo_nodes.append(sc.add_label(f"{base}/label", d.name, position=d.p[0] + [0, 0, 0.03]))

    def draw_path(
        self, key: str, points: np.ndarray | None, color: tuple[int, int, int], *, thickness: float = 3.0
    ) -> None:
        """A named polyline (desired path, executed path, predicted path, live recording)."""
        node = self._path_nodes.get(key)
        if points is None or len(points) < 2:
            if node is not None:
                node.visible = False
            return
        segs = polyline_segments(points)
        if node is None:
            self._path_nodes[key] = self.server.scene.add_line_segments(
                f"/paths/{key}", segs, color, thickness=thickness, thickness_units="screen"
            )
        else:
            node.points = segs
            node.visible = True

    def draw_ellipsoids(self, positions: np.ndarray | None, K: np.ndarray | None, k_ref: float) -> None:
        """Stiffness ellipsoids at points along a path (None hides them)."""
        if positions is None or K is None or len(positions) == 0:
            if self.ellipsoids is not None:
                self.ellipsoids.visible = False
            return
        wxyz, scales = ellipsoid_transforms(K, radius=ELLIPSOID_RADIUS, k_ref=k_ref, min_radius=0.004)
        if self.ellipsoids is not None:
            self.ellipsoids.remove()
        self.ellipsoids = self.server.scene.add_batched_meshes_simple(
            "/ellipsoids",
            _SPHERE.vertices,
            _SPHERE.faces,
            wxyz,
            np.asarray(positions, float),
            batched_scales=scales,
            batched_colors=(255, 140, 0),
            opacity=0.35,
            cast_shadow=False,
            receive_shadow=False,
            lod="off",
        )

    def draw_goal(
        self, goal: tuple[np.ndarray, np.ndarray] | None, learned: tuple[np.ndarray, np.ndarray] | None
    ) -> None:
        """The goal's tangent-space frame and, after a switch, the demonstrated goal."""
        if goal is None:
            self.goal_frame.visible = False
            self.learned_goal_frame.visible = False
            self.goal_link.visible = False
            return
        self.goal_frame.position, self.goal_frame.wxyz = goal[0], goal[1]
        self.goal_frame.visible = True
        moved = (
            learned is not None
            and np.linalg.norm(goal[0] - learned[0]) + abs(1 - abs(np.dot(goal[1], learned[1]))) > 1e-4
        )
        self.learned_goal_frame.visible = bool(moved)
        self.goal_link.visible = bool(moved)
        if moved:
            self.learned_goal_frame.position, self.learned_goal_frame.wxyz = learned[0], learned[1]
            self.goal_link.points = np.array([[learned[0], goal[0]]])
