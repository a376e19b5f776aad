"""Trained skills that survive a restart: saved after training, loaded on start, managed by name.

Most tests use the fake learner (its own ``save`` and ``load``, read through the store's loader);
one trains and reloads the real :class:`sdsrm.skill.PoseSkill`.
"""

from __future__ import annotations

import errno
import json
import os
from pathlib import Path

import numpy as np
import pytest
from bounds import JOB_S
from fakes import FakeSim, FakeSkill
from test_session import record

from app.teaching.session import Session
from app.teaching.skills import SkillRecord, SkillStore, parse_description
from app.teaching.storage import DemoStore
from app.teaching.training import default_skill_factory


def make_session(folder: Path, **kw) -> Session:
    kw.setdefault("skill_factory", lambda **p: FakeSkill(**p))
    kw.setdefault("auto_play", False)
    kw.setdefault("skill_store", SkillStore(folder / "skills", loader=FakeSkill.load))
    return Session(DemoStore(folder), FakeSim(), **kw)


def train(s: Session) -> None:
    assert s.train().ok
    assert s.job.wait(JOB_S) and s.job.status == "done", s.job.message


def skill_files(folder: Path) -> dict[str, bytes]:
    """Every file under ``skills/`` (temporary ones and the trash included) with its bytes."""
    root = folder / "skills"
    return {str(p.relative_to(root)): p.read_bytes() for p in root.rglob("*") if p.is_file()}


def _fail(*args, **kwargs):
    raise OSError(errno.EIO, "injected failure")


def test_a_trained_skill_is_saved_and_comes_back_after_a_restart(tmp_path):
    s = make_session(tmp_path)
    record(s)
    train(s)
    assert s.skill_saved and s.skill_record.name == "skill 1"
    uid = s.skill_record.uid
    assert s.notices[-1].level == "success" and "skill 1" in s.notices[-1].text
    assert {"skill-0001.npz", "skill-0001.json", "active.json"} <= set(skill_files(tmp_path))
    description = json.loads((tmp_path / "skills" / f"{uid}.json").read_text())
    assert description["format"] == "sdsrm-skill" and description["version"] == 1
    assert description["train_params"]["n_components"] == s.train_params["n_components"]
    assert [d["uid"] for d in description["demos"]] == [s.demos[0].uid]
    assert description["report"]["n_demos"] == 1

    again = make_session(tmp_path)  # a restart
    assert again.skill is not None and again.skill_record.uid == uid and again.skill_record.name == "skill 1"
    np.testing.assert_allclose(again.learned_goal[0], s.learned_goal[0])
    assert again.report["n_demos"] == 1 and again.skill_demos_prepared is not None
    assert again.play("current pose").ok and again.mode == "playing"  # no Train
    for _ in range(100):
        again.advance(0.02)
    assert np.linalg.norm(again.sim.ee_pose()[0] - again.learned_goal[0]) < 0.01


def test_a_skill_keeps_its_demos_and_its_learned_goal(tmp_path):
    s = make_session(tmp_path)
    record(s)
    demo = s.demos[0]
    moved = demo.p[-1] + np.array([0.0, 0.05, 0.0])
    s.set_goal(moved, demo.q[-1])  # a goal moved before training is applied to the skill in memory...
    train(s)
    np.testing.assert_allclose(s.skill.goal_position, moved)
    assert s.delete_demo(demo.uid).ok
    again = make_session(tmp_path)
    assert again.demos == []
    kept = again.skill_record.demos
    assert [d.uid for d in kept] == [demo.uid] and again.skill_record.demo_uids == [demo.uid]
    np.testing.assert_array_equal(kept[0].t, demo.t)
    # ...but the file keeps the demonstrated goal.
    np.testing.assert_allclose(again.skill.goal_position, s.learned_goal[0])
    assert not np.allclose(again.skill.goal_position, moved)


def test_several_skills_and_switching_between_them(tmp_path):
    s = make_session(tmp_path)
    record(s, delta=(0.1, 0.05, -0.1))
    train(s)
    first = s.skill_record
    record(s, delta=(-0.05, 0.1, 0.0))
    s.set_hidden(s.demos[0].uid, True)
    train(s)
    second = s.skill_record
    assert [r.name for r in s.skills()] == ["skill 1", "skill 2"] and first.uid != second.uid
    assert not np.allclose(first.demos[0].p[-1], second.demos[0].p[-1])
    assert s.play("current pose").ok
    n = s.load_skill(first.uid)
    assert n.ok, n.text
    assert s.mode == "idle" and s.playback is None  # loading stops the playback
    assert s.skill_record.uid == first.uid
    np.testing.assert_allclose(s.learned_goal[0], first.demos[0].p[-1], atol=1e-6)
    assert make_session(tmp_path).skill_record.uid == first.uid  # the active one comes back
    assert s.load_skill("skill-9999").level == "error"


