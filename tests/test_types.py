"""The library type-checks: ``mypy`` (configured in ``pyproject.toml``) finds nothing in ``sdsrm/``."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_mypy_finds_no_errors_in_the_library(monkeypatch: pytest.MonkeyPatch) -> None:
    api = pytest.importorskip("mypy.api", reason="mypy is not installed (pip install -e '.[test]')")
    monkeypatch.chdir(ROOT)  # mypy reads [tool.mypy] from the pyproject.toml it is run beside
    report, errors, status = api.run(["--config-file", str(ROOT / "pyproject.toml"), "--no-incremental", "sdsrm"])
    found = [line for line in report.splitlines() if ": error:" in line]
    assert status == 0 and not found, "mypy found errors in sdsrm/:\n" + "\n".join(found or [report, errors])
