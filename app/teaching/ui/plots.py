"""The Plots tab: hand position, orientation, stiffness, and what happened, against seconds since Play."""

from __future__ import annotations

from typing import Any

import numpy as np

from app.teaching import config


class PlotsPanel:
    """Four uPlot charts of the current (or last) playback, built in the GUI container it is made in.

    Parameters
    ----------
    gui : viser GuiApi
    """

    def __init__(self, gui: Any) -> None:
        t = np.zeros(2)
        seconds = {"x": {"time": False}}  # uPlot formats x as a date unless told otherwise
        axes = ({"label": "time since Play (s)"}, {})

        def actual(label: str, color: str) -> dict[str, Any]:
            return {"label": label, "stroke": color, "width": 2}

        def desired(label: str, color: str) -> dict[str, Any]:
            return {"label": label, "stroke": color, "width": 1, "dash": [6, 4], "alpha": 0.7}

        x_c, y_c, z_c = "#d62728", "#2ca02c", "#1f77b4"
        self.plot_p = gui.add_uplot(
            (t,) * 7,
            (
                {"label": "t (s)"},
                actual("x", x_c),
                actual("y", y_c),
                actual("z", z_c),
                desired("x desired", x_c),
                desired("y desired", y_c),
                desired("z desired", z_c),
            ),
            title="Hand position (m): solid actual, dashed desired",
            aspect=1.6,
            scales=seconds,
            axes=axes,
        )
        self.plot_q = gui.add_uplot(
            (t,) * 5,
            ({"label": "t (s)"}, actual("w", "#444444"), actual("x", x_c), actual("y", y_c), actual("z", z_c)),
            title="Hand orientation (unit quaternion)",
            aspect=1.6,
            scales=seconds,
            axes=axes,
        )
        self.plot_k = gui.add_uplot(
            (t,) * 4,
            (
                {"label": "t (s)"},
                actual("stiffest", "#9467bd"),
                actual("middle", "#8c564b"),
                actual("softest", "#e377c2"),
            ),
            title="Stiffness along its axes (N/m)",
            aspect=1.6,
            scales=seconds,
            axes=axes,
        )
        self.plot_events = gui.add_uplot(
            (t,) * 4,
            (
                {"label": "t (s)"},
                actual("tracking error (mm)", "#444444"),
                actual("push (N)", "#ff2828"),
                actual("goal moved (cm)", "#e6b400"),
            ),
            title="Tracking error, pushes and goal changes",
            aspect=1.6,
            scales=seconds,
            axes=axes,
        )

    def update(self, tr: dict[str, np.ndarray], marks: list[Any]) -> None:
        """Draw a playback's trace (:class:`app.teaching.playback.Trace` arrays) and its marks."""
        t = tr["t"]
        if len(t) < 2:
            return
        step = max(len(t) // 400, 1)
        sl = slice(None, None, step)
        pa, pd, qa = tr["p_act"][sl], tr["p_des"][sl], tr["q_act"][sl]
        tt = t[sl]
        lam = np.linalg.eigvalsh(0.5 * (tr["K_p"][sl] + np.swapaxes(tr["K_p"][sl], -1, -2)))[:, ::-1]
        self.plot_p.data = (tt, pa[:, 0], pa[:, 1], pa[:, 2], pd[:, 0], pd[:, 1], pd[:, 2])
        self.plot_q.data = (tt, qa[:, 0], qa[:, 1], qa[:, 2], qa[:, 3])
        self.plot_k.data = (tt, lam[:, 0], lam[:, 1], lam[:, 2])
        push, goal = mark_series(tt, marks, config.PUSH_SHOWN_S)
        error_mm = 1000.0 * np.linalg.norm(pa - pd, axis=1)
        self.plot_events.data = (tt, error_mm, push, goal)


def mark_series(t: np.ndarray, marks: list[Any], push_shown_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Pushes and goal changes as curves over the plot's times ``t`` (n,).

    Returns the push force (N) while a push is shown, else 0, and the total distance (cm) the
    goal was moved up to each time (a step at each goal change, so it reads as a mark).
    """
    push = np.zeros(len(t))
    goal = np.zeros(len(t))
    for m in marks:
        if m.kind == "push":
            push[(t >= m.t) & (t <= m.t + push_shown_s)] = m.size
        elif m.kind == "goal":
            goal[t >= m.t] += 100.0 * m.size
    return push, goal
