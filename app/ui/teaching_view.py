"""The teaching view: the goal tangent space of the current skill, drawn beside the table.

Shows the demonstrations and the base trajectories in the learned chart, the learned map
between them and, during playback, the robot's state and its base state there (see
:mod:`app.teaching`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import viser

from app.teaching import TeachingData
from app.ui.scene import PALETTE, polyline_segments

#: Where the teaching view's origin (the goal of its chart) sits in the robot scene, and its size.
ORIGIN = np.array([0.45, -0.8, 0.3])
HALF_SIZE = 0.2


class TeachingView:
    """A small 3-D plot of one chart, owned handles under ``/teaching``."""

    def __init__(self, server: viser.ViserServer) -> None:
        self.server = server
        self.root = server.scene.add_frame("/teaching", show_axes=False, position=ORIGIN)
        self._nodes: list[Any] = []
        self.data: TeachingData | None = None
        self.factor = 1.0
        self.state_dot = server.scene.add_icosphere("/teaching/state", radius=0.012, color=(255, 255, 255), visible=False)
        self.base_dot = server.scene.add_icosphere("/teaching/base_state", radius=0.010, color=(150, 150, 150), visible=False)
        self.visible = True
        self.show_empty("Train a skill to see its tangent space here")

    def _clear(self) -> None:
        for n in self._nodes:
            n.remove()
        self._nodes = []

    def _axes(self, title: str) -> None:
        sc = self.server.scene
        L = HALF_SIZE
        axes = np.array([[[-L, 0, 0], [L, 0, 0]], [[0, -L, 0], [0, L, 0]], [[0, 0, -L], [0, 0, L]]])
        cols = np.array([[[220, 60, 60]] * 2, [[60, 180, 60]] * 2, [[60, 90, 220]] * 2], dtype=np.uint8)
        self._nodes.append(sc.add_line_segments("/teaching/axes", axes, cols, thickness=1.5, thickness_units="screen"))
        self._nodes.append(sc.add_icosphere("/teaching/origin", radius=0.014, color=(255, 220, 0)))
        self._nodes.append(sc.add_label("/teaching/title", title, position=(0.0, 0.0, L + 0.06)))
        self._nodes.append(sc.add_label("/teaching/goal_label", "goal (origin)", position=(0.02, 0.0, -0.04)))

    def show_empty(self, text: str) -> None:
        """Only the axes and a note."""
        self._clear()
        self.data = None
        self._axes(text)
        self.state_dot.visible = False
        self.base_dot.visible = False

    def show(self, data: TeachingData, n_components: int) -> None:
        """Draw one chart's demos, base trajectories and learned map."""
        self._clear()
        self.data = data
        self.factor = HALF_SIZE / max(data.extent, 1e-9)
        sc = self.server.scene
        f = self.factor
        label = "position" if data.part == "position" else "orientation"
        self._axes(f"Goal tangent space: {label} ({data.unit}); x{f:.2g}")
        for i, (b, a, m) in enumerate(zip(data.demos, data.base, data.mapped)):
            c = PALETTE[i % len(PALETTE)]
            self._nodes.append(sc.add_line_segments(f"/teaching/demo{i}", polyline_segments(f * b), c,
                                                    thickness=3.0, thickness_units="screen"))
            self._nodes.append(sc.add_line_segments(f"/teaching/base{i}", polyline_segments(f * a), (150, 150, 150),
                                                    thickness=2.5, thickness_units="screen"))
            self._nodes.append(sc.add_line_segments(f"/teaching/mapped{i}", polyline_segments(f * m)[::2], (255, 255, 255),
                                                    thickness=1.5, thickness_units="screen"))
            idx = np.unique(np.linspace(0, len(a) - 1, 12).round().astype(int))
            links = np.stack([f * a[idx], f * m[idx]], axis=1)
            self._nodes.append(sc.add_line_segments(f"/teaching/map{i}", links, c, thickness=1.0, thickness_units="screen"))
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
