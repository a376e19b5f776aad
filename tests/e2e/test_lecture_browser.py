"""End to end, what a teacher needs in front of a class: the common controls fit a 1280x720
projector, the goal is dragged with the mouse on its handle during playback and the robot goes
there, the hand's ball is dragged freely with the mouse (and in depth with Shift), a 900x600
window still shows the hand and the goal beside the panel, and an open tab comes back by itself
after the server restarts, with the trained skill.

This module has its own app (``conftest.py``): the last test restarts it.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from harness import (
    APP_START_S,
    ROBOT_MOVES_S,
    TRAINED_S,
    UI_REACTION_S,
    open_app_page,
    open_tab,
    require_browser,
)

pytestmark = pytest.mark.browser
require_browser()


from app.teaching.ui.app_ui import GOAL_GIZMO_SCALE  # noqa: E402 - the arrows' length the test grabs

PROJECTOR = {"width": 1280, "height": 720}
#: How long the server stays away in the restart test (s): a restart that takes a while.
SERVER_DOWN_S = float(os.environ.get("SDSRM_E2E_SERVER_DOWN_S", "5"))


def _open(open_page, app, errors: list[str]):
    return open_app_page(open_page, app, errors, PROJECTOR)


def _inside(page, locator) -> bool:
    """Whether the element is drawn entirely inside the window (no scrolling needed)."""
    box = locator.bounding_box()
    size = page.viewport_size
    return (
        box is not None
        and box["y"] >= 0
        and box["y"] + box["height"] <= size["height"]
        and box["x"] >= 0
        and box["x"] + box["width"] <= size["width"]
    )


def _train(page, app) -> None:
    open_tab(page, app, "Train")
    page.get_by_role("checkbox", name="Play after training").uncheck()
    page.get_by_role("button", name="Train").click()
    app.waits.locator("the training result", page.get_by_text("Trained:").first, TRAINED_S)


def _tab_camera(status: dict) -> dict:
    """The camera of the first tab that has reported one."""
    return next(c for c in status["cameras"] if c)


def _camera_basis(camera: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forward, right and up on the screen (3,) of a viser camera, worked out here on their own."""
    c, look, up = (np.asarray(camera[k], float) for k in ("position", "look_at", "up"))
    forward = (look - c) / np.linalg.norm(look - c)
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    return forward, right, np.cross(right, forward)


def _project(camera: dict, points: np.ndarray, box: dict) -> np.ndarray:
    """Pixel coordinates (page) of world points seen by a viser camera drawn in ``box``."""
    forward, right, true_up = _camera_basis(camera)
    c = np.asarray(camera["position"], float)
    d = np.atleast_2d(points) - c
    z = d @ forward
    t = np.tan(camera["fov"] / 2.0)
    x_ndc = (d @ right) / (z * t * (box["width"] / box["height"]))
    y_ndc = (d @ true_up) / (z * t)
    return np.stack([box["x"] + (x_ndc + 1) / 2 * box["width"], box["y"] + (1 - y_ndc) / 2 * box["height"]], axis=1)


#: Pointer moves in a drag: each one waits for the software renderer, so a few, enough for the
#: drag to be seen as one.
DRAG_MOVES = 4


def _drag(page, start: np.ndarray, end: np.ndarray, *, shift: bool = False) -> None:
    """A real mouse drag from ``start`` to ``end`` (page px), with Shift held if ``shift``."""
    page.mouse.move(*start)
    if shift:
        page.keyboard.down("Shift")
    page.mouse.down()
    for s in np.linspace(0.0, 1.0, DRAG_MOVES + 1)[1:]:
        page.mouse.move(*(start + s * (np.asarray(end) - start)))
    page.mouse.up()
    if shift:
        page.keyboard.up("Shift")


def _quat_matrix(q) -> np.ndarray:
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _controls_fit(page, app) -> None:
    """The common controls of each tab are inside the 1280x720 window: no scrolling needed."""
    wanted = {
        "Play": ["Play", "Pause", "Stop", "Reset goal"],
        "Teach": ["Record", "Stop recording", "New skill"],
        "Train": ["Train"],
    }
    for tab, buttons in wanted.items():
        open_tab(page, app, tab)
        for name in buttons:
            button = page.get_by_role("button", name=name, exact=True)
            app.waits.locator(f"the {name} button", button, UI_REACTION_S)
            assert _inside(page, button), f"{name} ({tab} tab) needs scrolling at 1280x720: {button.bounding_box()}"


