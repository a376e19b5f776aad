"""What a teacher uses in front of a class: pause, goal presets and fields, undo, a new skill,
pauses cut from recordings, marks in the plots, one handle at a time, shortcuts."""

from __future__ import annotations

import numpy as np
import pytest
from bounds import JOB_S
from fakes import GOAL_P
from hypothesis import given, settings
from hypothesis import strategies as st
from test_session import make_session, record

from app.teaching.recorder import Recorder
from app.teaching.session import DEMONSTRATED_GOAL, Mark, demo_end_spread
from app.teaching.storage import Demo


def trained(tmp_path, **kw):
    s = make_session(tmp_path, auto_play=False, **kw)
    record(s)
    s.train()
    assert s.job.wait(JOB_S) and s.skill is not None
    return s


def test_pause_holds_the_hand_and_resume_goes_on_to_the_goal(tmp_path):
    s = trained(tmp_path)
    assert s.play("current pose").ok
    for _ in range(10):
        s.advance(0.02)
    assert s.pause().ok and s.paused
    held = s.hand_pose()[0]
    for _ in range(100):  # two simulated seconds
        s.advance(0.02)
    assert np.linalg.norm(s.hand_pose()[0] - held) < 0.01  # the hand stays (the fake lags 3 cm/s at most)
    assert not s.playback.converged
    assert s.toggle_play().ok and not s.paused  # space resumes
    for _ in range(400):
        s.advance(0.02)
    assert s.playback.converged
    assert np.linalg.norm(s.hand_pose()[0] - s.goal_p) < 0.005


def test_pause_resume_outside_a_playback_are_messages(tmp_path):
    s = make_session(tmp_path)
    assert "Nothing to pause" in s.pause().text
    assert "Nothing to resume" in s.resume().text


def test_toggle_play_plays_then_pauses(tmp_path):
    s = trained(tmp_path)
    assert s.toggle_play().ok and s.mode == "playing" and not s.paused
    s.advance(0.1)
    assert s.toggle_play().ok and s.paused


def test_the_pause_is_not_part_of_the_trace_time(tmp_path):
    s = trained(tmp_path)
    s.play("current pose")
    for _ in range(25):
        s.advance(0.02)
    s.pause()
    for _ in range(100):
        s.advance(0.02)
    s.resume()
    for _ in range(25):
        s.advance(0.02)
    t = s.trace_arrays()["t"]
    assert t[-1] == pytest.approx(1.0, abs=0.06)  # one second of motion, the two paused ones left out


def test_goal_presets_and_the_demonstrated_goal(tmp_path):
    moved = (GOAL_P + np.array([0.0, 0.05, 0.0]), np.array([1.0, 0.0, 0.0, 0.0]))
    s = trained(tmp_path, goal_presets={"moved rack": moved})
    assert s.goal_preset_names() == [DEMONSTRATED_GOAL, "moved rack"]
    assert s.use_goal_preset("moved rack").ok
    np.testing.assert_allclose(s.goal_p, moved[0])
    assert s.use_goal_preset(DEMONSTRATED_GOAL).ok
    np.testing.assert_allclose(s.goal_p, s.learned_goal[0])
    bad = s.use_goal_preset("<b>nowhere</b>")
    assert bad.level == "warning" and "Unknown goal" in bad.text


def test_a_bad_goal_preset_is_refused_at_start(tmp_path):
    with pytest.raises(ValueError, match="goal preset 'far'"):
        make_session(tmp_path, goal_presets={"far": (np.array([5.0, 0.0, 0.0]), np.array([1.0, 0, 0, 0]))})


def test_pushes_and_goal_changes_are_marked_for_the_plots(tmp_path):
    s = trained(tmp_path)
    s.play("current pose")
    for _ in range(20):
        s.advance(0.02)
    s.push(np.array([0.0, 20.0, 0.0]))
    for step in range(10):  # a drag: many small moves make one mark
        s.set_goal(s.goal_p + np.array([0.002, 0.0, 0.0]), s.goal_q)
        s.advance(0.02)
    marks = s.marks_copy()
    assert [m.kind for m in marks] == ["push", "goal"]
    assert marks[0].size == pytest.approx(20.0) and marks[0].t == pytest.approx(0.4, abs=0.05)
    assert marks[1].size == pytest.approx(0.02, abs=1e-9)
    s.stop()
    s.play("current pose")
    assert s.marks_copy() == []  # a new playback, new marks


