"""Kinesthetic-style recording: sample the simulated end-effector pose at a fixed rate.

While recording, the simulation makes the robot follow the user's handle compliantly (as a
real robot in gravity-compensation mode follows a hand); the :class:`Recorder` only sees the
resulting *simulated* end-effector poses. It keeps one sample every ``1 / rate_hz`` seconds of
simulation time, whatever the simulation step, trims the still phases before the user starts
moving and after they stop, and refuses recordings that are too short to learn from.
"""

from __future__ import annotations

import threading

import numpy as np

from app.teaching.storage import Demo
from sdsrm.manifolds import UnitQuaternion, quat_continuous

_ROTATIONS = UnitQuaternion()


class RecordingTooShort(ValueError):
    """The recording is too short or too small to be a demonstration (message says why)."""


class Recorder:
    """Collect end-effector poses at a fixed rate of simulation time.

    Parameters
    ----------
    rate_hz : float
        Sampling rate in simulation time.
    min_duration : float
        Shortest accepted recording (seconds of motion, after trimming).
    min_path : float
        Shortest accepted path length of the hand, in metres.
    still_speed : float
        Speed (m/s) below which the hand counts as still, for trimming.
    keep_still_end : float
        Seconds of stillness kept at the end (the demo should end at rest at its goal).
    max_pause : float
        Longest pause (s) kept inside a recording: a teacher who stops to think, or to grab
        the handle anew, does not want the skill to stop there too. Longer pauses are cut to
        this length and the rest of the recording moves earlier.
    still_turn_rate : float
        Turning rate (rad/s) below which the hand counts as still, with ``still_speed``.
    """

    def __init__(
        self,
        rate_hz: float = 50.0,
        *,
        min_duration: float = 0.5,
        min_path: float = 0.03,
        still_speed: float = 0.005,
        keep_still_end: float = 0.3,
        max_pause: float = 0.3,
        still_turn_rate: float = 0.05,
    ) -> None:
        if rate_hz <= 0:
            raise ValueError(f"rate_hz must be positive, got {rate_hz}")
        self.period = 1.0 / rate_hz
        self.min_duration = min_duration
        self.min_path = min_path
        self.still_speed = still_speed
        self.keep_still_end = keep_still_end
        self.max_pause = max_pause
        self.still_turn_rate = still_turn_rate
        self._lock = threading.Lock()
        self._recording = False
        self._t: list[float] = []
        self._p: list[np.ndarray] = []
        self._q: list[np.ndarray] = []
        self._next = 0.0

    @property
    def recording(self) -> bool:
        """Whether a recording is under way."""
        return self._recording

    @property
    def n_samples(self) -> int:
        """Samples taken so far in the current recording."""
        return len(self._t)

    @property
    def elapsed(self) -> float:
        """Simulation time covered by the current recording, in seconds."""
        with self._lock:
            return self._t[-1] - self._t[0] if len(self._t) > 1 else 0.0

    def start(self, t_sim: float) -> None:
        """Begin a recording at simulation time ``t_sim`` (discarding any unfinished one)."""
        with self._lock:
            self._t, self._p, self._q = [], [], []
            self._next = float(t_sim)
            self._recording = True

    def sample(self, t_sim: float, p: np.ndarray, q: np.ndarray) -> bool:
        """Offer the pose at simulation time ``t_sim``; returns whether it was kept.

        Call it after every simulation step; a sample is kept when ``t_sim`` reaches the next
        sampling instant (within half a millisecond).
        """
        if not self._recording:
            return False
        with self._lock:
            if not self._recording or t_sim + 5e-4 < self._next:
                return False
            q = np.asarray(q, dtype=float)
            if self._q:
                q = quat_continuous(q, previous=self._q[-1])  # the same rotation, nearest the last sample
            self._t.append(float(t_sim))
            self._p.append(np.array(p, dtype=float))
            self._q.append(q.copy())
            self._next += self.period
            if self._next < t_sim:  # the simulation jumped ahead: resume from now
                self._next = t_sim + self.period
            return True

    def path(self) -> np.ndarray:
        """Positions recorded so far, shape (n, 3) (for drawing the live trace)."""
        with self._lock:
            return np.array(self._p).reshape(-1, 3)

    def cancel(self) -> None:
        """Stop and drop the current recording."""
        with self._lock:
            self._recording = False
            self._t, self._p, self._q = [], [], []

    def stop(self, name: str = "demo") -> Demo:
        """End the recording and return it as a :class:`Demo` (time starting at 0).

        Raises
        ------
        RecordingTooShort
            If, after trimming the still phases, the motion lasts less than ``min_duration`` or
            the hand moved less than ``min_path``. The recording is discarded.
        """
        with self._lock:
            self._recording = False
            t = np.array(self._t)
            p = np.array(self._p).reshape(-1, 3)
            q = np.array(self._q).reshape(-1, 4)
            self._t, self._p, self._q = [], [], []
        if len(t) < 3:
            raise RecordingTooShort(
                f"Recording too short ({len(t)} samples): press Record, drag the hand along the "
                f"motion for at least {self.min_duration:.1f} s, then press Stop."
            )
        t, p, q = self._trim(t, p, q)
        t, p, q = self._cut_pauses(t, p, q)
        length = float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1))) if len(p) > 1 else 0.0
        duration = float(t[-1] - t[0]) if len(t) > 1 else 0.0
        if duration < self.min_duration or length < self.min_path:
            raise RecordingTooShort(
                f"Recording too short: the hand moved {100 * length:.1f} cm in {duration:.2f} s; "
                f"a demonstration needs at least {100 * self.min_path:.0f} cm and "
                f"{self.min_duration:.1f} s of motion. Nothing was saved."
            )
        return Demo(name=name, t=t - t[0], p=p, q=q)

    def _trim(self, t: np.ndarray, p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Drop the still phase before the first motion and most of the one after the last."""
        speed = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.maximum(np.diff(t), 1e-9)
        moving = np.flatnonzero(speed > self.still_speed)
        if moving.size == 0:
            return t[:1], p[:1], q[:1]
        first = int(moving[0])  # last still sample before moving
        last = int(moving[-1]) + 1
        end = int(np.searchsorted(t, t[last] + self.keep_still_end, side="right"))
        sl = slice(first, max(end, last + 1))
        return t[sl], p[sl], q[sl]

    def _cut_pauses(self, t: np.ndarray, p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Shorten every still phase inside the recording to ``max_pause`` (times close up)."""
        if len(t) < 3:
            return t, p, q
        dt = np.diff(t)
        speed = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.maximum(dt, 1e-9)
        turn = _ROTATIONS.dist(q[:-1], q[1:]) / np.maximum(dt, 1e-9)
        still = (speed <= self.still_speed) & (turn <= self.still_turn_rate)  # per interval i -> i + 1
        keep = np.ones(len(t), dtype=bool)
        i = 0
        while i < len(still):
            if not still[i]:
                i += 1
                continue
            j = i
            while j < len(still) and still[j]:
                j += 1
            # intervals i .. j-1 are still: samples i+1 .. j-1 lie inside the pause
            if j < len(still):  # not the rest at the end, which _trim has already shortened
                held = np.cumsum(dt[i:j])
                drop = np.flatnonzero(held > self.max_pause) + i + 1
                keep[drop[drop < j]] = False
            i = j
        if keep.all():
            return t, p, q
        kept = np.flatnonzero(keep)
        # consecutive kept samples keep their spacing; across a cut, one sampling period
        gaps = np.where(np.diff(kept) == 1, np.diff(t[kept]), self.period)
        return t[0] + np.concatenate([[0.0], np.cumsum(gaps)]), p[kept], q[kept]
