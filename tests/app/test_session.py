"""The app state without a browser: recording, training, playback, goal switching, bad input."""

import threading
import time

import numpy as np
from bounds import JOB_S
from fakes import GOAL_P, GOAL_Q, FakeSim, FakeSkill

from app.teaching.session import Session
from app.teaching.storage import DemoStore


def make_session(tmp_path, **kw):
    kw.setdefault("skill_factory", lambda **p: FakeSkill(**p))
    return Session(DemoStore(tmp_path), FakeSim(), **kw)


def record(session, delta=(0.1, 0.05, -0.1), seconds=1.5):
    session.start_recording()
    p0, q0 = session.sim.ee_pose()
    n = int(seconds / 0.02)
    for i in range(n + 1):
        s = i / n
        session.set_handle(p0 + s * np.asarray(delta), q0)
        session.advance(0.02)
    session.advance(0.5)
    return session.stop_recording()


def wait_mode(session, mode, timeout=JOB_S):
    t0 = time.time()
    while session.mode != mode and time.time() - t0 < timeout:
        session.advance(0.01)
        time.sleep(0.002)
    return session.mode == mode


def test_record_saves_to_disk(tmp_path):
    s = make_session(tmp_path)
    n = record(s)
    assert n.level == "success", n.text
    assert len(s.demos) == 1 and s.demos[0].duration > 1.0
    again = make_session(tmp_path)  # restart
    assert [d.name for d in again.demos] == [s.demos[0].name]


def test_too_short_recording_not_saved(tmp_path):
    s = make_session(tmp_path)
    s.start_recording()
    s.advance(0.1)
    n = s.stop_recording()
    assert n.level == "warning" and "too short" in n.text
    assert s.demos == [] and s.mode == "idle"


def test_train_without_demo_is_a_clear_error(tmp_path):
    s = make_session(tmp_path)
    n = s.train()
    assert n.level == "error" and "No demonstration" in n.text
    assert s.mode == "idle"


def test_train_then_autoplay_converges(tmp_path):
    s = make_session(tmp_path)
    record(s)
    record(s, delta=(0.05, 0.1, -0.1))
    n = s.train()
    assert n.ok
    assert wait_mode(s, "playing")
    assert s.skill is not None and "Trained" in s.status or s.mode == "playing"
    for _ in range(400):
        s.advance(0.02)
    pb = s.playback
    assert pb is not None and pb.converged, pb.message
    # The figure itself is measured by python -m app.teaching.bench; here it must exist and be a duration.
    assert s.latency_train_to_motion is not None and s.latency_train_to_motion > 0.0


def test_train_to_motion_is_measured_while_the_skill_files_are_still_written(tmp_path):
    s = make_session(tmp_path)
    record(s)
    played = threading.Event()
    save = s.skill_library.save_files

    def slow_save(*args, **kwargs):  # the training thread writes files after the playback began
        played.wait(JOB_S)
        return save(*args, **kwargs)

    s.skill_library.save_files = slow_save
    s.train()
    assert wait_mode(s, "playing")
    for _ in range(20):
        s.advance(0.02)
    try:
        assert not s.job.finished
        assert s.latency_train_to_motion is not None and s.latency_train_to_motion > 0.0
    finally:
        played.set()
        assert s.job.wait(JOB_S)


def test_training_failure_is_a_message(tmp_path):
    s = make_session(tmp_path, skill_factory=lambda **p: FakeSkill(fail=True))
    record(s)
    s.train()
    assert wait_mode(s, "idle")
    assert s.notices[-1].level == "error" and "something is wrong" in s.notices[-1].text
    assert len(s.demos) == 1


def test_goal_switch_during_playback(tmp_path):
    s = make_session(tmp_path, auto_play=False)
    record(s)
    s.train()
    s.job.wait(JOB_S)
    assert s.skill is not None
    assert s.play("current pose").ok
    s.advance(0.3)
    new_p = s.goal_p + np.array([0.05, -0.05, 0.02])
    s.set_goal(new_p, s.goal_q)
    for _ in range(300):
        s.advance(0.02)
    p, _ = s.sim.ee_pose()
    assert np.linalg.norm(p - new_p) < 0.005
    assert s.playback.converged


def test_play_from_demo_start_approaches_first(tmp_path):
    s = make_session(tmp_path, auto_play=False)
    record(s)
    s.train()
    s.job.wait(JOB_S)
    s.advance(0.1)
    start = s.demos[0].p[0]
    assert s.play("first demo").ok
    assert s.playback.phase == "approach"
    for _ in range(200):
        s.advance(0.02)
        if s.playback.phase == "running":
            break
    assert s.playback.phase == "running"
    tr = s.playback.trace.arrays()
    assert np.min(np.linalg.norm(tr["p_act"] - start, axis=1)) < 0.012


