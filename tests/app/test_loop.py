"""The real-time loop on its own: frames, listeners, measured rates and errors."""

import threading
import time

from app.teaching.loop import RealtimeLoop


class Clock:
    """A simulation that advances exactly the wall time it is given."""

    def __init__(self, fail_after=None):
        self.time = 0.0
        self.calls = 0
        self.fail_after = fail_after

    def advance(self, wall_dt):
        self.calls += 1
        if self.fail_after is not None and self.calls > self.fail_after:
            raise RuntimeError("boom")
        self.time += wall_dt


def test_run_frame_calls_listeners_with_the_snapshot():
    clock = Clock()
    errors, seen = [], []
    loop = RealtimeLoop(clock.advance, lambda: clock.time, lambda: clock.time, errors.append)
    loop.add_listener(seen.append)
    loop.run_frame(0.02)
    loop.run_frame(0.02)
    assert seen == [0.02, 0.04] and not errors


def test_errors_go_to_the_handler_and_a_bad_listener_does_not_stop_the_others():
    clock = Clock(fail_after=0)
    errors, seen = [], []
    loop = RealtimeLoop(clock.advance, lambda: clock.time, lambda: "frame", errors.append)
    loop.add_listener(lambda fr: 1 / 0)
    loop.add_listener(seen.append)
    loop.run_frame(0.01)
    assert [type(e) for e in errors] == [RuntimeError] and seen == ["frame"]


def test_the_thread_keeps_real_time_and_measures_it():
    clock = Clock()
    frames = threading.Event()
    count = []

    def listener(fr):
        count.append(fr)
        if len(count) >= 10:
            frames.set()

    loop = RealtimeLoop(clock.advance, lambda: clock.time, lambda: None, lambda exc: None)
    loop.add_listener(listener)
    assert loop.measured_frame_rate() == 0.0 and loop.measured_realtime_factor() == 0.0
    loop.start(100.0)
    try:
        assert loop.running and loop.frame_rate == 100.0
        assert frames.wait(5.0)
        time.sleep(0.05)
    finally:
        loop.stop()
    assert not loop.running
    assert loop.measured_frame_rate() > 10.0
    assert 0.5 < loop.measured_realtime_factor() < 1.5
