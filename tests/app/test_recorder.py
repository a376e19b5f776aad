"""Recording at a fixed rate of simulation time, trimming and rejection of short recordings."""

import numpy as np
import pytest

from app.teaching.recorder import Recorder, RecordingTooShort

Q = np.array([1.0, 0.0, 0.0, 0.0])


def drive(rec, path_fn, t_end, dt=0.001, t0=0.0):
    n = int(round((t_end - t0) / dt))
    for i in range(n + 1):
        t = t0 + i * dt
        rec.sample(t, path_fn(t), Q)


def test_fixed_rate_in_sim_time():
    rec = Recorder(50.0)
    rec.start(0.0)
    drive(rec, lambda t: np.array([0.1 * t, 0.0, 0.0]), 2.0)
    demo = rec.stop("d")
    assert demo.name == "d"
    np.testing.assert_allclose(np.diff(demo.t), 0.02, atol=1e-3)
    assert demo.t[0] == 0.0
    assert 95 <= demo.n_samples <= 101


def test_still_phases_trimmed():
    rec = Recorder(50.0, keep_still_end=0.2)

    def path(t):  # still for 1 s, moves for 1 s, still for 2 s
        s = np.clip(t - 1.0, 0.0, 1.0)
        return np.array([0.2 * s, 0.0, 0.0])

    rec.start(0.0)
    drive(rec, path, 4.0)
    demo = rec.stop()
    assert 1.0 <= demo.duration <= 1.35
    assert demo.p[0, 0] == pytest.approx(0.0, abs=1e-3)
    assert demo.p[-1, 0] == pytest.approx(0.2, abs=1e-3)


def test_too_short_rejected():
    rec = Recorder(50.0)
    rec.start(0.0)
    drive(rec, lambda t: np.array([0.001 * t, 0.0, 0.0]), 1.0)
    with pytest.raises(RecordingTooShort, match="Nothing was saved"):
        rec.stop()
    assert not rec.recording
    rec.start(5.0)
    with pytest.raises(RecordingTooShort, match="samples"):
        rec.stop()


def test_quaternion_sign_continuity():
    rec = Recorder(50.0)
    rec.start(0.0)
    for i in range(200):
        q = Q if i % 2 == 0 else -Q
        rec.sample(i * 0.02, np.array([0.001 * i, 0, 0]), q)
    demo = rec.stop()
    assert np.all(np.sum(demo.q[1:] * demo.q[:-1], axis=1) > 0)


def test_not_recording_ignores_samples():
    rec = Recorder()
    assert rec.sample(0.0, np.zeros(3), Q) is False
    assert rec.n_samples == 0