def test_mark_series_shows_push_and_goal_steps():
    from app.teaching.ui.plots import mark_series

    t = np.linspace(0.0, 4.0, 41)
    push, goal = mark_series(t, [Mark(1.0, "push", 30.0), Mark(2.0, "goal", 0.05)], 0.5)
    assert push[t < 1.0].max() == 0 and push[(t >= 1.0) & (t <= 1.5)].min() == 30.0 and push[t > 1.6].max() == 0
    assert goal[t < 2.0].max() == 0 and np.allclose(goal[t >= 2.0], 5.0)


def test_the_push_arrow_stays_long_enough_to_be_seen(tmp_path):
    from app.teaching import config

    s = trained(tmp_path)
    s.push(np.array([30.0, 0.0, 0.0]), duration=0.1)
    t0 = s.frame().sim_time
    while s.frame().sim_time < t0 + 0.5:
        s.advance(0.02)
    assert s.frame().push_force is not None  # the push is over, its arrow still shows
    while s.frame().sim_time < t0 + config.PUSH_SHOWN_S + 0.05:
        s.advance(0.02)
    assert s.frame().push_force is None


def test_undo_delete_brings_the_file_and_the_demo_back(tmp_path):
    s = make_session(tmp_path)
    record(s)
    d = s.demos[0]
    assert s.delete_demo(d.uid).ok and s.demos == []
    assert not (tmp_path / f"{d.uid}.json").exists()
    n = s.undo_delete()
    assert n.ok and [x.name for x in s.demos] == [d.name]
    assert (tmp_path / f"{d.uid}.json").exists() and not (tmp_path / "trash" / f"{d.uid}.json").exists()
    np.testing.assert_allclose(s.demos[0].p, d.p, atol=1e-6)  # files keep positions to 0.1 um
    assert "Nothing to undo" in s.undo_delete().text
    again = make_session(tmp_path)  # and after a restart
    assert [x.name for x in again.demos] == [d.name]


def test_undo_delete_never_overwrites(tmp_path):
    s = make_session(tmp_path)
    record(s)
    d = s.demos[0]
    s.delete_demo(d.uid)
    (tmp_path / f"{d.uid}.json").write_text("{}")  # something took the name meanwhile
    n = s.undo_delete()
    assert n.level == "error" and "exists" in n.text
    assert (tmp_path / f"{d.uid}.json").read_text() == "{}" and (tmp_path / "trash" / f"{d.uid}.json").exists()


def test_new_skill_puts_the_demos_aside(tmp_path):
    s = make_session(tmp_path)
    record(s)
    record(s)
    n = s.new_skill()
    assert n.ok and "Put 2 demo(s) aside" in n.text
    assert s.visible_demos() == [] and len(s.demos) == 2
    assert all(d.hidden for d in make_session(tmp_path).demos)  # on disk too
    record(s, delta=(-0.1, 0.0, 0.0))
    assert len(s.visible_demos()) == 1


def _demo(end):
    t = np.linspace(0.0, 1.0, 20)
    p = np.linspace([0.3, 0.0, 0.5], end, 20)
    return Demo("d", t, p, np.tile([1.0, 0.0, 0.0, 0.0], (20, 1)))


def test_demos_that_end_far_apart_get_a_warning(tmp_path):
    assert demo_end_spread([_demo([0.4, 0.1, 0.3]), _demo([0.41, 0.1, 0.3])]) is None
    text = demo_end_spread([_demo([0.4, 0.1, 0.3]), _demo([0.4, -0.1, 0.3])])
    assert text is not None and "20 cm" in text
    s = make_session(tmp_path)
    record(s)
    record(s, delta=(-0.1, 0.1, 0.0))
    s.train()
    assert any(n.level == "warning" and "apart" in n.text for n in s.notices)
    assert s.job.wait(JOB_S) and s.job.status == "done"  # a warning, not a refusal


def _record_with_pause(pause_s):
    r = Recorder(50.0)
    r.start(0.0)
    q = np.array([1.0, 0.0, 0.0, 0.0])
    n = int((2.5 + pause_s) / 0.02)
    for i in range(n):
        t = i * 0.02
        x = 0.1 * min(t, 1.0) + 0.1 * min(max(t - 1.0 - pause_s, 0.0), 1.0)
        r.sample(t, np.array([x, 0.0, 0.0]), q)
    return r.stop()


