"""The teaching view: the goal tangent space of the current skill, drawn above the table corner,
out of the robot's reach, so it never mixes with the robot's scene.

Shows the demonstrations and the base trajectories in the learned chart, the learned map
between them and, during playback, the robot's state and its base state there (see
:mod:`app.teaching.tangent_space`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import viser

from app.teaching.tangent_space import TeachingData
from app.teaching.ui.scene import PALETTE, polyline_segments

#: Where the teaching view's origin (the goal of its chart) sits in the robot scene (beyond the
#: Panda's reach of 0.85 m), and its half size (m).
ORIGIN = np.array([0.0, -0.8, 0.42])
HALF_SIZE = 0.2


class TeachingView:
    """A small 3-D plot of one chart, owned handles under ``/teaching``."""

    def __init__(self, server: viser.ViserServer) -> None:
        self.server = server
        self.root = server.scene.add_frame("/teaching", show_axes=False, position=ORIGIN)
        self._nodes: list[Any] = []
        self.data: TeachingData | None = None
        self.factor = 1.0
        self.state_dot = server.scene.add_icosphere(
            "/teaching/state", radius=0.012, color=(255, 255, 255), visible=False
        )
        self.base_dot = server.scene.add_icosphere(
            "/teaching/base_state", radius=0.010, color=(150, 150, 150), visible=False
        )
        self.visible = True
        self.show_empty("Train a skill to see its tangent space here")

    def _clear(self) -> None:
        for n in self._nodes:
            n.remove()
        self._nodes = []

    def _axes(self, title: str, names: tuple[str, str, str] = ("x", "y", "z")) -> None:
        """Axes with their names at the positive ends, the title above and the origin marked."""
        sc = self.server.scene
        L = HALF_SIZE
        axes = np.array([[[-L, 0, 0], [L, 0, 0]], [[0, -L, 0], [0, L, 0]], [[0, 0, -L], [0, 0, L]]])
        cols = np.array([[[220, 60, 60]] * 2, [[60, 180, 60]] * 2, [[60, 90, 220]] * 2], dtype=np.uint8)
        self._nodes.append(sc.add_line_segments("/teaching/axes", axes, cols, thickness=1.5, thickness_units="screen"))
        for i, name in enumerate(names):
            end = np.zeros(3)
            end[i] = L + 0.03
            self._nodes.append(sc.add_label(f"/teaching/axis{i}", name, position=end))
        # Not the goal's yellow: this is the origin of a chart, drawn away from the robot.
        self._nodes.append(sc.add_icosphere("/teaching/origin", radius=0.012, color=(40, 40, 40)))
        self._nodes.append(sc.add_label("/teaching/title", title, position=(0.0, 0.0, L + 0.09)))
        self._nodes.append(
            sc.add_label("/teaching/origin_label", "origin: where the skill ends", position=(0.0, 0.0, -0.08))
        )

    def show_empty(self, text: str) -> None:
        """Only the axes and a note."""
        self._clear()
        self.data = None
        self._axes(text)
        self.state_dot.visible = False
        self.base_dot.visible = False

    def show(self, data: TeachingData, n_components: int, colors: list[tuple[int, int, int]] | None = None) -> None:
        """Draw one chart's demos, base trajectories and learned map.

        ``colors`` gives each demo's colour (the demo list's); default the palette in order.
        """
        self._clear()
        self.data = data
        self.factor = HALF_SIZE / max(data.extent, 1e-9)
        sc = self.server.scene
        f = self.factor
        span = f"{data.extent:.2g} {data.unit}"
        if data.part == "position":
            title = f"Position seen from the goal: each axis spans ±{span}"
            names = ("x (forward)", "y (left)", "z (up)")
        else:
            title = f"Orientation seen from the goal: each axis spans ±{span}"
            names = ("about x", "about y", "about z")
        self._axes(title, names)
        for i, (b, a, m) in enumerate(zip(data.demos, data.base, data.mapped)):
            c = colors[i] if colors is not None and i < len(colors) else PALETTE[i % len(PALETTE)]
            self._nodes.append(
                sc.add_line_segments(
                    f"/teaching/demo{i}", polyline_segments(f * b), c, thickness=3.0, thickness_units="screen"
                )
            )
            self._nodes.append(
                sc.add_line_segments(
                    f"/teaching/base{i}",
                    polyline_segments(f * a),
                    (150, 150, 150),
                    thickness=2.5,
                    thickness_units="screen",
                )
            )
            self._nodes.append(
                sc.add_line_segments(
                    f"/teaching/mapped{i}",
                    polyline_segments(f * m)[::2],
                    (255, 255, 255),
                    thickness=1.5,
                    thickness_units="screen",
                )
            )
            idx = np.unique(np.linspace(0, len(a) - 1, 12).round().astype(int))
            links = np.stack([f * a[idx], f * m[idx]], axis=1)
            self._nodes.append(
                sc.add_line_segments(f"/teaching/map{i}", links, c, thickness=1.0, thickness_units="screen")
            )
            self._nodes.append(sc.add_icosphere(f"/teaching/start{i}", radius=0.008, color=c, position=f * b[0]))

    def update_state(self, x: np.ndarray | None) -> None:
        """The robot's point in the chart (white) and its base state (grey); None hides them."""
        if self.data is None or x is None:
            self.state_dot.visible = False
            self.base_dot.visible = False
            return
        try:
            b, a = self.data.current(x)
        except Exception:  # noqa: BLE001 - a drawing aid only
            return
        self.state_dot.position = np.clip(self.factor * b, -2 * HALF_SIZE, 2 * HALF_SIZE)
        self.base_dot.position = np.clip(self.factor * a, -2 * HALF_SIZE, 2 * HALF_SIZE)
        self.state_dot.visible = True
        self.base_dot.visible = True

    def set_visible(self, visible: bool) -> None:
        """Show or hide the whole view."""
        self.visible = visible
        self.root.visible = visible
