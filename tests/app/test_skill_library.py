"""The skill library on its own: a skill store in a folder, a lock, a message log and a goal, no session."""

from __future__ import annotations

import errno
import threading

import numpy as np
import pytest
from fakes import FakeSkill

from app.teaching.modes import SkillGoal
from app.teaching.notices import MessageLog, Notice
from app.teaching.skill_library import SkillLibrary
from app.teaching.skills import SkillStore
from app.teaching.storage import Demo
from app.teaching.training import TrainingJob


def _demo(name="d", shift=0.0, n=20):
    t = np.linspace(0.0, 1.0, n)
    p = np.stack([0.4 + 0.1 * t + shift, 0.0 * t, 0.3 - 0.1 * t], axis=1)
    q = np.tile([0.0, 1.0, 0.0, 0.0], (n, 1))
    return Demo(name, t, p, q, uid=f"demo-{name}")


class Host:
    """What a session gives the library: the calls it makes, in order."""

    def __init__(self) -> None:
        self.calls: list[str] = []
        #: the goal of the skill in memory, shared with the library
        self.goal = SkillGoal()

    def release(self) -> None:
        self.calls.append("release")

    def on_loaded(self, record) -> None:
        self.calls.append(f"loaded {record.name}")


def _library(folder, host: Host) -> SkillLibrary:
    store = SkillStore(folder / "skills", loader=FakeSkill.load)
    return SkillLibrary(
        store, threading.RLock(), MessageLog(), host.goal, release=host.release, on_loaded=host.on_loaded
    )


def _train(lib: SkillLibrary, *demos: Demo):
    """Train the fake learner on ``demos``, use the skill and write its files, as a session does."""
    job = TrainingJob(list(demos) or [_demo()], skill_factory=lambda **p: FakeSkill(**p)).run()
    assert job.status == "done", job.message
    model, record = lib.use_trained(job, job.demos)
    return lib.save_files(model, record, replaces=record)


@pytest.fixture
def host():
    return Host()


@pytest.fixture
def lib(tmp_path, host):
    library = _library(tmp_path, host)
    assert library.reload(may_use=lambda: True) == []
    return library


def test_a_trained_skill_is_in_memory_saved_and_used_again_on_reload(lib, host, tmp_path):
    notice = _train(lib, _demo("a"), _demo("b", shift=0.01))
    assert notice.level == "success" and "it is loaded on start" in notice.text
    assert lib.saved and lib.record.name == "skill 1" and lib.records == [lib.record]
    assert lib.report["n_demos"] == 2 and lib.demos_prepared is not None
    assert lib.store.active()[0] == lib.record.uid
    assert host.calls == []  # a trained skill replaces nothing that plays, and keeps its own parameters
    again_host = Host()
    again = _library(tmp_path, again_host)
    assert again.reload(may_use=lambda: True) == []
    assert again.record.uid == lib.record.uid and again.record.demo_uids == ["demo-a", "demo-b"]
    assert again_host.calls == ["loaded skill 1"] and again.demos_prepared is not None
    np.testing.assert_allclose(again.skill.goal_position, lib.skill.goal_position)


def test_reload_lists_the_skills_but_leaves_memory_alone_when_it_may_not_use_one(lib, tmp_path):
    _train(lib)
    host = Host()
    again = _library(tmp_path, host)
    again.reload(may_use=lambda: False)
    assert [r.name for r in again.records] == ["skill 1"] and again.skill is None and host.calls == []


def test_the_files_get_the_learned_goal_not_the_one_the_user_moved_it_to(lib, host):
    _train(lib)
    learned = lib.skill.goal_position.copy()
    moved = learned + [0.0, 0.05, 0.0]
    host.goal.choose(moved, lib.skill.goal_orientation, lib.skill)
    notice = lib.save("moved goal")
    assert notice.level == "success" and lib.record.name == "moved goal"
    np.testing.assert_allclose(lib.skill.goal_position, moved)  # the skill in memory keeps the user's goal
    np.testing.assert_allclose(lib.store.read_model(lib.record.uid).goal_position, learned)


def test_a_skill_whose_files_cannot_be_written_stays_in_memory_until_save_as(lib, monkeypatch):
    def full(skill, record):
        raise OSError(errno.ENOSPC, "disk full")

    add = lib.store.add
    monkeypatch.setattr(lib.store, "add", full)
    notice = _train(lib)
    assert notice.level == "error" and "press Save as" in notice.text
    assert lib.skill is not None and not lib.saved and lib.records == []
    monkeypatch.setattr(lib.store, "add", add)
    assert lib.save().level == "success" and lib.saved and lib.record.name == "skill 1"


def test_a_write_that_ends_after_another_skill_came_leaves_that_one_in_memory(lib):
    job = TrainingJob([_demo()], skill_factory=lambda **p: FakeSkill(**p)).run()
    model, first = lib.use_trained(job, job.demos)
    _, second = lib.use_trained(job, job.demos)  # another training ended before these files were written
    notice = lib.save_files(model, first, replaces=first)
    assert notice.level == "success" and "loaded on start" not in notice.text
    assert lib.record is second and not lib.saved and lib.store.active()[0] is None
    assert len(lib.records) == 1


def test_load_asks_the_refusal_and_releases_the_skill_in_memory_first(lib, host):
    _train(lib)
    first = lib.record
    lib.save("second")
    host.calls.clear()
    refused = Notice("warning", "Not now")
    assert lib.load(first.uid, refusal=lambda: refused) is refused
    assert lib.record.name == "second" and host.calls == []
    notice = lib.load(first.uid, refusal=lambda: None)
    assert notice.level == "success" and notice.text == "Loaded the skill 'skill 1': press Play"
    assert host.calls == ["release", "loaded skill 1"] and lib.record is first
    assert lib.store.active()[0] == first.uid
    assert lib.load("skill-9999", refusal=lambda: None).text == "No such skill (was it deleted in another tab?)"


def test_rename_keeps_names_unique_and_renames_the_skill_in_memory(lib):
    _train(lib)
    lib.save("other")
    other = lib.record
    assert lib.rename(other.uid, "skill 1").level == "success"
    assert lib.record.uid == other.uid and lib.record.name != "skill 1"
    assert sorted(r.name for r in lib.records) == sorted(["skill 1", lib.record.name])
    assert lib.rename(other.uid, lib.record.name).text.startswith("The skill is already named")
    assert lib.rename(other.uid, "  ").level == "warning"


def test_delete_unloads_only_the_skill_in_memory(lib, host):
    _train(lib)
    first = lib.record
    lib.save("second")
    second = lib.record
    notice = lib.delete(first.uid)
    assert notice.level == "info" and "unloaded" not in notice.text and host.calls == []
    assert lib.records == [second] and lib.record is second
    notice = lib.delete(second.uid)
    assert "it was in use and is unloaded" in notice.text and host.calls == ["release"]
    assert lib.skill is None and lib.record is None and lib.report == {} and lib.demos_prepared is None
    assert host.goal.learned is None and lib.store.active()[0] is None
    assert lib.delete(second.uid).level == "error"
