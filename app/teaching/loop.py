"""The real-time loop: a thread that advances the simulation and then calls the frame listeners.

:class:`RealtimeLoop` knows nothing of modes or demos: it calls ``advance(wall_dt)`` (physics),
then ``snapshot()`` once and every listener with it, ``frame_rate`` times a second, and measures
the frame rate it reaches and how many simulated seconds pass per wall second.
"""

from __future__ import annotations

import threading
import time
import traceback
from collections import deque
from collections.abc import Callable
from typing import Generic, TypeVar

from app.robot.defaults import RUNTIME

FrameT = TypeVar("FrameT")

#: Frames over which the frame rate is measured (about two seconds at the loop's rate).
FRAME_RATE_WINDOW = 120
#: Frames over which the real-time factor is measured.
REALTIME_WINDOW = 240


class RealtimeLoop(Generic[FrameT]):
    """A loop thread that keeps the simulation at real time.

    Parameters
    ----------
    advance : callable
        ``advance(wall_dt)`` steps the simulation by ``wall_dt`` seconds of wall time.
    sim_time : callable
        The simulation's clock (s), read before and after each ``advance``.
    snapshot : callable
        What the listeners receive after each frame's physics.
    on_error : callable
        Called with the exception when ``advance`` raises; the loop goes on.
    """

    def __init__(
        self,
        advance: Callable[[float], object],
        sim_time: Callable[[], float],
        snapshot: Callable[[], FrameT],
        on_error: Callable[[Exception], None],
    ) -> None:
        self._advance = advance
        self._sim_time = sim_time
        self._snapshot = snapshot
        self._on_error = on_error
        self._listeners: list[Callable[[FrameT], None]] = []
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        #: the frame rate the loop aims at (Hz)
        self.frame_rate = RUNTIME.loop_rate_hz
        self._frame_times: deque[float] = deque(maxlen=FRAME_RATE_WINDOW)
        self._sim_seconds: deque[tuple[float, float]] = deque(maxlen=REALTIME_WINDOW)

    @property
    def running(self) -> bool:
        """Whether the loop thread runs."""
        return self._thread is not None

    def add_listener(self, fn: Callable[[FrameT], None]) -> None:
        """Call ``fn(frame)`` from the loop thread after each frame's physics."""
        self._listeners.append(fn)

    def start(self, frame_rate: float = RUNTIME.loop_rate_hz) -> None:
        """Start the loop thread, ``frame_rate`` frames a second."""
        self.frame_rate = float(frame_rate)
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="sdsrm-sim-loop", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the loop thread and wait for it."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
            self._thread = None

    def run_frame(self, wall_dt: float) -> None:
        """One frame: physics for ``wall_dt`` seconds, then the listeners (the loop thread's work)."""
        now = time.perf_counter()
        t_sim0 = self._sim_time()
        try:
            self._advance(wall_dt)
        except Exception as exc:  # noqa: BLE001 - keep the app alive, tell the user
            traceback.print_exc()
            self._on_error(exc)
        self._sim_seconds.append((now, self._sim_time() - t_sim0))
        if self._listeners:
            frame = self._snapshot()
            for fn in list(self._listeners):
                try:
                    fn(frame)
                except Exception:  # noqa: BLE001 - one listener must not stop the others
                    traceback.print_exc()
        self._frame_times.append(time.perf_counter())

    def _run(self) -> None:
        period = 1.0 / self.frame_rate
        last = time.perf_counter()
        next_frame = last
        while not self._stop.is_set():
            now = time.perf_counter()
            wall_dt, last = now - last, now
            self.run_frame(wall_dt)
            next_frame += period
            delay = next_frame - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            else:
                next_frame = time.perf_counter()  # behind: do not rush to catch up

    def measured_frame_rate(self) -> float:
        """Frames per second over the recent frames (0 before two frames)."""
        ts = list(self._frame_times)
        if len(ts) < 2 or ts[-1] <= ts[0]:
            return 0.0
        return (len(ts) - 1) / (ts[-1] - ts[0])

    def measured_realtime_factor(self) -> float:
        """Simulated seconds per wall second over the recent frames (0 before two frames)."""
        window = list(self._sim_seconds)
        if len(window) < 2:
            return 0.0
        span = window[-1][0] - window[0][0]
        return sum(s for _, s in window[1:]) / span if span > 0 else 0.0