def test_save_as_rename_and_delete(tmp_path):
    s = make_session(tmp_path)
    record(s)
    train(s)
    trained = s.skill_record
    assert s.save_skill("stacking").ok
    stacking = s.skill_record
    assert stacking.name == "stacking" and stacking.uid != trained.uid
    assert s.save_skill("stacking").ok and s.skill_record.name == "stacking (2)"  # names stay unique
    assert [r.name for r in s.skills()] == ["skill 1", "stacking", "stacking (2)"]

    assert s.rename_skill(trained.uid, "reach").ok
    assert s.rename_skill(stacking.uid, "reach").ok and s.skill_by_uid(stacking.uid).name == "reach (2)"
    assert [r.name for r in make_session(tmp_path).skills()] == ["reach", "reach (2)", "stacking (2)"]

    assert s.delete_skill(trained.uid).ok
    trash = tmp_path / "skills" / "trash"
    assert (trash / f"{trained.uid}.json").exists() and (trash / f"{trained.uid}.npz").exists()
    assert s.skill is not None  # another skill was in use
    in_use = s.skill_record.uid
    n = s.delete_skill(in_use)
    assert n.ok and "unloaded" in n.text and s.skill is None
    assert s.play().level == "warning"
    again = make_session(tmp_path)
    assert again.skill is None and [r.name for r in again.skills()] == ["reach (2)"]
    assert not [m for m in again.notices if m.level != "info"]
    # A new skill never takes the number of one in the trash.
    train(again)
    assert again.skill_record.uid not in {trained.uid, in_use, stacking.uid}


@pytest.mark.parametrize("bad", ["", "   ", "x" * 81, "evil\u202eexe", "bell\x07", 42])
def test_bad_names_are_refused_and_nothing_changes(tmp_path, bad):
    s = make_session(tmp_path)
    record(s)
    train(s)
    before = skill_files(tmp_path)
    assert s.save_skill(bad).level == "warning"
    assert s.rename_skill(s.skill_record.uid, bad).level == "warning"
    assert skill_files(tmp_path) == before and s.skill_record.name == "skill 1"


def test_a_bad_name_in_an_old_file_is_repaired_and_reported(tmp_path):
    s = make_session(tmp_path)
    record(s)
    train(s)
    path = tmp_path / "skills" / f"{s.skill_record.uid}.json"
    payload = json.loads(path.read_text())
    payload["name"] = "old\x07name"
    path.write_text(json.dumps(payload))
    before = path.read_bytes()
    again = make_session(tmp_path)
    assert again.skill_record.name == "old\ufffdname"
    assert any(path.name in n.text and "rename it" in n.text for n in again.notices if n.level == "warning")
    assert path.read_bytes() == before
    assert again.rename_skill(again.skill_record.uid, "fixed").ok
    assert json.loads(path.read_text())["name"] == "fixed"


def test_unreadable_skill_files_are_skipped_named_and_left_untouched(tmp_path):
    s = make_session(tmp_path)
    record(s)
    train(s)
    folder = tmp_path / "skills"
    uid = s.skill_record.uid
    (folder / "skill-0007.json").write_text("{not json")
    (folder / "skill-0007.npz").write_bytes(b"PK junk")
    (folder / f"{uid}.npz").write_bytes(b"not a model")  # the active skill's model
    before = skill_files(tmp_path)
    again = make_session(tmp_path)
    warnings = [n.text for n in again.notices if n.level == "warning"]
    assert any("skill-0007.json" in w and "untouched" in w for w in warnings), warnings
    assert any(f"{uid}.npz" in w and "untouched" in w for w in warnings), warnings
    assert again.skill is None and [r.uid for r in again.skills()] == [uid]
    n = again.load_skill(uid)
    assert n.level == "error" and f"{uid}.npz" in n.text
    assert skill_files(tmp_path) == before