def test_a_pause_inside_a_recording_is_cut_to_a_short_rest():
    short, long = _record_with_pause(0.2), _record_with_pause(3.0)
    assert long.duration == pytest.approx(short.duration + 0.1, abs=0.05)  # 0.2 s kept vs cut to 0.3 s
    np.testing.assert_allclose(long.p[-1], short.p[-1])
    assert np.allclose(np.diff(long.t), 0.02)  # still evenly sampled


def test_a_turn_in_place_is_not_a_pause():
    r = Recorder(50.0)
    r.start(0.0)
    for i in range(200):
        t = i * 0.02
        x = 0.1 * min(t, 1.0) + 0.1 * min(max(t - 3.0, 0.0), 1.0)
        a = 0.5 * min(max(t - 1.0, 0.0), 2.0)  # turns while the position rests
        q = np.array([np.cos(a / 2), 0.0, 0.0, np.sin(a / 2)])
        r.sample(t, np.array([x, 0.0, 0.0]), q)
    d = r.stop()
    assert d.duration > 3.5


def test_the_trace_keeps_the_start_of_a_long_playback(tmp_path):
    s = trained(tmp_path)
    s.play("current pose")
    s.playback.max_trace = 50
    for _ in range(300):
        s.advance(0.02)
    t = s.trace_arrays()["t"]
    assert len(t) <= 50 and t[0] < 0.05 and t[-1] > 5.5


@settings(max_examples=60, deadline=None)
@given(st.floats(-179, 179), st.floats(-89, 89), st.floats(-179, 179))
def test_roll_pitch_yaw_fields_round_trip(roll, pitch, yaw):
    from app.teaching.ui.app_ui import quat_to_rpy_deg, rpy_deg_to_quat

    q = rpy_deg_to_quat(np.array([roll, pitch, yaw]))
    assert np.linalg.norm(q) == pytest.approx(1.0)
    back = rpy_deg_to_quat(quat_to_rpy_deg(q))
    assert min(np.abs(back - q).max(), np.abs(back + q).max()) < 1e-9


def test_roll_is_about_x_first():
    from app.teaching.ui.app_ui import rpy_deg_to_quat

    np.testing.assert_allclose(rpy_deg_to_quat(np.array([90.0, 0.0, 0.0])), [np.sqrt(0.5), np.sqrt(0.5), 0, 0])
    np.testing.assert_allclose(rpy_deg_to_quat(np.array([0.0, 0.0, 90.0])), [np.sqrt(0.5), 0, 0, np.sqrt(0.5)])


# ------------------------------------------------------------------------------ the GUI layer
@pytest.fixture
def app(tmp_path):
    from app.teaching.main import build_app
    from app.teaching.screenshot import free_port

    a = build_app(tmp_path, port=free_port(), start_loop=False)
    a.session.auto_play = False
    yield a
    a.stop()


def _train(app):
    assert app.session.train().ok
    assert app.session.job.wait(JOB_S) and app.session.job.status == "done", app.session.job.message
    app.ui._slow_refresh(app.session.frame())


def _frame(app):
    app.session.advance(0.02)
    fr = app.session.frame()
    app.ui.on_frame(fr)
    app.ui._slow_refresh(fr)


def test_one_handle_at_a_time(app):
    s, ui = app.session, app.ui
    _frame(app)
    assert ui.handles_shown() == (True, False)  # no skill: there is no goal to drag
    assert "Train a skill first" in ui.set_drag_target("Goal").text
    assert ui.handles_shown() == (True, False)
    _train(app)
    ui.set_drag_target("Goal")
    assert ui.handles_shown() == (False, True)
    assert (ui.hand_handle.visible, ui.goal_handle.visible) == (False, True)
    s.start_recording()
    _frame(app)
    assert ui.handles_shown() == (True, False) and ui.drag_target == "Hand"  # recording drags the hand
    s.stop()
    s.play("current pose")
    _frame(app)
    assert ui.handles_shown() == (False, True)  # playing: the robot moves the hand, you move the goal
    assert "the goal" in ui.drag_md.content
    with pytest.raises(Exception, match="Unknown drag target"):
        ui.set_drag_target("<script>")


