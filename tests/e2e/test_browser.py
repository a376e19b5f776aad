"""End to end in headless Chromium, as a user: the page loads, the robot is drawn, Train gives a
result, Play moves the robot, two tabs share one session, a bad Train is explained in the other tab.

The app runs as its own process (see ``conftest.py``); the tests click the page and read what it
shows, and read the app's status file only for what the page does not print (the hand's position).
Waits are on conditions with bounds (``conftest.py``), never fixed sleeps; viewports are small
because Chromium renders WebGL in software here.
"""

from __future__ import annotations

import numpy as np
import pytest
from harness import (
    CANVAS_DRAWN_S,
    ROBOT_MOVES_S,
    TRAINED_S,
    UI_REACTION_S,
    open_app_page,
    open_tab,
    require_browser,
)

from app.teaching.screenshot import canvas_is_drawn

pytestmark = pytest.mark.browser
require_browser()


SMALL = {"width": 800, "height": 520}  # the panel still shows Train and Play


def _open(open_page, app, errors: list[str]):
    return open_app_page(open_page, app, errors, SMALL)


def _choose(page, app, label: str, option: str) -> None:
    """Pick ``option`` in the dropdown labelled ``label``."""
    page.get_by_label(label, exact=True).click()
    choice = page.get_by_role("option", name=option, exact=True)
    app.waits.locator(f"the option {option!r}", choice, UI_REACTION_S)
    choice.click()


def _text_field(page, label: str):
    """The text input under ``label`` (viser's labels do not point at their inputs)."""
    return page.get_by_text(label, exact=True).locator("xpath=following::input[1]")


def _hand(app) -> np.ndarray:
    return np.array(app.status()["hand_position"])


def test_load_train_play(app, open_page, tmp_path):
    errors: list[str] = []
    page = _open(open_page, app, errors)
    app.waits.locator("the status line", page.get_by_text("Status:").first, UI_REACTION_S)

    # The robot is drawn: the canvas is not one flat colour once the meshes arrive.
    canvas = page.locator("canvas").first
    shots: list[bytes] = []

    def drawn() -> bool:
        shots.append(canvas.screenshot())
        return canvas_is_drawn(shots[-1])

    try:
        app.waits.until("the 3-D canvas to be drawn", drawn, CANVAS_DRAWN_S, poll=0.5)
    finally:
        if shots:
            (tmp_path / "canvas.png").write_bytes(shots[-1])
    assert app.status()["demos"] == 3 and not app.status()["skill_trained"]

    # Train without the automatic playback, so that Play is pressed as a user would.
    open_tab(page, app, "Train")
    page.get_by_role("checkbox", name="Play after training").uncheck()
    page.get_by_role("button", name="Train").click()
    app.waits.locator("the training result", page.get_by_text("Trained:").first, TRAINED_S)
    assert app.status()["skill_trained"]

    before = _hand(app)
    open_tab(page, app, "Play")
    page.get_by_role("button", name="Play").click()
    app.waits.locator("the mode to show playing", page.get_by_text("Mode: playing").first, UI_REACTION_S)
    app.waits.until("the robot to move 5 cm", lambda: np.linalg.norm(_hand(app) - before) > 0.05, ROBOT_MOVES_S)
    assert app.status()["frame_rate"] > 0

    page.get_by_role("button", name="Stop").click()
    app.waits.locator("the mode to show idle", page.get_by_text("Mode: idle").first, UI_REACTION_S)
    assert app.status()["mode"] == "idle"
    assert not errors, errors


def test_two_tabs_and_bad_train(app, open_page):
    errors: list[str] = []
    first, second = (_open(open_page, app, errors) for _ in range(2))
    app.waits.until("two tabs to be connected", lambda: app.status()["clients"] >= 2, UI_REACTION_S)
    for page in (first, second):
        open_tab(page, app, "Teach")

    # Hide one demo through the first tab's list, then put the others aside with New skill; the
    # second tab shows each.
    _choose(first, app, "Demo", "stack 1")
    first.get_by_role("button", name="Hide / show").click()
    app.waits.locator("'stack 1' hidden in the other tab", second.get_by_text("Hid 'stack 1'").first, UI_REACTION_S)
    first.get_by_role("button", name="New skill").click()
    app.waits.locator(
        "the rest put aside in the other tab", second.get_by_text("Put 2 demo(s) aside").first, UI_REACTION_S
    )
    assert app.status()["visible_demos"] == 0

    # Train in the second tab: the first tab explains why nothing was trained.
    open_tab(second, app, "Train")
    second.get_by_role("button", name="Train").click()
    app.waits.locator(
        "the no-demo message in the other tab", first.get_by_text("No demonstration to train on").first, UI_REACTION_S
    )
    assert app.status()["mode"] != "training"

    # Nothing was lost: the second tab's list has the hidden demo, and shows it again.
    open_tab(second, app, "Teach")
    _choose(second, app, "Demo", "stack 1 (hidden)")
    second.get_by_role("button", name="Hide / show").click()
    app.waits.locator("'stack 1' shown again", first.get_by_text("Showing 'stack 1'").first, UI_REACTION_S)
    st = app.status()
    assert st["demos"] == 3 and st["visible_demos"] == 1
    assert not errors, errors


SCRIPT_NAME = '<img src=x onerror=pwned=1><iframe srcdoc="<script>parent.pwned=2</script>">'
SHOWN = "<img src=x onerror=pwned=1>"


def test_a_script_name_stays_text(app, open_page):
    """A demo renamed to markup is shown as its text, now and in a tab opened later, and nothing in it runs."""
    errors: list[str] = []
    page = _open(open_page, app, errors)
    open_tab(page, app, "Teach")
    _choose(page, app, "Demo", "stack 1")
    _text_field(page, "Demo name").fill(SCRIPT_NAME)
    page.get_by_role("button", name="Rename").click()
    app.waits.locator("the new name, as text", page.get_by_text(SHOWN, exact=False).first, UI_REACTION_S)
    page.close()
    later = _open(open_page, app, errors)  # the stored name arrives with the state of a new tab
    open_tab(later, app, "Teach")
    app.waits.locator(
        "the stored name, as text, in a new tab's demo list",
        later.locator("td").filter(has_text=SHOWN).first,
        UI_REACTION_S,
    )
    assert later.evaluate("window.pwned") is None
    assert later.locator("iframe[srcdoc]").count() == 0 and later.locator("img[src=x]").count() == 0
    _choose(later, app, "Demo", SCRIPT_NAME)  # rename it back
    _text_field(later, "Demo name").fill("stack 1")
    later.get_by_role("button", name="Rename").click()
    app.waits.locator("the old name back", later.get_by_text("Renamed").first, UI_REACTION_S)
    assert not errors, errors
