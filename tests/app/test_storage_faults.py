"""Demo files under failing disks: nothing stored is lost, nothing half-written is left, and a
recording that could not be written stays in memory until it can be.

Faults are injected where a real write fails: ``os.write`` (a full disk, part way), ``os.fsync``
(an I/O error), ``os.link`` / ``os.replace`` (a crash between the temporary write and the
rename), and a read-only folder.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

import numpy as np
import pytest
from fakes import FakeSim, FakeSkill
from test_session import record

from app.teaching.session import Session
from app.teaching.storage import DemoStore


def _fail(name: str):
    def fail(*args, **kwargs):
        raise OSError(errno.EIO, f"injected failure in os.{name}")

    return fail


def _enospc(*args, **kwargs):
    raise OSError(errno.ENOSPC, "No space left on device")


#: fault -> (function patched, its replacement, whether a rename fails, whether a new demo fails):
#: a rename rewrites through os.replace, a new demo is created through os.link.
FAULTS = {
    "fsync": ("fsync", _fail("fsync"), True, True),
    "link (crash before the name exists)": ("link", _fail("link"), False, True),
    "replace (crash before the rename)": ("replace", _fail("replace"), True, False),
    "write (disk full)": ("write", _enospc, True, True),
}


def _files(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` (temporary ones included) with its bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def _session(tmp_path: Path) -> Session:
    return Session(DemoStore(tmp_path), FakeSim(), skill_factory=lambda **p: FakeSkill(**p))


@pytest.mark.parametrize("fault", list(FAULTS))
def test_failed_writes_keep_every_file_and_leave_no_temporary(tmp_path, monkeypatch, fault):
    s = _session(tmp_path)
    assert record(s).ok
    stored = s.demos[0]
    before = _files(tmp_path)
    name, fn, rename_fails, add_fails = FAULTS[fault]
    with monkeypatch.context() as m:
        m.setattr(os, name, fn)
        renamed = s.rename_demo(stored.uid, "renamed")
        recorded = record(s, delta=(0.0, 0.1, 0.0))
    assert (renamed.level == "error") == rename_fails, renamed.text
    if rename_fails:
        assert s.demo(stored.uid).name == stored.name
    assert (recorded.level == "error") == add_fails, recorded.text
    after = _files(tmp_path)
    if rename_fails:
        assert all(after.get(path) == data for path, data in before.items())  # every stored byte is there
    assert not [p for p in after if p.startswith(".") or ".tmp" in p], after  # no temporary file
    if not add_fails:
        return
    assert "kept in memory" in recorded.text
    # The recording stayed in memory and is saved once the disk works again.
    unsaved = [d for d in s.demos if d.uid in s.unsaved]
    assert len(unsaved) == 1 and unsaved[0].n_samples > 10
    assert s.save_unsaved().level == "success"
    assert not s.unsaved
    again = _session(tmp_path)  # after a restart both demos are there, times exact
    assert len(again.demos) == 2
    np.testing.assert_array_equal(again.demos[-1].t, unsaved[0].t)


def test_read_only_folder_keeps_the_recording(tmp_path):
    if os.geteuid() == 0:
        pytest.skip("root writes into read-only folders; the injected faults above cover this")
    s = _session(tmp_path)
    tmp_path.chmod(0o500)
    try:
        n = record(s)
        assert n.level == "error" and "kept in memory" in n.text
    finally:
        tmp_path.chmod(0o700)
    assert s.save_unsaved().level == "success"


def test_unsaved_demos_can_be_renamed_hidden_and_deleted(tmp_path, monkeypatch):
    s = _session(tmp_path)
    with monkeypatch.context() as m:
        m.setattr(os, "fsync", _fail("fsync"))
        assert "kept in memory" in record(s).text
        assert "kept in memory" in record(s, delta=(0.0, 0.1, 0.0)).text
    a, b = s.demos
    assert a.uid != b.uid and a.uid in s.unsaved and b.uid in s.unsaved
    assert s.rename_demo(a.uid, "mine").ok and s.demo(a.uid).name == "mine"
    assert s.set_hidden(b.uid, True).ok
    assert "never saved" in s.delete_demo(b.uid).text
    assert s.save_unsaved().ok
    again = _session(tmp_path)
    assert [d.name for d in again.demos] == ["mine"]


def test_times_survive_the_file_exactly(tmp_path):
    """Samples closer than a microsecond stay strictly increasing after a restart."""
    s = _session(tmp_path)
    from app.teaching.storage import Demo

    t = 1000.0 + np.arange(50) * 4e-7
    demo = Demo("dense", t, np.linspace([0.3, 0, 0.4], [0.5, 0.1, 0.3], 50), np.tile([1.0, 0, 0, 0], (50, 1)))
    s.add_demo(demo)
    again = _session(tmp_path)
    np.testing.assert_array_equal(again.demos[0].t, t)
