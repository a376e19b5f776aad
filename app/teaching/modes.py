"""What the teaching app does in each mode, one object per mode, each owning its state and its per-step work.

A :class:`app.teaching.session.Session` is in exactly one mode at a time:

``IdleMode``       the robot holds its pose; the handle at the hand jogs it (compliantly)
``RecordingMode``  the robot follows the handle compliantly and its hand pose is sampled
``TrainingMode``   a :class:`app.teaching.training.TrainingJob` runs; the robot holds its pose
``PlayingMode``    a :class:`app.teaching.playback.Playback` drives the robot with the learned skill

Every mode is a :class:`ModeState`: it has :meth:`before_step` (called before each physics step)
and :meth:`after_step` (after it), says what it is doing in words (:meth:`activity`) and which
user actions it refuses, with the message the user sees (:meth:`refusal`). Beside the modes live the
pieces that outlast them: the :class:`HandleJog` (the handle at the hand and the pose commanded
towards it), the :class:`SkillGoal` (the goal of the skill in memory) and the
:class:`StartChoice` (where a playback starts).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np

from app.teaching.playback import Playback
from app.teaching.recorder import Recorder
from app.teaching.training import TrainingJob
from sdsrm.manifolds import quat_slerp

Mode = Literal["idle", "recording", "training", "playing"]

#: What the user may ask for that a mode may refuse. ``"play without a skill"`` is Play while no
#: skill is in memory (during the first training, say).
Action = Literal["record", "train", "play", "play without a skill", "stop", "new skill", "load skill"]

#: Goal changes closer together than this (s) are one mark in the plots (a drag sends many).
GOAL_MARK_MERGE_S = 0.5


@dataclass(frozen=True)
class StartChoice:
    """Where a playback starts.

    Attributes
    ----------
    kind : {"hand", "first demo", "demo"}
        The hand where it is, the start of the first visible demo, or the start of one demo.
    demo_uid : str
        The demo, for ``kind == "demo"``; empty otherwise.
    """

    kind: Literal["hand", "first demo", "demo"]
    demo_uid: str = ""


#: The hand where it is.
HAND_START = StartChoice("hand")
#: The start of the first visible demo.
FIRST_DEMO_START = StartChoice("first demo")
#: The fixed starts by the words a script may use for them (``Session.play("current pose")``).
START_WORDS = {"current pose": HAND_START, "first demo": FIRST_DEMO_START}


class HandleJog:
    """The handle at the hand and the pose commanded towards it, low-pass filtered.

    Parameters
    ----------
    sim : SimLike
        The simulation whose hand the handle moves.
    follow_stiffness : (float, float)
        Translational (N/m) and rotational (Nm/rad) stiffness with which the hand follows the
        handle: low, so the hand lags and moves smoothly like a hand-guided robot.
    hold_stiffness : (float, float)
        Stiffness (N/m, Nm/rad) with which the hand is held when nothing moves it.
    time_constant : float
        Low-pass filter (s) between the handle and the commanded pose.
    """

    def __init__(
        self,
        sim: Any,
        *,
        follow_stiffness: tuple[float, float],
        hold_stiffness: tuple[float, float],
        time_constant: float,
    ) -> None:
        self._sim = sim
        self.follow_stiffness = follow_stiffness
        self.hold_stiffness = hold_stiffness
        self.time_constant = time_constant
        #: grows when the handle is put back at the hand, so the GUI moves its gizmo there
        self.version = 0
        p, q = sim.ee_pose()
        #: where the user put the handle: position (3,) and orientation ``(w, x, y, z)`` (4,)
        self.handle_p, self.handle_q = np.array(p, float), np.array(q, float)
        self._commanded_p, self._commanded_q = np.array(p, float), np.array(q, float)

    def hold(self, p: np.ndarray, q: np.ndarray, stiffness: tuple[float, float] | None = None) -> None:
        """Command the pose ``p`` (3,), ``q`` (4,) at rest, at ``stiffness`` (default: the hold stiffness)."""
        kp, ko = stiffness or self.hold_stiffness
        self._sim.set_target(np.asarray(p, float), np.asarray(q, float), None, None, kp * np.eye(3), ko * np.eye(3))

    def move_handle(self, p: np.ndarray, q: np.ndarray) -> None:
        """The user moved the handle to ``p`` (3,), ``q`` (4,) (already checked)."""
        self.handle_p, self.handle_q = np.array(p, float), np.array(q, float)

    def follow(self, dt: float) -> None:
        """Move the commanded pose ``dt`` seconds towards the handle and command it, softly."""
        a = min(1.0, dt / self.time_constant)
        self._commanded_p = self._commanded_p + a * (self.handle_p - self._commanded_p)
        self._commanded_q = quat_slerp(self._commanded_q, self.handle_q, a)
        self.hold(self._commanded_p, self._commanded_q, self.follow_stiffness)

    def reset_to_hand(self) -> None:
        """Put the handle and the commanded pose where the hand is."""
        self.version += 1
        p, q = self._sim.ee_pose()
        self.handle_p, self.handle_q = np.array(p, float), np.array(q, float)
        self._commanded_p, self._commanded_q = np.array(p, float), np.array(q, float)

    def hold_hand(self) -> None:
        """Put the handle at the hand and hold the hand there, firmly."""
        self.reset_to_hand()
        self.hold(self.handle_p, self.handle_q)


class SkillGoal:
    """The goal of the skill in memory: the learned one, or one the user chose.

    Attributes
    ----------
    p : array, shape (3,) or None
        The goal position (m); None before a skill.
    q : array, shape (4,) or None
        The goal orientation ``(w, x, y, z)``; None before a skill.
    learned : (array (3,), array (4,)) or None
        The goal the skill learned from its demos.
    """

    def __init__(self) -> None:
        self.p: np.ndarray | None = None
        self.q: np.ndarray | None = None
        self.learned: tuple[np.ndarray, np.ndarray] | None = None
        self._user_set = False

    def adopt(self, skill: Any) -> None:
        """A new skill is in memory: a goal the user chose stays, else the goal is the learned one."""
        self.learned = (
            np.array(skill.goal_position, float).copy(),
            np.array(skill.goal_orientation, float).copy(),
        )
        if self.p is not None and self.q is not None and self._user_set:
            self.apply(skill)
        else:
            self.p, self.q = (x.copy() for x in self.learned)

    def choose(self, p: np.ndarray, q: np.ndarray, skill: Any) -> None:
        """The user moved the goal to ``p`` (3,), ``q`` (4,) (already checked); ``skill`` may be None."""
        self.p, self.q = np.array(p, float), np.array(q, float)
        self._user_set = True
        if skill is not None:
            self.apply(skill)

    def reset(self, skill: Any) -> None:
        """Back to the learned goal (call only with a skill)."""
        assert self.learned is not None
        self._user_set = False
        self.p, self.q = (x.copy() for x in self.learned)
        self.apply(skill)

    def forget_learned(self) -> None:
        """The skill in memory was unloaded."""
        self.learned = None

    def apply(self, skill: Any) -> None:
        """Give ``skill`` this goal."""
        assert self.p is not None and self.q is not None
        skill.goal_position = self.p.copy()
        skill.goal_orientation = self.q.copy()


@dataclass(frozen=True)
class Mark:
    """Something the user did during a playback, for the plots.

    Attributes
    ----------
    t : float
        Seconds since the playback started (the plots' time axis).
    kind : {"push", "goal"}
    size : float
        The push force (N), or how far the goal moved (m).
    """

    t: float
    kind: Literal["push", "goal"]
    size: float


@dataclass(frozen=True)
class Refusal:
    """Why a mode does not do an action now: the message the user sees and its level."""

    level: Literal["info", "warning"]
    text: str


class ModeState:
    """What every mode has: a name, the per-step work and the actions it refuses.

    Each mode lists its refusals in :attr:`refusals`; an action it does not list is done (the
    session may still stop the mode first, e.g. a playback before a recording).
    """

    name: ClassVar[Mode]
    #: the actions this mode refuses, with what the user is told
    refusals: ClassVar[Mapping[Action, Refusal]] = {}

    def before_step(self, dt: float) -> None:
        """Called before each physics step of ``dt`` seconds."""

    def after_step(self, sim: Any) -> None:
        """Called after each physics step."""

    def activity(self) -> tuple[str, float | None]:
        """What the mode is doing, in words, and a progress (0..1) or None."""
        return "", None

    def refusal(self, action: Action) -> Refusal | None:
        """Why ``action`` is not done in this mode, or None if it may be."""
        return self.refusals.get(action)


#: The answer to Stop when nothing records or plays.
_NOTHING_TO_STOP = Refusal("info", "Nothing to stop")


class IdleMode(ModeState):
    """The robot holds its pose; the handle jogs it.

    Parameters
    ----------
    jog : HandleJog
    """

    name: ClassVar[Mode] = "idle"
    refusals: ClassVar[Mapping[Action, Refusal]] = {"stop": _NOTHING_TO_STOP}

    def __init__(self, jog: HandleJog) -> None:
        self.jog = jog

    def before_step(self, dt: float) -> None:
        """Follow the handle."""
        self.jog.follow(dt)

    def after_step(self, sim: Any) -> None:
        """Nothing to do."""

    def activity(self) -> tuple[str, float | None]:
        """Nothing to tell."""
        return "", None


class RecordingMode(ModeState):
    """The robot follows the handle and its hand pose is sampled.

    Parameters
    ----------
    jog : HandleJog
        Put back at the hand when the recording starts.
    recorder : Recorder
        Started at ``sim.time``.
    sim : SimLike
    max_duration_s : float
        Longer recordings are stopped (see :meth:`over_time`).
    """

    name: ClassVar[Mode] = "recording"
    refusals: ClassVar[Mapping[Action, Refusal]] = {
        "record": Refusal("info", "Already recording: drag the handle, then press Stop"),
        "train": Refusal("warning", "Stop the recording before training"),
        "play": Refusal("warning", "Stop the recording before playing"),
        "new skill": Refusal("warning", "Wait until the recording ends"),
    }

    def __init__(self, jog: HandleJog, recorder: Recorder, sim: Any, max_duration_s: float) -> None:
        self.jog = jog
        self.recorder = recorder
        self.max_duration_s = max_duration_s
        jog.reset_to_hand()
        recorder.start(sim.time)

    def before_step(self, dt: float) -> None:
        """Follow the handle."""
        self.jog.follow(dt)

    def after_step(self, sim: Any) -> None:
        """Sample the hand."""
        p, q = sim.ee_pose()
        self.recorder.sample(sim.time, p, q)

    def over_time(self) -> bool:
        """Whether the recording has run longer than allowed."""
        return self.recorder.elapsed > self.max_duration_s

    def path(self) -> np.ndarray:
        """The hand positions sampled so far, shape (n, 3)."""
        return self.recorder.path()

    def activity(self) -> tuple[str, float | None]:
        """The length of the recording."""
        return f"{self.recorder.elapsed:.1f} s, {self.recorder.n_samples} samples", None


class TrainingMode(ModeState):
    """A training job runs in its thread; the robot holds its pose.

    Parameters
    ----------
    job : TrainingJob
        Not yet started.
    """

    name: ClassVar[Mode] = "training"
    # The skill in memory is about to change: nothing may start, nor replace it.
    refusals: ClassVar[Mapping[Action, Refusal]] = {
        "record": Refusal("warning", "Wait until training ends before recording"),
        "train": Refusal("info", "Training is already running"),
        "play": Refusal("warning", "Wait until training ends"),
        "play without a skill": Refusal("warning", "Training is still running"),
        "stop": _NOTHING_TO_STOP,
        "new skill": Refusal("warning", "Wait until the training ends"),
        "load skill": Refusal("warning", "Wait until training ends"),
    }

    def __init__(self, job: TrainingJob) -> None:
        self.job = job

    def before_step(self, dt: float) -> None:
        """Nothing to do: the hand is held where it was."""

    def after_step(self, sim: Any) -> None:
        """Nothing to do."""

    def activity(self) -> tuple[str, float | None]:
        """The job's message and progress (0..1)."""
        return self.job.message, float(self.job.progress)


class PlayingMode(ModeState):
    """A playback drives the robot; pushes and goal changes are marked for the plots.

    Parameters
    ----------
    playback : Playback
    """

    name: ClassVar[Mode] = "playing"

    def __init__(self, playback: Playback) -> None:
        self.playback = playback
        #: pushes and goal changes, oldest first
        self.marks: list[Mark] = []
        #: the trace once the playback stopped (see :meth:`stop`)
        self.final_trace: dict[str, np.ndarray] | None = None

    def before_step(self, dt: float) -> None:
        """Nothing to do: the playback commands after each step."""

    def after_step(self, sim: Any) -> None:
        """Let the playback command the next pose."""
        self.playback.tick()

    def activity(self) -> tuple[str, float | None]:
        """The playback's message."""
        return self.playback.message, None

    def trace(self) -> dict[str, np.ndarray]:
        """The trace so far (or the final one), as :meth:`app.teaching.playback.Trace.arrays`."""
        return self.final_trace if self.final_trace is not None else self.playback.trace.arrays()

    def stop(self, message: str) -> None:
        """End the playback and keep its trace."""
        self.playback.stop(message)
        self.final_trace = self.playback.trace.arrays()

    def mark_push(self, force: np.ndarray) -> None:
        """A push of ``force`` (3,) N now."""
        self.marks.append(Mark(self.playback.elapsed, "push", float(np.linalg.norm(force))))

    def mark_goal_change(self, old_p: np.ndarray, new_p: np.ndarray) -> None:
        """The goal moved from ``old_p`` to ``new_p`` (3,); changes in quick succession are one mark."""
        t = self.playback.elapsed
        moved = float(np.linalg.norm(np.asarray(new_p) - np.asarray(old_p)))
        last = next((m for m in reversed(self.marks) if m.kind == "goal"), None)
        if last is not None and t - last.t <= GOAL_MARK_MERGE_S:
            self.marks[self.marks.index(last)] = Mark(last.t, "goal", last.size + moved)
        elif moved > 0.0:
            self.marks.append(Mark(t, "goal", moved))