def test_projector_controls_mouse_drags_of_goal_and_hand_and_a_small_window(app, open_page):
    errors: list[str] = []
    page = _open(open_page, app, errors)
    _controls_fit(page, app)
    _train(page, app)
    open_tab(page, app, "Play")
    page.get_by_role("button", name="Play").click()
    app.waits.locator("the mode to show playing", page.get_by_text("Mode: playing").first, UI_REACTION_S)
    app.waits.until("the tab's camera in the status", lambda: any(app.status()["cameras"]), UI_REACTION_S)
    st = app.status()
    camera = _tab_camera(st)
    goal = np.array(st["goal_position"])
    box = page.locator("canvas").first.bounding_box()
    panel_left = page.get_by_role("tab", name="Play").bounding_box()["x"]
    # The gizmo's axes are those of the goal orientation; grab the cone of the most horizontal
    # axis that is drawn long on screen, left of the panel, and pull it 6 cm.
    R = _quat_matrix(st["goal_orientation"])
    best = None
    for axis in R.T:  # the gizmo's arrows point along the goal frame's +x, +y, +z
        grab = goal + 0.88 * GOAL_GIZMO_SCALE * axis
        target = goal + (0.88 * GOAL_GIZMO_SCALE + 0.06) * axis
        px = _project(camera, np.stack([goal, grab, target]), box)
        length = np.linalg.norm(px[2] - px[1])
        if px[:, 0].max() > panel_left - 10 or length < 15:
            continue
        score = length * (1.0 - abs(axis[2]))
        if best is None or score > best[0]:
            best = (score, axis, px)
    assert best is not None, "no axis of the goal gizmo is drawn where the mouse can reach it"
    _, axis, px = best
    _drag(page, px[1], px[2])

    def moved() -> bool:
        return float(np.dot(np.array(app.status()["goal_position"]) - goal, axis)) > 0.04

    app.waits.until("the goal to follow the mouse 4 cm along the dragged arrow", moved, UI_REACTION_S)
    new_goal = np.array(app.status()["goal_position"])
    assert np.linalg.norm(new_goal - goal - np.dot(new_goal - goal, axis) * axis) < 0.01  # along that arrow only
    app.waits.until(
        "the robot to reach the dragged goal",
        lambda: np.linalg.norm(np.array(app.status()["hand_position"]) - new_goal) < 0.01,
        ROBOT_MOVES_S,
    )

    # Idle, the hand's ball is dragged freely with the mouse: the hand goes where it is pulled,
    # in the plane facing the camera (here: to the left of the screen).
    page.get_by_role("button", name="Stop").click()
    app.waits.locator("the mode to show idle", page.get_by_text("Mode: idle").first, UI_REACTION_S)
    page.get_by_role("button", name="Hand", exact=True).click()
    app.waits.locator(
        "the hand as the dragged handle", page.get_by_text("You drag").filter(has_text="the hand").first, UI_REACTION_S
    )
    st = app.status()
    hand, camera = np.array(st["hand_position"]), _tab_camera(st)
    ball = _project(camera, np.array(st["handle_position"]), box)[0]
    _drag(page, ball, ball - [50.0, 0.0])
    app.waits.until(
        "the hand to follow its ball 3 cm",
        lambda: np.linalg.norm(np.array(app.status()["hand_position"]) - hand) > 0.03,
        ROBOT_MOVES_S,
    )
    moved = np.array(app.status()["hand_position"]) - hand
    _, screen_right, _ = _camera_basis(camera)
    assert np.dot(moved, screen_right) < -0.02, f"the hand moved {moved}, not to the left of the screen"

    # With Shift held, dragging the ball up sends the hand away from the camera, in depth.
    def hand_at_ball():
        st = app.status()
        return np.linalg.norm(np.subtract(st["hand_position"], st["handle_position"])) < 0.005 and st

    st = app.waits.until("the hand to reach its ball", hand_at_ball, ROBOT_MOVES_S)
    hand, camera = np.array(st["hand_position"]), _tab_camera(st)
    ball = _project(camera, np.array(st["handle_position"]), box)[0]
    _drag(page, ball, ball - [0.0, 40.0], shift=True)
    forward, screen_right, _ = _camera_basis(camera)
    app.waits.until(
        "the hand to go 2 cm away from the camera (Shift + drag up)",
        lambda: np.dot(np.array(app.status()["hand_position"]) - hand, forward) > 0.02,
        ROBOT_MOVES_S,
    )
    moved = np.array(app.status()["hand_position"]) - hand
    assert abs(np.dot(moved, screen_right)) < 0.01, f"a depth drag moved the hand sideways: {moved}"

    # A small window: the view is framed again (V) so that the hand and the goal are drawn beside the panel.
    small = {"width": 900, "height": 600}
    page.set_viewport_size(small)

    def camera_of_small_window():
        cams = [c for c in app.status()["cameras"] if c and abs(c["aspect"] - 1.5) < 0.01]
        return cams and cams[0]

    # V frames the view for the window size the server knows: wait until the tab has told it.
    unframed = app.waits.until("the tab to report its 900x600 window", camera_of_small_window, UI_REACTION_S)
    page.keyboard.press("v")

    def framed_camera():
        cam = camera_of_small_window()
        # Moved by more than the rounding of a camera the tab reports again unchanged.
        return cam and np.linalg.norm(np.subtract(cam["position"], unframed["position"])) > 1e-3 and cam

    camera_small = app.waits.until("the view framed for a 900x600 window", framed_camera, UI_REACTION_S)
    st = app.status()
    box = page.locator("canvas").first.bounding_box()
    panel_left = page.get_by_role("tab", name="Play").bounding_box()["x"]
    px = _project(camera_small, np.array([st["hand_position"], st["goal_position"]]), box)
    assert np.all(px[:, 0] > 0) and np.all(px[:, 0] < panel_left), f"hand and goal at {px}, panel from x = {panel_left}"
    assert np.all(px[:, 1] > 0) and np.all(px[:, 1] < small["height"]), px
    assert not errors, errors


def test_an_open_tab_comes_back_after_a_restart_with_the_skill(app, open_page):
    errors: list[str] = []
    page = _open(open_page, app, errors)
    if not app.status()["skill_trained"]:
        _train(page, app)
    assert app.status()["skill_saved"]
    app.restart(SERVER_DOWN_S)
    # The page was not reloaded: the message of the new server proves the tab reconnected.
    app.waits.locator(
        "the reconnected tab to show the restored skill", page.get_by_text("and the saved skill").first, APP_START_S
    )
    assert app.status()["skill_trained"] and app.status()["clients"] >= 1
    open_tab(page, app, "Play")
    page.get_by_role("button", name="Play").click()
    app.waits.locator("the restored skill playing", page.get_by_text("Mode: playing").first, UI_REACTION_S)
    real = [e for e in errors if "WebSocket" not in e]
    assert not real, real