def test_goal_fields_follow_the_goal_and_set_it(app):
    from app.teaching.ui.app_ui import quat_to_rpy_deg

    s, ui = app.session, app.ui
    _train(app)
    _frame(app)
    np.testing.assert_allclose(ui.goal_pos.value, np.round(s.goal_p, 3))
    np.testing.assert_allclose(ui.goal_rpy.value, np.round(quat_to_rpy_deg(s.goal_q), 1), atol=0.051)
    ui.goal_pos.value = (0.40, 0.10, 0.25)
    ui.goal_rpy.value = (180.0, 0.0, 90.0)
    assert ui.goal_from_fields() is None
    np.testing.assert_allclose(s.goal_p, [0.40, 0.10, 0.25])
    np.testing.assert_allclose(np.abs(s.goal_q), [0.0, np.sqrt(0.5), np.sqrt(0.5), 0.0], atol=1e-12)
    assert np.linalg.norm(np.asarray(ui.goal_handle.position) - s.goal_p) < 1e-9
    ui.goal_pos.value = (9.0, 0.0, 0.0)  # what a hostile page could send
    with pytest.raises(ValueError, match="goal position"):
        ui.goal_from_fields()
    np.testing.assert_allclose(s.goal_p, [0.40, 0.10, 0.25])


def test_the_paper_racks_are_goal_presets(app):
    s = app.session
    assert s.goal_preset_names() == [DEMONSTRATED_GOAL, "moved rack (paper)", "rotated rack (paper)"]
    _train(app)
    assert s.use_goal_preset("moved rack (paper)").ok
    np.testing.assert_allclose(s.goal_p, [0.385, 0.143, 0.172])


def test_shortcuts_do_what_the_list_says(app):
    from app.teaching.ui.texts import SHORTCUTS

    s, ui = app.session, app.ui
    assert {key for key, _, _ in SHORTCUTS} == {"space", "R", "P", "G", "V"}
    assert ui.shortcut_action("R")().ok and s.mode == "recording"
    assert s.mode == "recording"
    ui.shortcut_action("R")()
    assert s.mode == "idle"
    _train(app)
    assert ui.shortcut_action("space")().ok and s.mode == "playing"
    ui.shortcut_action("space")()
    assert s.paused
    _frame(app)
    assert ui.btn_pause.label == "Resume"
    assert ui.shortcut_action("P")().ok and s.frame().push_force is not None
    ui.shortcut_action("V")()  # no tab connected: nothing to move, and no error
    with pytest.raises(ValueError, match="Unknown shortcut"):
        ui.shortcut_action("X")


def test_the_status_box_has_a_fixed_height_whatever_the_message(app):
    s, ui = app.session, app.ui
    s.notify("info", "short")
    _frame(app)
    short = ui.status_md.content
    s.notify("warning", "a very long message " * 30)
    _frame(app)
    assert "height:4.4em" in short and "height:4.4em" in ui.status_md.content
    assert "Mode: <b>idle</b>" in ui.status_md.content


def test_undo_button_shows_after_a_delete(app):
    s, ui = app.session, app.ui
    _frame(app)
    assert not ui.btn_undo.visible
    s.delete_demo(s.demos[0].uid)
    _frame(app)
    assert ui.btn_undo.visible
    s.undo_delete()
    _frame(app)
    assert not ui.btn_undo.visible


def test_the_stiffness_legend_gives_the_numbers_at_the_hand(app):
    s, ui = app.session, app.ui
    _frame(app)
    assert "no skill is commanding" in ui.legend_md.content
    _train(app)
    s.play("current pose")
    for _ in range(5):
        _frame(app)
    assert "N/m (stiffest / middle / softest)" in ui.legend_md.content


def test_slow_motion_plays_the_same_path_at_half_the_pace(tmp_path):
    def run(choice):
        s = trained(tmp_path / choice.split()[0])
        assert s.set_speed(choice).ok
        s.play("first demo")  # the hand rests at the goal after recording: start where the demo did
        for _ in range(1500):
            s.advance(0.02)
            if s.playback.converged:
                break
        assert s.playback.converged
        return s.playback.converged_after, s.trace_arrays()

    normal, normal_trace = run("as demonstrated")
    slow, slow_trace = run("slow motion (half speed)")
    assert slow == pytest.approx(2.0 * normal, rel=0.15)
    # the same path: every slow sample lies near the normal path
    gaps = np.linalg.norm(slow_trace["p_des"][:, None, :] - normal_trace["p_des"][None, :, :], axis=2).min(axis=1)
    assert gaps.max() < 0.003


