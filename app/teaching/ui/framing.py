"""A view that shows what matters beside the panel: camera placement for a window of any size.

The GUI panel covers the right-hand part of the window (:data:`PANEL_WIDTH_PX`). On a small
window the initial view would put the hand, the rack and the goal behind it, so each tab's
camera is placed by :func:`frame_points`: same viewing direction as the initial view, moved
sideways and back just enough that the points that matter are drawn in the part of the window
the panel leaves free. Pure geometry (no viser), so it is tested on its own.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Width (px) the panel covers from the window's right edge with viser's ``control_width="large"``:
#: the panel's 24 em of 16 px and its 15 px gap to the edge (measured in Chromium).
PANEL_WIDTH_PX = 384.0 + 15.0
#: Room (fraction of the free width and of the height) kept around the framed points.
MARGIN = 0.08


@dataclass(frozen=True)
class View:
    """A camera placement: ``position`` and ``look_at`` (3,), metres in the base frame."""

    position: np.ndarray
    look_at: np.ndarray


def camera_basis(
    position: np.ndarray, look_at: np.ndarray, up: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The unit directions (3,) a camera at ``position`` looking at ``look_at`` sees as forward,
    right and up on the screen (``up`` is the world's up direction)."""
    forward = np.subtract(look_at, position).astype(float)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    return forward, right, np.cross(right, forward)


def frame_points(
    points: np.ndarray,
    initial: View,
    up: np.ndarray,
    *,
    fov: float,
    width_px: float,
    height_px: float,
    panel_px: float = PANEL_WIDTH_PX,
) -> View:
    """The camera that sees ``points`` left of the panel, looking the way ``initial`` looks.

    Parameters
    ----------
    points : array, shape (N, 3)
        What must be in view (m).
    initial : View
        The view whose direction is kept; never moved closer than it is.
    up : array, shape (3,)
        The world's up direction.
    fov : float
        Vertical field of view (rad).
    width_px, height_px : float
        Size of the 3-D view (px).
    panel_px : float
        Width of the panel over its right-hand side (px); the free part is ``width_px - panel_px``
        (at least a third of the window: on a window narrower than that, the panel is expected
        to be folded away).

    Returns
    -------
    View
        ``initial`` moved along its right and back directions: every point projects into the
        free part, with :data:`MARGIN` to spare, and the camera is as close as that allows.

    Raises
    ------
    ValueError
        For a window without area, or no points.
    """
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    if not (np.isfinite(width_px) and np.isfinite(height_px) and width_px > 0 and height_px > 0 and 0.0 < fov < np.pi):
        raise ValueError(f"a view needs a window with area and a fov in (0, pi), got {width_px}x{height_px}, {fov}")
    if pts.shape[-1] != 3 or len(pts) == 0:
        raise ValueError(f"the points to frame must be an array (N, 3), N > 0, got shape {pts.shape}")
    position, look_at = (np.asarray(v, dtype=float) for v in (initial.position, initial.look_at))
    forward, right, true_up = camera_basis(position, look_at, up)
    # Normalised device x runs from -1 (left edge) to +1; the panel starts at x_panel.
    free = max(width_px - panel_px, width_px / 3.0)
    x_panel = -1.0 + 2.0 * free / width_px
    aspect = width_px / height_px
    t = np.tan(fov / 2.0)
    d = pts - position
    x, y, z = d @ right, d @ true_up, d @ forward
    lo, hi = -1.0 + MARGIN * (x_panel + 1.0), x_panel - MARGIN * (x_panel + 1.0)
    y_room = 1.0 - MARGIN
    # Back off by b (m), slide right by s and up by v (m): a point's x_ndc = (x - s) / ((z + b) t a)
    # and y_ndc = (y - v) / ((z + b) t). For each b the slides that keep every point inside form
    # intervals; take the smallest b whose intervals are not empty, and their middles.
    for back in np.linspace(0.0, 4.0 * float(np.max(np.abs(z))) + 1.0, 400):
        depth = z + back
        if np.any(depth <= 0.0):
            continue
        half_w, half_h = depth * t * aspect, y_room * depth * t
        s_min, s_max = float(np.max(x - hi * half_w)), float(np.min(x - lo * half_w))
        v_min, v_max = float(np.max(y - half_h)), float(np.min(y + half_h))
        if s_min <= s_max and v_min <= v_max:
            shift = 0.5 * (s_min + s_max) * right + 0.5 * (v_min + v_max) * true_up - back * forward
            return View(position + shift, look_at + shift)
    return initial
