"""The demo library on its own: a store, a lock and a message log, no session."""

import threading

import numpy as np
import pytest

from app.teaching.demos import DemoLibrary
from app.teaching.notices import MessageLog
from app.teaching.storage import Demo, DemoStore, bundle_to_bytes


def _demo(name="d", shift=0.0, n=20):
    t = np.linspace(0.0, 1.0, n)
    p = np.stack([0.4 + 0.1 * t + shift, 0.0 * t, 0.3 - 0.1 * t], axis=1)
    q = np.tile([0.0, 1.0, 0.0, 0.0], (n, 1))
    return Demo(name, t, p, q)


@pytest.fixture
def lib(tmp_path):
    library = DemoLibrary(DemoStore(tmp_path), threading.RLock(), MessageLog())
    library.reload()
    return library


def test_add_keeps_names_unique_and_writes_files(lib):
    a, b = lib.add(_demo("x")), lib.add(_demo("x"))
    assert a.name == "x" and b.name != "x"
    assert len(list(lib.store.folder.glob("*.json"))) == 2
    assert lib.get(a.uid) == a and lib.get("nope") is None


def test_hide_rename_and_put_aside_change_the_files(lib, tmp_path):
    a, b = lib.add(_demo("a")), lib.add(_demo("b"))
    assert lib.set_hidden(a.uid, True).text == "Hid 'a'"
    assert [d.name for d in lib.visible()] == ["b"]
    assert lib.rename(b.uid, "a").ok and lib.get(b.uid).name != "a"  # unique
    assert lib.put_aside().ok and lib.visible() == []
    again = DemoLibrary(DemoStore(tmp_path), threading.RLock(), MessageLog())
    again.reload()
    assert all(d.hidden for d in again.demos)


def test_delete_and_undo(lib):
    a = lib.add(_demo("a"))
    notice = lib.delete(a.uid)
    assert notice.ok and lib.demos == [] and lib.deleted
    assert lib.undo_delete().text == "Brought back 'a'" and [d.name for d in lib.demos] == ["a"]
    assert not lib.deleted and lib.undo_delete().text == "Nothing to undo"
    assert lib.delete("gone").level == "error"


def test_a_recording_that_cannot_be_written_stays_in_memory(lib, monkeypatch):
    def full(demo):
        raise OSError("disk full")

    monkeypatch.setattr(lib.store, "add", full)
    notice = lib.add_recording(_demo("r"))
    assert notice.level == "error" and "kept in memory" in notice.text
    (kept,) = lib.demos
    assert kept.uid in lib.unsaved
    assert lib.as_saved_in_skill([kept])[0].uid == ""
    monkeypatch.undo()
    assert lib.save_unsaved().level == "success" and not lib.unsaved
    assert lib.demos[0].uid and lib.demos[0].uid in {p.stem for p in lib.store.folder.glob("*.json")}


def test_import_export_round_trip(lib):
    lib.add(_demo("a"))
    lib.add(_demo("b", shift=0.05))
    data = lib.export_bytes()
    assert lib.import_bytes("bundle.json", data).level == "success"
    assert len(lib.demos) == 4
    assert lib.import_bytes("junk.json", b"not json").level == "error" and len(lib.demos) == 4
    assert bundle_to_bytes(lib.demos[:2]) == data


def test_every_change_raises_the_revision(tmp_path):
    log = MessageLog()
    lib = DemoLibrary(DemoStore(tmp_path), threading.RLock(), log)
    before = log.revision
    d = lib.add(_demo("a"))
    assert log.revision > before
    before = log.revision
    lib.set_hidden(d.uid, True)
    assert log.revision > before and log.status == "Hid 'a'"
