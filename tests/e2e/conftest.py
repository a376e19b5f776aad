"""Fixtures of the browser tests (see :mod:`harness`): the app in its own process, Chromium."""

from __future__ import annotations

import os
from collections.abc import Iterator
from typing import Any

import pytest
from harness import ACTION_S, AppProcess, sync_api

from app.teaching.screenshot import CHROMIUM, CHROMIUM_ARGS


@pytest.fixture(scope="module")
def app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[AppProcess]:
    """A fresh app on its embedded default demos."""
    work = tmp_path_factory.mktemp("app")
    proc = AppProcess(work / "data", work)
    try:
        proc.url = proc.wait_ready()
        yield proc
    finally:
        proc.stop()
        if os.environ.get("SDSRM_E2E_TIMINGS"):
            proc.waits.append_to(os.environ["SDSRM_E2E_TIMINGS"])


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    """Debian's headless Chromium, driven by playwright."""
    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture()
def open_page(browser: Any) -> Iterator[Any]:
    """``open_page(viewport)``: a new tab with bounded actions, closed after the test whatever happens."""
    pages: list[Any] = []

    def open_one(viewport: dict[str, int]) -> Any:
        page = browser.new_page(viewport=viewport)
        page.set_default_timeout(ACTION_S * 1000.0)
        pages.append(page)
        return page

    yield open_one
    for page in pages:
        page.close()
