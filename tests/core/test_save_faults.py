"""Saves that fail part way never destroy the file they would replace, and leave nothing behind.

Faults are injected where a real save can fail: ``os.write`` (a full disk, after part of the
data), ``os.fsync`` (an I/O error), ``os.replace`` (a crash between the write and the rename),
and an exception while the archive is built; for :meth:`SDSRM.save` and :meth:`PoseSkill.save`.
"""

from __future__ import annotations

import errno
import os
from collections.abc import Callable
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import sdsrm.model
import sdsrm.skill
from sdsrm import SDSRM, fileio
from sdsrm.manifolds import UnitQuaternion
from sdsrm.skill import PoseSkill

from .conftest import synthetic_demos
from .test_skill import pose_demos

OLD = b"the previous model file, which must survive"


@cache
def quaternion_model() -> SDSRM:
    return SDSRM(UnitQuaternion(), 4).fit(synthetic_demos(UnitQuaternion(), n_demos=2, n_samples=30), 0.03)


@cache
def pose_skill() -> PoseSkill:
    ps, qs = pose_demos(n=2, length=30)
    return PoseSkill(n_components=3).fit(ps, qs, 0.02)


SAVERS: dict[str, Callable[[], SDSRM | PoseSkill]] = {"SDSRM": quaternion_model, "PoseSkill": pose_skill}


def _enospc_after(n_bytes: int) -> Callable[[int, bytes], int]:
    """An ``os.write`` that writes ``n_bytes`` in total, then fails as a full disk."""
    real = os.write
    budget = [n_bytes]

    def write(fd: int, data: bytes) -> int:
        if budget[0] <= 0:
            raise OSError(errno.ENOSPC, "No space left on device")
        done = real(fd, bytes(data[: budget[0]]))
        budget[0] -= done
        return done

    return write


def _raise(exc: BaseException) -> Callable[..., None]:
    def fail(*args: object, **kwargs: object) -> None:
        raise exc

    return fail


FAULTS: dict[str, Callable[[pytest.MonkeyPatch], type[BaseException]]] = {
    "fsync fails": lambda mp: (mp.setattr(os, "fsync", _raise(OSError(errno.EIO, "I/O error"))), OSError)[1],
    "crash before the rename": lambda mp: (mp.setattr(os, "replace", _raise(OSError(errno.EIO, "I/O error"))), OSError)[
        1
    ],
    "disk full at once": lambda mp: (mp.setattr(os, "write", _enospc_after(0)), OSError)[1],
    "disk full part way": lambda mp: (mp.setattr(os, "write", _enospc_after(1000)), OSError)[1],
    "interrupt mid-write": lambda mp: (mp.setattr(os, "write", _raise(KeyboardInterrupt())), KeyboardInterrupt)[1],
    "error while building the archive": lambda mp: _fail_building(mp),
}


def _fail_building(mp: pytest.MonkeyPatch) -> type[BaseException]:
    # the savers use the helper by the name they imported
    mp.setattr(sdsrm.model, "npz_bytes", _raise(RuntimeError("boom")))
    mp.setattr(sdsrm.skill, "npz_bytes", _raise(RuntimeError("boom")))
    return RuntimeError


def _files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


@pytest.mark.parametrize("saver", SAVERS)
@pytest.mark.parametrize("fault", FAULTS)
def test_a_failed_save_keeps_the_old_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, saver: str, fault: str
) -> None:
    obj = SAVERS[saver]()
    path = tmp_path / "skill.npz"
    path.write_bytes(OLD)
    expected = FAULTS[fault](monkeypatch)
    with pytest.raises(expected):
        obj.save(path)
    monkeypatch.undo()
    assert path.read_bytes() == OLD
    assert _files(tmp_path) == ["skill.npz"]
    # and the next save, without the fault, replaces it with a file that loads
    obj.save(path)
    assert _files(tmp_path) == ["skill.npz"]
    assert type(obj).load(path) is not None


