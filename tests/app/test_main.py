"""The command line and the app assembly (server, session, UI) without a browser."""

import numpy as np
import pytest
from bounds import JOB_S

from app.teaching.main import build_app, main
from app.teaching.screenshot import free_port
from app.teaching.text import md


def test_help_exits_cleanly(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0
    assert "--data" in capsys.readouterr().out


def test_fresh_start_seeds_default_demos_then_restores(tmp_path):
    app = build_app(tmp_path, port=free_port(), start_loop=False)
    try:
        assert [d.name for d in app.session.demos] == ["stack 1", "stack 2", "stack 3"]
        app.session.rename_demo(app.session.demos[0].uid, "mine")
    finally:
        app.stop()
    app = build_app(tmp_path, port=free_port(), start_loop=False)  # restart: nothing re-seeded
    try:
        assert [d.name for d in app.session.demos] == ["mine", "stack 2", "stack 3"]
        assert len(list(tmp_path.glob("*.json"))) == 3
    finally:
        app.stop()


def test_train_with_no_demo_in_the_running_app(tmp_path):
    app = build_app(tmp_path, port=free_port(), seed_defaults=False, start_loop=False)
    try:
        n = app.session.train()
        assert n.level == "error" and "No demonstration" in n.text
        app.ui._slow_refresh(app.session.frame())
        assert "No demonstration" in app.ui.status_md.content
    finally:
        app.stop()


def test_corrupt_file_reported_in_the_gui(tmp_path):
    (tmp_path / "demo-0001.json").write_text("{broken")
    app = build_app(tmp_path, port=free_port(), start_loop=False)
    try:
        app.ui._slow_refresh(app.session.frame())
        assert "unreadable" in app.ui.status_md.content
        assert md("demo-0001.json") in app.ui.log_md.content  # escaped: user text is never markup
        assert (tmp_path / "demo-0001.json").read_text() == "{broken"
        assert app.session.demos == []  # not seeded over: the folder was not empty
    finally:
        app.stop()


def test_status_file_reports_state_and_goes_away(tmp_path):
    import json

    status = tmp_path / "status.json"
    app = build_app(tmp_path / "data", port=free_port(), start_loop=False, status_path=status)
    try:
        doc = json.loads(status.read_text())
        assert doc["format"] == 1 and doc["url"] == app.url
        assert doc["mode"] == "idle" and doc["demos"] == doc["visible_demos"] == 3
        assert doc["skill_trained"] is False and doc["clients"] == 0 and len(doc["hand_position"]) == 3
        app.session.set_hidden(app.session.demos[0].uid, True)
        app.status_file.write_once()
        doc = json.loads(status.read_text())
        assert doc["visible_demos"] == 2 and doc["notice"]["text"].startswith("Hid")
        # The hand's handle is where the user put it; the hand (no loop running here) has not moved.
        p, q = app.session.hand_pose()
        assert app.session.set_handle(p + [0.0, 0.05, 0.0], q) is None  # accepted
        app.status_file.write_once()
        doc = json.loads(status.read_text())
        assert np.allclose(doc["handle_position"], p + [0.0, 0.05, 0.0]) and np.allclose(doc["hand_position"], p)
    finally:
        app.stop()
    assert not status.exists()


def test_the_drilling_task_has_its_own_scene_and_demos(tmp_path, capsys):
    from app.robot import DRILL_GOAL_P

    app = build_app(tmp_path, port=free_port(), start_loop=False, task="drill")
    try:
        demos = app.session.demos
        assert [d.name for d in demos] == ["drill 1", "drill 2", "drill 3"]
        assert all(abs(d.p[-1] - DRILL_GOAL_P).max() < 0.003 for d in demos)
        assert "drilling" in app.session.notices[-1].text
        assert app.session.sim.sim.scene == "drill"
        p, _ = app.session.sim.ee_pose()
        assert abs(p - demos[0].p[0]).max() < 0.15  # the hand starts at the container
    finally:
        app.stop()
    with pytest.raises(SystemExit):
        main(["--task", "welding"])
    assert "invalid choice" in capsys.readouterr().err


def test_a_trained_skill_is_back_after_a_restart_and_managed_in_the_gui(tmp_path):
    app = build_app(tmp_path, port=free_port(), start_loop=False)
    try:
        app.session.auto_play = False
        assert app.session.train().ok
        assert app.session.job.wait(JOB_S) and app.session.job.status == "done", app.session.job.message
        assert app.session.skill_saved
    finally:
        app.stop()
    app = build_app(tmp_path, port=free_port(), start_loop=False)  # restart
    try:
        s, ui = app.session, app.ui
        assert s.skill is not None and s.skill_record.name == "skill 1"
        assert "press Play" in s.status and app.status()["skill"] == "skill 1"
        ui._slow_refresh(s.frame())
        assert "Trained:" in ui.report_md.content and ui.skill_dd.value == "skill 1 (in use)"
        assert ui.skill_name.value == "skill 1"
        ui.skill_name.value = "<b>stack</b>"
        assert ui.skill_action("Save as").ok
        ui._slow_refresh(s.frame())
        assert list(ui.skill_dd.options) == ["skill 1", "<b>stack</b> (in use)"]
        assert md("<b>stack</b>") in ui.report_md.content  # escaped: user text is never markup
        ui.skill_dd.value = "skill 1"
        assert ui.skill_name.value == "skill 1"
        assert ui.skill_action("Load").ok and s.skill_record.name == "skill 1"
        ui.skill_name.value = "first"
        assert ui.skill_action("Rename").ok
        ui._slow_refresh(s.frame())
        assert ui.skill_dd.value == "first (in use)"
        ui.skill_dd.value = "<b>stack</b>"
        ui.skill_name.value = "stack"
        assert ui.skill_action("Rename").ok
        ui._slow_refresh(s.frame())
        assert ui.skill_dd.value == "stack"  # still the chosen one under its new label
        assert ui.skill_action("Delete").ok
        ui._slow_refresh(s.frame())
        assert list(ui.skill_dd.options) == ["first (in use)"]
        assert s.play().ok
    finally:
        app.stop()  # waits for the path drawn in the background
