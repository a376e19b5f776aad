"""End to end in headless Chromium: the page loads, the robot is drawn, Train then Play work.

Runs the app in-process on a free port with a temporary copy of the default demos and drives
Debian's ``/usr/bin/chromium`` with pip ``playwright`` (never ``playwright install``).
"""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

from app.screenshot import CHROMIUM, CHROMIUM_ARGS, canvas_is_drawn, free_port

pytestmark = pytest.mark.browser

if not os.path.exists(CHROMIUM):
    pytest.skip(f"{CHROMIUM} is not installed (apt-get install -y chromium); browser tests skipped",
                allow_module_level=True)
sync_api = pytest.importorskip("playwright.sync_api", reason="pip playwright is not installed")
pytest.importorskip("sdsrm.skill", reason="the learner sdsrm.skill is not available")


def _wait(cond, timeout: float, what: str) -> None:
    t0 = time.time()
    while not cond():
        if time.time() - t0 > timeout:
            raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")
        time.sleep(0.05)


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    from app.main import build_app

    a = build_app(tmp_path_factory.mktemp("data"), port=free_port())
    yield a
    a.stop()


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield b
        b.close()


def test_load_train_play(app, browser, tmp_path):
    page = browser.new_page(viewport={"width": 960, "height": 640})  # software WebGL: keep it small
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(app.url)
    train = page.get_by_role("button", name="Train")
    train.wait_for(timeout=60_000)
    page.get_by_text("Status:").first.wait_for(timeout=10_000)

    # The robot is drawn: the canvas is not blank (wait for the meshes).
    canvas = page.locator("canvas").first
    t0 = time.time()
    while True:
        png = canvas.screenshot()
        if canvas_is_drawn(png) or time.time() - t0 > 40:
            break
        time.sleep(1.0)
    (tmp_path / "loaded.png").write_bytes(png)
    assert canvas_is_drawn(png), "the 3-D canvas stayed blank"

    s = app.session
    assert len(s.demos) == 3 and s.skill is None
    s.auto_play = False  # press Play ourselves
    page.get_by_role("button", name="Train").click()
    _wait(lambda: s.skill is not None, 30, "training to end")
    page.get_by_text("Trained:").first.wait_for(timeout=10_000)

    p_before = s.sim.ee_pose()[0]
    page.get_by_role("button", name="Play").click()
    _wait(lambda: s.mode == "playing", 10, "the playback to start")
    page.get_by_text("Mode: playing").first.wait_for(timeout=10_000)
    # Generous: CI's 2 cores also run Chromium's software WebGL. Speed is measured by app.bench.
    _wait(lambda: np.linalg.norm(s.sim.ee_pose()[0] - p_before) > 0.05, 60, "the robot to move")
    assert s.measured_frame_rate() > 0
    page.get_by_role("button", name="Stop").click()
    _wait(lambda: s.mode == "idle", 10, "the playback to stop")
    assert not errors, errors
    page.close()


def test_two_tabs_and_bad_train(app, browser):
    # Software WebGL on a small CI machine: small tabs, so that two of them render in time.
    pages = [browser.new_page(viewport={"width": 900, "height": 600}) for _ in range(2)]
    for p in pages:
        p.goto(app.url)
        p.get_by_role("button", name="Train").wait_for(timeout=90_000)
    s = app.session
    # Hide every demo from tab 1, press Train in tab 2: a clear message, nothing lost.
    for d in list(s.demos):
        s.set_hidden(d.uid, True)
    pages[1].get_by_role("button", name="Train").click()
    pages[0].get_by_text("No demonstration to train on").first.wait_for(timeout=10_000)
    for d in list(s.demos):
        s.set_hidden(d.uid, False)
    assert len(s.demos) == 3
    for p in pages:
        p.close()