def test_push_and_stop(tmp_path):
    s = make_session(tmp_path, auto_play=False)
    record(s)
    s.train()
    s.job.wait(JOB_S)
    s.play("current pose")
    for _ in range(200):
        s.advance(0.02)
    assert s.push(np.array([30.0, 0, 0])).ok
    s.advance(0.1)
    assert s.frame().push_force is not None
    for _ in range(100):
        s.advance(0.02)
    assert s.frame().push_force is None
    s.stop()
    assert s.mode == "idle" and s.playback is None and s.last_trace is not None


def test_rename_hide_delete_import_export(tmp_path):
    s = make_session(tmp_path)
    record(s)
    uid = s.demos[0].uid
    assert s.rename_demo(uid, "reach").ok
    record(s)
    assert s.rename_demo(s.demos[1].uid, "reach").ok
    assert [d.name for d in s.demos] == ["reach", "reach (2)"]
    assert s.set_hidden(uid, True).ok
    assert len(s.visible_demos()) == 1
    data = s.export_bytes()
    assert s.delete_demo(uid).ok
    assert (tmp_path / "trash" / f"{uid}.json").exists()
    n = s.import_bytes("all.json", data)
    assert n.ok and len(s.demos) == 3
    bad = s.import_bytes("cat.png", b"\x89PNG....")
    assert bad.level == "error" and "cat.png" in bad.text and len(s.demos) == 3
    s.set_hidden(s.demos[0].uid, True)
    s.set_hidden(s.demos[1].uid, True)
    s.set_hidden(s.demos[2].uid, True)
    n = s.train()
    assert n.level == "error" and "hidden" in n.text


def test_concurrent_callbacks_and_loop(tmp_path):
    s = make_session(tmp_path)
    record(s)
    s.start_loop(frame_rate=100)
    frames = []
    s.add_frame_listener(frames.append)
    errors = []

    def tab(i):
        try:
            for _ in range(20):
                s.train()
                s.set_goal(GOAL_P + 0.01 * i, GOAL_Q)
                s.play()
                s.push(np.array([5.0, 0, 0]))
                s.frame()
        except Exception as exc:  # pragma: no cover - the test fails below
            errors.append(exc)

    threads = [threading.Thread(target=tab, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    # The loop kept running through the storm and goes on after it (a condition, not a sleep:
    # a loaded machine may give the loop thread little time while training runs).
    after_storm = len(frames)
    deadline = time.monotonic() + JOB_S
    while len(frames) < max(after_storm, 10) + 10 and time.monotonic() < deadline:
        time.sleep(0.02)
    s.stop_loop()
    assert errors == []
    assert len(frames) >= max(after_storm, 10) + 10, "the simulation loop stalled"
    assert s.measured_frame_rate() > 0
    assert len(s.demos) == 1


def test_corrupt_file_reported(tmp_path):
    (tmp_path / "demo-0001.json").write_text("{not json")
    s = make_session(tmp_path)
    assert any("demo-0001.json" in n.text and n.level == "warning" for n in s.notices)
    assert (tmp_path / "demo-0001.json").read_text() == "{not json"


class GatedSkill(FakeSkill):
    """Trains only once :attr:`gate` is set, so a test sees the session in training."""

    gate = threading.Event()

    def fit(self, positions, orientations, dt):
        assert self.gate.wait(JOB_S)
        return super().fit(positions, orientations, dt)


def test_the_session_tells_the_mode_s_refusal_and_stays_in_the_mode(tmp_path):
    s = make_session(tmp_path, auto_play=False, skill_factory=lambda **p: GatedSkill(**p))
    assert s.stop().text == "Nothing to stop" and s.mode == "idle"
    record(s)
    s.start_recording()
    for action, level, text in [
        (s.start_recording, "info", "Already recording: drag the handle, then press Stop"),
        (s.train, "warning", "Stop the recording before training"),
        (s.new_skill, "warning", "Wait until the recording ends"),
        (s.play, "warning", "Train a skill first (press Train)"),  # no skill yet: that comes first
    ]:
        n = action()
        assert (n.level, n.text) == (level, text) and s.mode == "recording"
    s.stop()
    GatedSkill.gate.clear()
    try:
        assert s.train().ok and s.mode == "training"
        for action, level, text in [
            (s.start_recording, "warning", "Wait until training ends before recording"),
            (s.train, "info", "Training is already running"),
            (s.play, "warning", "Training is still running"),
            (s.stop, "info", "Nothing to stop"),
            (s.new_skill, "warning", "Wait until the training ends"),
        ]:
            n = action()
            assert (n.level, n.text) == (level, text) and s.mode == "training"
    finally:
        GatedSkill.gate.set()
    assert s.job.wait(JOB_S) and wait_mode(s, "idle") and s.skill is not None
    s.start_recording()
    n = s.play()
    assert (n.level, n.text) == ("warning", "Stop the recording before playing") and s.mode == "recording"