@pytest.mark.parametrize("saver", SAVERS)
def test_a_save_into_a_new_name_that_fails_leaves_no_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, saver: str
) -> None:
    monkeypatch.setattr(os, "fsync", _raise(OSError(errno.EIO, "I/O error")))
    with pytest.raises(OSError):
        SAVERS[saver]().save(tmp_path / "new.npz")
    assert _files(tmp_path) == []


@pytest.mark.parametrize("saver", SAVERS)
def test_a_successful_save_replaces_the_file_whole(tmp_path: Path, saver: str) -> None:
    obj = SAVERS[saver]()
    path = tmp_path / "skill.npz"
    path.write_bytes(OLD)
    obj.save(path)
    reference = tmp_path / "reference.npz"
    obj.save(reference)
    assert path.read_bytes() == reference.read_bytes()  # deterministic, and complete
    assert _files(tmp_path) == ["reference.npz", "skill.npz"]


@settings(max_examples=25, deadline=None)
@given(budget=st.integers(min_value=0, max_value=40_000), fail_on=st.sampled_from(["write", "fsync", "replace"]))
def test_any_failure_point_keeps_the_old_file(
    tmp_path_factory: pytest.TempPathFactory, budget: int, fail_on: str
) -> None:
    folder = tmp_path_factory.mktemp("faults")
    path = folder / "skill.npz"
    path.write_bytes(OLD)
    patches = {
        "write": ("write", _enospc_after(budget)),
        "fsync": ("fsync", _raise(OSError(errno.EIO, "I/O error"))),
        "replace": ("replace", _raise(OSError(errno.EIO, "I/O error"))),
    }
    name, fake = patches[fail_on]
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(os, name, fake)
        try:
            pose_skill().save(path)
        except OSError:
            saved = False
        else:
            saved = True  # the budget covered the whole file
    if saved:
        assert PoseSkill.load(path) is not None
    else:
        assert path.read_bytes() == OLD
    assert _files(folder) == ["skill.npz"]


def test_exclusive_write_never_replaces(tmp_path: Path) -> None:
    path = tmp_path / "demo.json"
    path.write_bytes(OLD)
    with pytest.raises(FileExistsError):
        fileio.atomic_write_bytes(path, b"new", exclusive=True)
    assert path.read_bytes() == OLD and _files(tmp_path) == ["demo.json"]
    fileio.atomic_write_bytes(tmp_path / "other.json", b"new", exclusive=True)
    assert (tmp_path / "other.json").read_bytes() == b"new"


def test_saved_files_have_the_usual_permissions(tmp_path: Path) -> None:
    """Not the 0600 of a temporary file: what ``open`` would have created under this umask."""
    plain = tmp_path / "plain"
    plain.write_bytes(b"")
    quaternion_model().save(tmp_path / "model.npz")
    assert (tmp_path / "model.npz").stat().st_mode == plain.stat().st_mode


def test_save_writes_exactly_the_given_path(tmp_path: Path) -> None:
    """``np.savez`` appends ``.npz`` to a name without it; a save here writes what it was given."""
    quaternion_model().save(tmp_path / "model.bin")
    assert _files(tmp_path) == ["model.bin"]
    assert np.array_equal(SDSRM.load(tmp_path / "model.bin").goal, quaternion_model().goal)


def test_a_command_output_is_written_whole_or_not_at_all(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "new" / "folder" / "report.json"
    assert fileio.write_output(out, '{"rmse": 0.023}') == out  # folders created, text as UTF-8
    assert out.read_text() == '{"rmse": 0.023}'

    def full_disk(*args: object, **kwargs: object) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(fileio.os, "replace", full_disk)
    with pytest.raises(OSError, match="No space"):
        fileio.write_output(out, b"half a report")
    assert out.read_text() == '{"rmse": 0.023}'  # the old report is still whole
    assert [p.name for p in out.parent.iterdir()] == ["report.json"]  # no temporary file left
