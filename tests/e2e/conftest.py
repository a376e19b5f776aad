"""Fixtures of the browser tests (see :mod:`harness`): the app in its own process, Chromium."""

from __future__ import annotations

import os
from collections.abc import Iterator
from typing import Any

import pytest
from harness import AppProcess, sync_api

from app.screenshot import CHROMIUM, CHROMIUM_ARGS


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