@pytest.mark.parametrize("fault", ["fsync", "link", "replace", "write"])
def test_a_failing_write_keeps_the_skill_in_memory_and_every_file(tmp_path, monkeypatch, fault):
    s = make_session(tmp_path)
    record(s)
    train(s)
    saved = s.skill_record
    before = skill_files(tmp_path)
    with monkeypatch.context() as m:
        m.setattr(os, fault, _fail)
        train(s)
    told = s.notices[-1]
    assert told.level == "error" and "kept" in told.text and "Save as" in told.text, told.text
    assert s.skill is not None and not s.skill_saved and s.skill_record.name == "skill 2"
    after = skill_files(tmp_path)
    assert after == before  # byte for byte, and no temporary file
    assert s.skill_store.active()[0] == saved.uid  # a restart now would bring back the saved one
    assert s.play("current pose").ok  # the skill in memory works
    assert s.save_skill().ok and s.skill_saved  # Save as, once the disk works again
    assert make_session(tmp_path).skill_record.name == "skill 2"


def test_the_real_pose_skill_survives_a_restart(tmp_path):
    from app.teaching.main import default_demos
    from sdsrm.skill import PoseSkill

    demos = DemoStore(tmp_path)
    for d in default_demos():
        demos.add(d)
    s = Session(demos, FakeSim(), skill_factory=default_skill_factory, auto_play=False)
    train(s)
    assert s.skill_saved, s.notices[-1].text
    again = Session(DemoStore(tmp_path), FakeSim(), skill_factory=default_skill_factory)
    assert isinstance(again.skill, PoseSkill)
    np.testing.assert_allclose(again.skill.goal_position, s.skill.goal_position)
    p0, q0 = again.sim.ee_pose()
    a = s.skill.rollout(p0, q0, 20)
    b = again.skill.rollout(p0, q0, 20)
    np.testing.assert_allclose([d.p for d in b], [d.p for d in a], atol=1e-12)
    np.testing.assert_allclose([d.K_p for d in b], [d.K_p for d in a], atol=1e-9)
    assert again.play().ok
    for _ in range(20):
        again.advance(0.02)
    assert again.mode == "playing" and again.playback is not None


def test_description_round_trip_and_refusals():
    rec = SkillRecord(
        name="r",
        train_params={"n_components": np.int64(5), "gain": None},
        report={"nan": float("nan"), "arr": np.arange(3.0)},
        demos=[],
    )
    from app.teaching.skills import description_bytes

    back = parse_description(description_bytes(rec))
    assert back.train_params == {"n_components": 5, "gain": None}
    assert back.report == {"nan": None, "arr": [0.0, 1.0, 2.0]}
    for data in (
        b"[]",
        b'{"format": "sdsrm-skill", "version": 2, "name": "x"}',
        b'{"format": "sdsrm-skill", "version": 1, "name": "x", "demos": [{"t": [0]}]}',
        b'{"format": "sdsrm-demo", "version": 1}',
        b"\xff\xfe",
    ):
        with pytest.raises(ValueError):
            parse_description(data, filename="f.json")


# ----------------------------------------------------------------- format versions
def _v0_description() -> dict:
    """A skill description as written before descriptions carried a version."""
    demo = {
        "uid": "demo-0001",
        "format": "sdsrm-demo",
        "name": "d",
        "t": [0.0, 1.0],
        "p": [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]],
        "q": [[1.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]],
    }
    return {
        "format": "sdsrm-skill",
        "name": "old skill",
        "created": 1718000000.0,
        "train_params": {"n_components": 10},
        "report": {"train_time_s": 0.1},
        "demos": [demo],
    }


def test_a_description_of_version_0_loads():
    record = parse_description(json.dumps(_v0_description()).encode(), filename="skill-0001.json")
    assert (record.name, record.created, record.demo_uids) == ("old skill", 1718000000.0, ["demo-0001"])
    assert record.train_params == {"n_components": 10}


def test_a_description_of_a_newer_version_is_refused_naming_the_file_and_both_versions():
    data = json.dumps({**_v0_description(), "version": 2}).encode()
    with pytest.raises(
        ValueError, match=r"^skill-0001\.json has format version 2; this sdsrm reads version 1 and older"
    ):
        parse_description(data, filename="skill-0001.json")


def test_active_file_of_version_0_is_read_and_a_newer_one_ignored(tmp_path):
    store = SkillStore(tmp_path, loader=FakeSkill.load)
    (tmp_path / "active.json").write_text(json.dumps({"format": "sdsrm-active-skill", "uid": "skill-0003"}))
    assert store.active() == ("skill-0003", [])
    (tmp_path / "active.json").write_text(
        json.dumps({"format": "sdsrm-active-skill", "version": 2, "uid": "skill-0003"})
    )
    uid, problems = store.active()
    assert uid is None and len(problems) == 1
    assert "active.json has format version 2; this sdsrm reads version 1 and older" in problems[0]
