"""What the browser tests share: the app as its own process, bounded waits, the browser driver.

The app runs as a user starts it, ``sdsrm-app --port P --data DIR --status FILE``, in a process
of its own, so the viser server and the simulation thread never compete with playwright's
driver for one interpreter. The tests look at the page as a user does; where they need the
app's state (has the hand moved?) they read the status file the app keeps (:mod:`app.teaching.status`).

Every wait is on a condition, bounded, and named; its duration is recorded. With
``SDSRM_E2E_TIMINGS=FILE`` set, each test run appends ``{"wait": name, "seconds": s}`` lines to
``FILE`` (``python tests/e2e/timings.py FILE`` summarises them).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from app.teaching.screenshot import free_port

try:
    from playwright import sync_api
except ImportError:  # the test modules skip themselves and say why (require_browser)
    sync_api = None

#: Upper bounds of the waits, generous for a loaded 2-core machine; a wait ends as soon as its
#: condition holds, so these cost nothing when the machine is fast.
APP_START_S = 120.0
PAGE_READY_S = 120.0
CANVAS_DRAWN_S = 90.0
TRAINED_S = 90.0
ROBOT_MOVES_S = 90.0
UI_REACTION_S = 45.0
#: Bound on one click or fill: a page busy with software WebGL can take long to respond.
ACTION_S = 90.0


def require_browser() -> None:
    """Skip the calling test module, saying why, without Chromium, playwright or the learner."""
    from app.teaching.screenshot import CHROMIUM

    if not os.path.exists(CHROMIUM):
        pytest.skip(
            f"{CHROMIUM} is not installed (apt-get install -y chromium); browser tests skipped",
            allow_module_level=True,
        )
    pytest.importorskip("playwright.sync_api", reason="pip playwright is not installed")
    pytest.importorskip("sdsrm.skill", reason="the learner sdsrm.skill is not available")


def _app_command() -> list[str]:
    """``sdsrm-app`` of the interpreter running the tests (the console script a user runs)."""
    script = Path(sys.executable).with_name("sdsrm-app")
    if script.exists():
        return [str(script)]
    found = shutil.which("sdsrm-app")
    if found:
        return [found]
    return [sys.executable, "-m", "app"]


class Waits:
    """Bounded waits on conditions, each named and timed."""

    def __init__(self, describe: Callable[[], str] = lambda: "") -> None:
        self.describe = describe
        self.records: list[tuple[str, float]] = []

    def until(self, what: str, cond: Callable[[], Any], timeout: float, *, poll: float = 0.1) -> Any:
        """Poll ``cond()`` until it returns something truthy (returned); fail after ``timeout`` s."""
        t0 = time.monotonic()
        while True:
            value = cond()
            if value:
                self.records.append((what, time.monotonic() - t0))
                return value
            if time.monotonic() - t0 > timeout:
                raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}{self.describe()}")
            time.sleep(poll)

    def append_to(self, path: str | os.PathLike[str]) -> None:
        """Append the recorded waits to ``path`` as JSON lines ``{"wait": ..., "seconds": ...}``."""
        with open(path, "a", encoding="utf-8") as f:
            for what, seconds in self.records:
                f.write(json.dumps({"wait": what, "seconds": round(seconds, 3)}) + "\n")

    def locator(self, what: str, locator: Any, timeout: float) -> None:
        """Wait until a playwright locator is visible (playwright polls the page itself)."""
        t0 = time.monotonic()
        try:
            locator.wait_for(state="visible", timeout=timeout * 1000.0)
        except sync_api.TimeoutError:
            raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}{self.describe()}") from None
        self.records.append((what, time.monotonic() - t0))


class AppProcess:
    """``sdsrm-app`` started in a process of its own, watched through its status file."""

    def __init__(self, data: Path, workdir: Path) -> None:
        self.data = data
        self.workdir = workdir
        self.status_path = workdir / "status.json"
        self.log_path = workdir / "app.log"
        self.port = free_port()
        self.waits = Waits(self.describe)
        self._start()

    def _start(self) -> None:
        self._log = open(self.log_path, "ab")  # noqa: SIM115 - closed in stop()
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        self.proc = subprocess.Popen(
            [*_app_command(), "--port", str(self.port), "--data", str(self.data), "--status", str(self.status_path)],
            stdout=self._log,
            stderr=subprocess.STDOUT,
            env=env,
            cwd=self.workdir,
        )

    def restart(self, down_s: float) -> str:
        """Stop the app, leave it down for ``down_s`` seconds (a slow restart), start it again on
        the same port and data folder; returns its URL once it is ready."""
        self.stop()
        time.sleep(down_s)  # the scenario itself: the server is away this long
        self._start()
        return self.wait_ready()

    def status(self) -> dict[str, Any] | None:
        """The app's last published status, or None before the first one."""
        try:
            return json.loads(self.status_path.read_text())
        except (FileNotFoundError, json.JSONDecodeError):
            return None

    def describe(self) -> str:
        """What a failed wait prints: the app's last status and the end of its log."""
        log = self.log_path.read_text(errors="replace")[-2000:] if self.log_path.exists() else ""
        alive = "running" if self.proc.poll() is None else f"exited with {self.proc.returncode}"
        return f"\napp {alive}; last status: {self.status()}\napp log (end):\n{log}"

    def wait_ready(self) -> str:
        """Wait until the app publishes its status; returns its URL."""

        def ready() -> Any:
            if self.proc.poll() is not None:
                raise AssertionError(f"sdsrm-app exited before it was ready{self.describe()}")
            st = self.status()
            return st and st.get("url")

        return self.waits.until("the app to start", ready, APP_START_S)

    def stop(self) -> None:
        """Stop the app as Ctrl+C would; kill it if it does not stop."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._log.close()


def open_app_page(
    open_page: Callable[[dict[str, int]], Any], app: AppProcess, errors: list[str], viewport: dict[str, int]
) -> Any:
    """A new tab on the app, its page errors collected in ``errors``, once its Play button shows."""
    page = open_page(viewport)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(app.url)
    app.waits.locator("the Play button", page.get_by_role("button", name="Play"), PAGE_READY_S)
    return page


def open_tab(page: Any, app: AppProcess, name: str) -> None:
    """Open the panel's tab ``name`` (Play, Teach, Train, Plots, Learn) and wait until it is selected."""
    page.get_by_role("tab", name=name).click()
    app.waits.locator(f"the {name} tab open", page.get_by_role("tab", name=name, selected=True), UI_REACTION_S)
