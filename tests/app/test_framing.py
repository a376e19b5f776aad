"""The framed view: the points that matter are drawn left of the panel, in any window."""

from __future__ import annotations

import numpy as np
import pytest

from app.teaching.ui.framing import MARGIN, PANEL_WIDTH_PX, View, frame_points

UP = np.array([0.0, 0.0, 1.0])
INITIAL = View(np.array([1.0, -1.05, 0.62]), np.array([0.38, -0.3, 0.2]))
FOV = np.deg2rad(75.0)


def _pixels(view: View, points: np.ndarray, width: float, height: float, fov: float = FOV) -> np.ndarray:
    """Where a pinhole camera at ``view`` draws ``points`` (px from the top-left corner)."""
    forward = (view.look_at - view.position) / np.linalg.norm(view.look_at - view.position)
    right = np.cross(forward, UP)
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    d = points - view.position
    z = d @ forward
    t = np.tan(fov / 2)
    x = (d @ right) / (z * t * width / height)
    y = (d @ up) / (z * t)
    return np.stack([(x + 1) / 2 * width, (1 - y) / 2 * height], axis=1)


@pytest.mark.parametrize("size", [(900, 600), (1280, 720), (1920, 1080), (700, 900)])
def test_the_points_are_drawn_in_the_part_the_panel_leaves_free(size):
    width, height = size
    rng = np.random.default_rng(width)
    points = np.vstack([np.zeros(3), [0.0, -0.8, 0.42], rng.uniform([0.2, -0.3, 0.0], [0.7, 0.3, 0.6], (8, 3))])
    view = frame_points(points, INITIAL, UP, fov=FOV, width_px=width, height_px=height)
    px = _pixels(view, points, width, height)
    free = max(width - PANEL_WIDTH_PX, width / 3)
    assert np.all(px[:, 0] >= 0) and np.all(px[:, 0] <= free), px
    assert np.all(px[:, 1] >= 0) and np.all(px[:, 1] <= height), px
    # The direction of the initial view is kept, and the camera is never closer than it was.
    np.testing.assert_allclose(view.look_at - view.position, INITIAL.look_at - INITIAL.position, atol=1e-12)
    # As close as that allows: one step nearer, some point would leave the free part.
    forward = (INITIAL.look_at - INITIAL.position) / np.linalg.norm(INITIAL.look_at - INITIAL.position)
    back = float(np.dot(INITIAL.position - view.position, forward))
    assert back >= -1e-9
    if back > 0.05:
        nearer = View(view.position + 0.05 * forward, view.look_at + 0.05 * forward)
        px = _pixels(nearer, points, width, height)
        inside = (px[:, 0] >= free * MARGIN) & (px[:, 0] <= free * (1 - MARGIN))
        assert not np.all(inside)


def test_a_wide_window_keeps_the_initial_distance():
    points = np.array([[0.4, 0.0, 0.3], [0.5, 0.2, 0.1]])
    view = frame_points(points, INITIAL, UP, fov=FOV, width_px=1920, height_px=1080)
    distance = np.linalg.norm(view.look_at - view.position)
    np.testing.assert_allclose(distance, np.linalg.norm(INITIAL.look_at - INITIAL.position))
    forward = (INITIAL.look_at - INITIAL.position) / distance
    assert abs(np.dot(view.position - INITIAL.position, forward)) < 1e-9  # slid, not backed off


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(width_px=0, height_px=600), "window"),
        (dict(width_px=900, height_px=600, fov=0.0), "fov"),
    ],
)
def test_bad_windows_are_refused(kwargs, match):
    kwargs = {"fov": FOV, **kwargs}
    with pytest.raises(ValueError, match=match):
        frame_points(np.zeros((1, 3)), INITIAL, UP, **kwargs)


def test_no_points_is_refused():
    with pytest.raises(ValueError, match="points"):
        frame_points(np.zeros((0, 3)), INITIAL, UP, fov=FOV, width_px=900, height_px=600)


@pytest.mark.parametrize("width", [float("nan"), float("inf"), -900.0])
def test_a_forged_window_size_is_refused(width):
    with pytest.raises(ValueError, match="window"):
        frame_points(np.zeros((1, 3)), INITIAL, UP, fov=FOV, width_px=width, height_px=600)