def test_speed_changes_during_playback_and_refuses_unknown_words(tmp_path):
    s = trained(tmp_path)
    s.play("current pose")
    assert s.set_speed("faster (1.5 times)").ok and s.playback.speed == 1.5
    bad = s.set_speed("warp 9")
    assert bad.level == "warning" and "Unknown speed" in bad.text and s.playback.speed == 1.5


def test_free_drag_moves_the_hand_or_the_goal_in_any_direction(app):
    s, ui = app.session, app.ui
    _frame(app)
    before = np.array(ui.hand_handle.position)
    delta = np.array([0.03, -0.02, 0.04])  # all three axes at once
    assert ui.drag_by("Hand", delta) is None
    np.testing.assert_allclose(s.handle_p, before + delta)
    for _ in range(100):
        s.advance(0.02)
    assert np.linalg.norm(s.hand_pose()[0] - (before + delta)) < 0.01  # the robot followed
    assert "cannot be dragged" in ui.drag_by("Goal", delta).text  # no skill: no goal
    _train(app)
    ui.set_drag_target("Goal")
    goal = s.goal_p.copy()
    assert ui.drag_by("Goal", delta) is None
    np.testing.assert_allclose(s.goal_p, goal + delta)
    assert "cannot be dragged" in ui.drag_by("Hand", delta).text
    with pytest.raises(ValueError, match="three finite numbers"):
        ui.drag_by("Goal", [np.nan, 0.0, 0.0])
    far = ui.drag_by("Goal", [5.0, 0.0, 0.0])  # out of the workspace: refused, the goal stays
    assert far.level == "warning"
    np.testing.assert_allclose(s.goal_p, goal + delta)


def test_depth_step_turns_screen_up_into_away_from_the_camera():
    from app.teaching.ui.app_ui import depth_step

    cam, look = np.array([1.0, -1.05, 0.62]), np.array([0.38, -0.3, 0.2])
    forward = (look - cam) / np.linalg.norm(look - cam)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    screen_up = np.cross(right, forward)
    np.testing.assert_allclose(depth_step(0.05 * screen_up, cam, look), 0.05 * forward, atol=1e-12)
    np.testing.assert_allclose(depth_step(-0.02 * screen_up, cam, look), -0.02 * forward, atol=1e-12)
    np.testing.assert_allclose(depth_step(0.07 * right, cam, look), np.zeros(3), atol=1e-12)  # sideways: nothing


def test_a_shift_drag_moves_the_hand_in_depth_by_the_pointer_travel(app):
    from types import SimpleNamespace

    s, ui = app.session, app.ui
    _frame(app)
    cam, look = np.array([1.0, -1.05, 0.62]), np.array([0.38, -0.3, 0.2])
    forward = (look - cam) / np.linalg.norm(look - cam)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    screen_up = np.cross(right / np.linalg.norm(right), forward)
    client = SimpleNamespace(camera=SimpleNamespace(position=cam, look_at=look, update_timestamp=1.0))
    start = np.array(ui.hand_handle.position)
    pointer = start + 0.01 * right

    def drag(phase: str, up: float) -> None:
        event = SimpleNamespace(phase=phase, end_position=pointer + up * screen_up, client=client)
        assert ui._depth_drag("Hand", event) is None

    drag("start", 0.0)
    drag("update", 0.04)
    drag("update", 0.04)  # the pointer held still: the hand stays (no creeping away)
    np.testing.assert_allclose(s.handle_p, start + 0.04 * forward, atol=1e-9)
    drag("end", 0.03)
    np.testing.assert_allclose(s.handle_p, start + 0.03 * forward, atol=1e-9)
    # A tab that has not told its camera yet: the drag does nothing.
    unknown = SimpleNamespace(camera=SimpleNamespace(update_timestamp=0.0))
    assert ui._depth_drag("Hand", SimpleNamespace(phase="start", end_position=pointer, client=unknown)) is None
    np.testing.assert_allclose(s.handle_p, start + 0.03 * forward, atol=1e-9)


def test_a_drag_a_page_forged_is_a_warning_not_an_exception(app):
    """The drag callbacks run through the same guard as every GUI callback."""
    s, ui = app.session, app.ui
    ui._run_safely(None, lambda: ui.drag_by("Hand", [np.nan, 0.0, 0.0]))
    assert s.notices[-1].level == "warning" and "three finite numbers" in s.notices[-1].text
    ui._run_safely(None, lambda: ui.drag_by("Hand", np.subtract(("a", "b", "c"), (0, 0, 0))))
    assert s.notices[-1].level in ("warning", "error")
