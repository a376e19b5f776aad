"""The app's state, shared by every browser tab, and the real-time simulation loop.

:class:`Session` is the facade the GUI, :mod:`app.teaching.main`, :mod:`app.teaching.bench`,
:mod:`app.teaching.status` and the tests use. It owns the one simulation and puts together the
pieces that each own a part of the state:

- :class:`app.teaching.demos.DemoLibrary`: the demonstrations (through a :class:`app.teaching.storage.DemoStore`);
- :class:`app.teaching.skill_library.SkillLibrary`: the trained skill in memory and the saved skills
  (through a :class:`app.teaching.skills.SkillStore`); what depends on the mode (a playback stops
  before its skill is replaced or deleted, a training refuses a load, a loaded skill's training
  parameters) it asks of the session through small callbacks;
- one mode object of :mod:`app.teaching.modes` at a time (idle, recording, training, playing), each with
  its own state and per-step work and the actions it refuses (:meth:`app.teaching.modes.ModeState.refusal`,
  which the session asks before each action), beside the
  :class:`app.teaching.modes.HandleJog` and the :class:`app.teaching.modes.SkillGoal` (shared with the
  skill library), which outlast the modes;
- :class:`app.teaching.loop.RealtimeLoop`: the loop thread, its listeners and what it measures;
- :class:`app.teaching.notices.MessageLog`: the messages and the status line.

Viser runs GUI callbacks in a thread pool and the simulation loop runs in its own thread, so
every method takes one lock, shared by the pieces. User mistakes never raise: each action
returns a :class:`Notice` (also kept in :attr:`Session.notices`) that the GUI shows. The GUI
reads the state through :meth:`Session.view`, a snapshot taken under the lock in one go.

Skills
------
A training that succeeds is saved at once as the active skill ("skill 1", ...); on start the
session loads the active skill again, so Play works without Train. A skill whose files cannot be
written stays in memory, not saved (:attr:`Session.skill_record` has no ``uid``), and **Save as**
writes it once the folder is writable.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np

from app.robot.defaults import RUNTIME
from app.teaching import config
from app.teaching.config import InputError, check_point, check_quaternion
from app.teaching.demos import DemoLibrary
from app.teaching.loop import RealtimeLoop
from app.teaching.modes import (
    FIRST_DEMO_START,
    HAND_START,
    START_WORDS,
    Action,
    HandleJog,
    IdleMode,
    Mark,
    Mode,
    ModeState,
    PlayingMode,
    RecordingMode,
    SkillGoal,
    StartChoice,
    TrainingMode,
)
from app.teaching.notices import Level, MessageLog, Notice
from app.teaching.playback import Playback
from app.teaching.recorder import Recorder, RecordingTooShort
from app.teaching.skill_library import SkillLibrary
from app.teaching.skills import SkillRecord, SkillStore
from app.teaching.storage import Demo, DemoStore
from app.teaching.training import SkillFactory, TrainingJob
from app.teaching.view import Frame, PreparedDemos, SessionView
from sdsrm.manifolds import UnitQuaternion

__all__ = [
    "DEMONSTRATED_GOAL",
    "Frame",
    "Mark",
    "Mode",
    "Notice",
    "Session",
    "SessionView",
    "StartChoice",
    "demo_end_spread",
]

_ROTATIONS = UnitQuaternion()

#: Demos whose ends are further apart than this (m, rad) get a warning before training.
END_SPREAD_WARNING = (0.03, np.deg2rad(10.0))


def demo_end_spread(demos: list[Demo]) -> str | None:
    """A warning if the demos end far apart (a skill learns one goal, the mean of their ends), else None."""
    if len(demos) < 2:
        return None
    ends_p = np.array([d.p[-1] for d in demos])
    ends_q = np.array([d.q[-1] for d in demos])
    gap_p = max(float(np.linalg.norm(a - b)) for a in ends_p for b in ends_p)
    gap_q = max(float(_ROTATIONS.dist(a, b)) for a in ends_q for b in ends_q)
    if gap_p <= END_SPREAD_WARNING[0] and gap_q <= END_SPREAD_WARNING[1]:
        return None
    return (
        f"The {len(demos)} demos end {100 * gap_p:.0f} cm and {np.degrees(gap_q):.0f} deg apart: a skill "
        "has one goal, so the far ones will be bent towards it. Hide the demos of another motion "
        "(New skill puts them all aside)"
    )


#: The goal preset that means "the goal of the demonstrations".
DEMONSTRATED_GOAL = "demonstrated goal"


class Session:
    """Shared, thread-safe state of the teaching app.

    Parameters
    ----------
    store : DemoStore
        Where demos live on disk; loaded at construction.
    sim : SimLike
        The simulation (see :class:`app.robot.simlink.SimLink`); also needs ``step()``, ``dt``,
        ``link_poses()`` and ``push(force, duration)``.
    skill_factory : callable, optional
        Builds the learner; default :func:`app.teaching.training.default_skill_factory`.
    record_rate : float
        Sampling rate of recordings (Hz of simulation time).
    follow_stiffness : (float, float)
        Translational (N/m) and rotational (Nm/rad) stiffness with which the robot follows the
        handle: low, so the hand lags and moves smoothly like a hand-guided robot.
    hold_stiffness : (float, float)
        Stiffness (N/m, Nm/rad) with which the robot holds its pose when nothing moves it.
    handle_time_constant : float
        Low-pass filter (s) between the handle and the commanded pose (default
        ``RUNTIME.hand_guiding_time_constant_s`` of :mod:`app.robot.defaults`).
    auto_play : bool
        Start playback as soon as training ends.
    max_recording_s : float
        Recordings are stopped after this many seconds (default :data:`app.teaching.config.MAX_RECORDING_S`).
    skill_store : SkillStore, optional
        Where trained skills are saved; default ``skills/`` in the demo folder. Its active skill
        is loaded at construction.
    goal_presets : dict of str to (array (3,), array (4,)), optional
        Named goals the GUI offers beside :data:`DEMONSTRATED_GOAL` (e.g. the paper's moved rack).
    """

    def __init__(
        self,
        store: DemoStore,
        sim: Any,
        *,
        skill_factory: SkillFactory | None = None,
        record_rate: float = RUNTIME.demo_rate_hz,
        follow_stiffness: tuple[float, float] = RUNTIME.hand_guiding_stiffness,
        hold_stiffness: tuple[float, float] = RUNTIME.hold_stiffness,
        handle_time_constant: float = RUNTIME.hand_guiding_time_constant_s,
        auto_play: bool = True,
        max_recording_s: float = config.MAX_RECORDING_S,
        skill_store: SkillStore | None = None,
        goal_presets: dict[str, tuple[np.ndarray, np.ndarray]] | None = None,
    ) -> None:
        self.lock = threading.RLock()
        self.sim = sim
        self.skill_factory = skill_factory
        self.recorder = Recorder(record_rate)
        self.auto_play = auto_play
        self.max_recording_s = max_recording_s
        self._log = MessageLog()
        self.library = DemoLibrary(store, self.lock, self._log)
        self.goal_presets = {
            name: (
                check_point(p, f"The goal preset {name!r}"),
                check_quaternion(q, f"The orientation of the goal preset {name!r}"),
            )
            for name, (p, q) in (goal_presets or {}).items()
        }
        self.train_params: dict[str, Any] = dict(
            n_components=int(config.GAUSSIANS.default),
            gain=None,
            k_p_goal=config.GOAL_STIFFNESS.default,
            k_o_goal=config.GOAL_ROTATIONAL_STIFFNESS.default,
        )
        # the modes and what outlasts them
        self._jog = HandleJog(
            sim, follow_stiffness=follow_stiffness, hold_stiffness=hold_stiffness, time_constant=handle_time_constant
        )
        self._jog.hold_hand()
        self._mode: ModeState = IdleMode(self._jog)
        self._goal = SkillGoal()
        self.skill_library = SkillLibrary(
            skill_store if skill_store is not None else SkillStore(store.folder / "skills"),
            self.lock,
            self._log,
            self._goal,
            release=lambda: self._stop_playback(None),
            on_loaded=self._adopt_train_params,
        )
        self._last_job: TrainingJob | None = None
        self._last_playing: PlayingMode | None = None
        self.start_choice: StartChoice = FIRST_DEMO_START
        #: the playback speed's label (a key of :data:`app.teaching.config.PLAYBACK_SPEEDS`)
        self.speed_choice = config.DEFAULT_PLAYBACK_SPEED
        self.push_force_shown: np.ndarray | None = None
        self._push_shown_until = -1.0
        # wall time not yet simulated (less than one physics step)
        self._unsimulated_s = 0.0
        # timing, for the benchmark and the status line
        self.train_pressed_wall: float | None = None
        self.latency_train_to_motion: float | None = None
        self.loop: RealtimeLoop[Frame] = RealtimeLoop(
            self.advance, lambda: self.sim.time, self.frame, self._on_loop_error
        )
        self.reload()
        self.reload_skills()

    # ------------------------------------------------------------------------------------------
    # state, read by the GUI and the tests
    @property
    def mode(self) -> Mode:
        """``"idle"``, ``"recording"``, ``"training"`` or ``"playing"`` (see :mod:`app.teaching.modes`)."""
        return self._mode.name

    @property
    def store(self) -> DemoStore:
        """Where the demos live on disk."""
        return self.library.store

    @property
    def demos(self) -> list[Demo]:
        """Every demo, hidden ones too (the library's list: do not change it)."""
        return self.library.demos

    @property
    def unsaved(self) -> set[str]:
        """Uids of recordings kept in memory because their file could not be written."""
        return self.library.unsaved

    @property
    def deleted(self) -> list[tuple[Demo, Any]]:
        """Deleted demos and where their files went (last one last)."""
        return self.library.deleted

    @property
    def skill(self) -> Any:
        """The skill in memory, or None."""
        return self.skill_library.skill

    @property
    def report(self) -> dict[str, Any]:
        """The training report of the skill in memory (the library's dict: do not change it)."""
        return self.skill_library.report

    @property
    def skill_record(self) -> SkillRecord | None:
        """What is known about the skill in memory (``uid`` empty while it is not saved)."""
        return self.skill_library.record

    @property
    def skill_demos_prepared(self) -> PreparedDemos | None:
        """The demos the skill in memory was trained on, as the learner saw them (teaching view)."""
        return self.skill_library.demos_prepared

    @property
    def skill_records(self) -> list[SkillRecord]:
        """The saved skills, as listed in the GUI (the library's list: do not change it)."""
        return self.skill_library.records

    @property
    def skill_store(self) -> SkillStore:
        """Where the skills live on disk."""
        return self.skill_library.store

    @property
    def notices(self) -> deque[Notice]:
        """The recent messages, oldest first."""
        return self._log.notices

    @property
    def status(self) -> str:
        """The last message."""
        return self._log.status

    @property
    def revision(self) -> int:
        """Grows whenever something the GUI lists changes."""
        return self._log.revision

    @property
    def job(self) -> TrainingJob | None:
        """The running (or last) training job."""
        return self._last_job

    @property
    def playback(self) -> Playback | None:
        """The playback while playing, else None."""
        return self._mode.playback if isinstance(self._mode, PlayingMode) else None

    @property
    def last_trace(self) -> dict[str, np.ndarray] | None:
        """The trace of the last stopped playback, or None."""
        last = self._last_playing
        return None if last is None else last.final_trace

    @property
    def handle_p(self) -> np.ndarray:
        """Where the handle at the hand is (3,)."""
        return self._jog.handle_p

    @property
    def handle_q(self) -> np.ndarray:
        """The handle's orientation ``(w, x, y, z)`` (4,)."""
        return self._jog.handle_q

    @property
    def handle_version(self) -> int:
        """Grows when the handle is put back at the hand."""
        return self._jog.version

    @property
    def goal_p(self) -> np.ndarray | None:
        """The goal position in use (3,), None before a skill."""
        return self._goal.p

    @property
    def goal_q(self) -> np.ndarray | None:
        """The goal orientation in use ``(w, x, y, z)`` (4,), None before a skill."""
        return self._goal.q

    @property
    def learned_goal(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The goal the skill in memory learned, or None."""
        return self._goal.learned

    @property
    def frame_rate(self) -> float:
        """The frame rate the loop aims at (Hz)."""
        return self.loop.frame_rate

    @property
    def paused(self) -> bool:
        """Whether a playback is paused."""
        pb = self.playback
        return pb is not None and pb.paused

    def view(self) -> SessionView:
        """A read-only snapshot of what the GUI shows, taken under the lock in one go."""
        with self.lock:
            activity, progress = self._mode.activity()
            goal = None if self._goal.p is None or self._goal.q is None else (self._goal.p.copy(), self._goal.q.copy())
            learned = self._goal.learned
            return SessionView(
                mode=self.mode,
                paused=self.paused,
                status=self.status,
                notices=tuple(self.notices),
                activity=activity,
                progress=progress,
                frame_rate=self.loop.measured_frame_rate(),
                realtime_factor=self.loop.measured_realtime_factor(),
                revision=self.revision,
                demos=tuple(self.demos),
                unsaved=frozenset(self.unsaved),
                can_undo_delete=bool(self.deleted),
                start_options=tuple(self.start_options()),
                start_choice=self.start_choice,
                start_pose=self.start_pose(self.start_choice) if self.skill is not None else None,
                speed_choice=self.speed_choice,
                goal=goal,
                learned_goal=None if learned is None else (learned[0].copy(), learned[1].copy()),
                goal_presets=tuple(self.goal_preset_names()),
                skill=self.skill,
                skill_record=self.skill_record,
                skill_demos_prepared=self.skill_demos_prepared,
                report=dict(self.report),
                skill_records=tuple(self.skill_records),
                train_params=dict(self.train_params),
                auto_play=self.auto_play,
                handle_version=self._jog.version,
                handle_p=self._jog.handle_p.copy(),
                handle_q=self._jog.handle_q.copy(),
            )

    # ------------------------------------------------------------------------------------------
    # messages
    def notify(self, level: Level, text: str) -> Notice:
        """Record a message for the GUI and return it (made printable: see :mod:`app.teaching.text`)."""
        with self.lock:
            return self._log.notify(level, text)

    def _refused(self, action: Action) -> Notice | None:
        """The notice of the current mode's refusal of ``action`` (see :meth:`app.teaching.modes.ModeState.refusal`),
        or None if the mode lets it be done (lock held)."""
        refusal = self._mode.refusal(action)
        return None if refusal is None else self.notify(refusal.level, refusal.text)

    # ------------------------------------------------------------------------------------------
    # demos (see :class:`app.teaching.demos.DemoLibrary`)
    def reload(self) -> list[str]:
        """(Re)read the demos from the store; returns the messages about skipped files."""
        return self.library.reload()

    def visible_demos(self) -> list[Demo]:
        """Demos used for training and drawn in the scene."""
        return self.library.visible()

    def demo(self, uid: str) -> Demo | None:
        """The demo with this uid, or None."""
        return self.library.get(uid)

    def add_demo(self, demo: Demo) -> Demo:
        """Store a demo under a unique name and append it (see :meth:`app.teaching.demos.DemoLibrary.add`).

        Raises
        ------
        OSError
            If the file cannot be written; nothing is appended.
        """
        return self.library.add(demo)

    def save_unsaved(self) -> Notice:
        """Try again to write the demos kept in memory."""
        return self.library.save_unsaved()

    def rename_demo(self, uid: str, name: str) -> Notice:
        """Rename a demo (names stay unique)."""
        return self.library.rename(uid, name)

    def set_hidden(self, uid: str, hidden: bool) -> Notice:
        """Hide (keep but do not draw or train on) or show a demo."""
        return self.library.set_hidden(uid, hidden)

    def delete_demo(self, uid: str) -> Notice:
        """Delete a demo: its file moves to the store's ``trash/`` folder."""
        return self.library.delete(uid)

    def undo_delete(self) -> Notice:
        """Bring back the demo deleted last (its file returns from ``trash/``)."""
        return self.library.undo_delete()

    def new_skill(self) -> Notice:
        """Start a fresh set of demos: the visible ones are hidden (kept, and shown again at will)."""
        with self.lock:
            return self._refused("new skill") or self.library.put_aside()

    def import_bytes(self, filename: str, data: bytes) -> Notice:
        """Import demos from an uploaded file (JSON demo, JSON bundle or .npz)."""
        return self.library.import_bytes(filename, data)

    def export_bytes(self) -> bytes:
        """All demos (hidden ones too) as one bundle file (serialised without the session lock)."""
        return self.library.export_bytes()

    # ------------------------------------------------------------------------------------------
    # handle
    def set_handle(self, p: np.ndarray, q: np.ndarray) -> Notice | None:
        """The user moved the handle at the hand (idle: jog the robot; recording: guide it).

        Returns a notice only when the pose is refused (not finite, out of reach).
        """
        try:
            p, q = check_point(p, "The hand target"), check_quaternion(q, "The hand orientation")
        except InputError as exc:
            return self.notify("warning", str(exc))
        with self.lock:
            if isinstance(self._mode, (IdleMode, RecordingMode)):
                self._jog.move_handle(p, q)
            return None

    # ------------------------------------------------------------------------------------------
    # recording
    def start_recording(self) -> Notice:
        """Start sampling the hand; drag the handle to guide the robot."""
        with self.lock:
            refused = self._refused("record")
            if refused is not None:
                return refused
            self._stop_playback("Playback stopped for recording")
            self._mode = RecordingMode(self._jog, self.recorder, self.sim, self.max_recording_s)
            return self.notify("info", "Recording: drag the handle at the hand, then press Stop")

    def stop_recording(self, name: str | None = None) -> Notice:
        """Stop and save the recording (or explain why it was not kept)."""
        with self.lock:
            if not isinstance(self._mode, RecordingMode):
                return self.notify("info", "Not recording")
            recorder = self._mode.recorder
            self._mode = IdleMode(self._jog)
            try:
                demo = recorder.stop(name=name or self.library.next_recording_name())
            except RecordingTooShort as exc:
                return self.notify("warning", str(exc))
            return self.library.add_recording(demo)

    # ------------------------------------------------------------------------------------------
    # training
    def set_train_params(self, **params: Any) -> None:
        """Set ``n_components``, ``gain`` (None: automatic), ``k_p_goal``, ``k_o_goal`` for the next training.

        Raises
        ------
        KeyError
            For an unknown parameter.
        InputError
            For a value outside the range of :mod:`app.teaching.config` (nothing is changed).
        """
        with self.lock:
            unknown = set(params) - set(self.train_params)
            if unknown:
                raise KeyError(
                    f"unknown training parameter(s) {sorted(unknown)}; available: {sorted(self.train_params)}"
                )
            checked = dict(params)
            if "n_components" in params:
                checked["n_components"] = config.GAUSSIANS.check(params["n_components"], "Gaussians")
            if params.get("gain") is not None:
                checked["gain"] = config.GAIN.check(params["gain"], "Gain k")
                if checked["gain"] == 0.0:
                    checked["gain"] = None
            if "k_p_goal" in params:
                checked["k_p_goal"] = config.GOAL_STIFFNESS.check(params["k_p_goal"], "Goal stiffness")
            if "k_o_goal" in params:
                checked["k_o_goal"] = config.GOAL_ROTATIONAL_STIFFNESS.check(
                    params["k_o_goal"], "Goal rotational stiffness"
                )
            self.train_params.update(checked)

    def set_auto_play(self, on: bool) -> None:
        """Whether a playback starts as soon as a training ends."""
        with self.lock:
            self.auto_play = bool(on)

    def train(self) -> Notice:
        """Start training on the visible demos in the background."""
        with self.lock:
            self.train_pressed_wall = time.perf_counter()
            self.latency_train_to_motion = None
            refused = self._refused("train")
            if refused is not None:
                return refused
            demos = self.visible_demos()
            if not demos:
                hidden = len(self.demos)
                hint = f" ({hidden} hidden demo(s): show them first)" if hidden else ""
                return self.notify("error", f"No demonstration to train on{hint}: record one or import a demo file")
            spread = demo_end_spread(demos)
            if spread is not None:
                self.notify("warning", spread)
            self._stop_playback("Playback stopped for training")
            job = TrainingJob(demos, **self.train_params, skill_factory=self.skill_factory, on_done=self._on_trained)
            self._last_job = job
            self._mode = TrainingMode(job)
            job.start()
            k = self.train_params["n_components"]
            return self.notify("info", f"Training on {len(demos)} demo(s) with {k} Gaussians...")

    def _on_trained(self, job: TrainingJob) -> None:
        with self.lock:
            if job is not self._last_job:
                return
            self._mode = IdleMode(self._jog)
            if job.status != "done":
                self.notify("error", job.message)
                return
            to_save, record = self.skill_library.use_trained(job, self.library.as_saved_in_skill(job.demos))
            self.notify("success", job.message)
            if self.auto_play:
                self.play()
        # The playback runs while the files are written.
        self.skill_library.save_files(to_save, record, replaces=record)

    # ------------------------------------------------------------------------------------------
    # saved skills (see :class:`app.teaching.skill_library.SkillLibrary`)
    def reload_skills(self) -> list[str]:
        """(Re)read the list of saved skills and load the active one; returns the messages."""
        # The active skill does not replace one that trains or plays.
        return self.skill_library.reload(may_use=lambda: not isinstance(self._mode, (TrainingMode, PlayingMode)))

    def skills(self) -> list[SkillRecord]:
        """The saved skills, in file order."""
        with self.lock:
            return list(self.skill_library.records)

    def skill_by_uid(self, uid: str) -> SkillRecord | None:
        """The saved skill with this uid, or None."""
        return self.skill_library.get(uid)

    @property
    def skill_saved(self) -> bool:
        """Whether the skill in memory is saved (False when there is none)."""
        return self.skill_library.saved

    def _adopt_train_params(self, record: SkillRecord) -> None:
        """Take the training parameters of a loaded skill for the next training, where valid."""
        known = {k: v for k, v in record.train_params.items() if k in self.train_params}
        try:
            self.set_train_params(**known)
        except InputError:
            pass  # the sliders keep their values; the skill itself is loaded as it was saved

    def save_skill(self, name: str | None = None) -> Notice:
        """Save the skill in memory under a new name (default: its own) and make that the active one."""
        return self.skill_library.save(name)

    def load_skill(self, uid: str) -> Notice:
        """Make a saved skill the one in memory and the active one (a playback stops; refused while training)."""
        return self.skill_library.load(uid, refusal=lambda: self._refused("load skill"))

    def rename_skill(self, uid: str, name: str) -> Notice:
        """Rename a saved skill (names stay unique)."""
        return self.skill_library.rename(uid, name)

    def delete_skill(self, uid: str) -> Notice:
        """Delete a saved skill: its files move to ``trash/``; if it is in memory it is unloaded (a playback stops)."""
        return self.skill_library.delete(uid)

    # ------------------------------------------------------------------------------------------
    # playback
    def start_options(self) -> list[StartChoice]:
        """Where a playback may start: the hand where it is, the first visible demo's start, or a visible demo's."""
        with self.lock:
            return [HAND_START, FIRST_DEMO_START] + [StartChoice("demo", d.uid) for d in self.visible_demos()]

    def choose_start(self, choice: StartChoice) -> None:
        """Where the next playback starts (and the predicted path begins); see :meth:`start_options`."""
        with self.lock:
            self.start_choice = choice

    def _start_pose(self, choice: StartChoice) -> tuple[np.ndarray, np.ndarray] | None:
        """The first pose of the demo ``choice`` names, or None for the hand (or a demo not shown)."""
        visible = self.visible_demos()
        if choice.kind == "first demo" and visible:
            return visible[0].p[0], visible[0].q[0]
        if choice.kind == "demo":
            demo = next((d for d in visible if d.uid == choice.demo_uid), None)
            if demo is not None:
                return demo.p[0], demo.q[0]
        return None

    def start_pose(self, choice: StartChoice) -> tuple[np.ndarray, np.ndarray]:
        """Where a playback from ``choice`` (see :meth:`start_options`) starts: a demo's start or the hand."""
        with self.lock:
            pose = self._start_pose(choice)
            return pose if pose is not None else self.hand_pose()

    def hand_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The simulated hand's pose now: position (3,) and orientation ``(w, x, y, z)`` (4,)."""
        with self.lock:
            p, q = self.sim.ee_pose()
            return np.array(p, float), np.array(q, float)

    def play(self, start: StartChoice | str | None = None) -> Notice:
        """Run the trained skill from ``start``: one of :meth:`start_options`, or a word of
        :data:`app.teaching.modes.START_WORDS` (``"current pose"``, ``"first demo"``); None: the chosen start."""
        with self.lock:
            choice = START_WORDS.get(start, None) if isinstance(start, str) else start
            if start is not None and choice not in self.start_options():
                return self.notify("warning", f"Cannot start from {start!r}: choose one of the listed starts")
            if self.skill is None:
                return self._refused("play without a skill") or self.notify(
                    "warning", "Train a skill first (press Train)"
                )
            refused = self._refused("play")
            if refused is not None:
                return refused
            self._stop_playback(None)
            choice = choice or self.start_choice
            try:
                playback = Playback(self.skill, self.sim, start_pose=self._start_pose(choice))
            except Exception as exc:  # noqa: BLE001 - a learner error must not kill the GUI
                return self.notify("error", f"Could not start the playback: {type(exc).__name__}: {exc}")
            playback.speed = config.PLAYBACK_SPEEDS[self.speed_choice]
            self._mode = self._last_playing = PlayingMode(playback)
            return self.notify("info", f"Playing from {self._start_words(choice)}")

    def _start_words(self, choice: StartChoice) -> str:
        """A start in words, for the messages."""
        if choice.kind == "hand":
            return "current pose"
        if choice.kind == "first demo":
            return "first demo"
        demo = self.demo(choice.demo_uid)
        return f"start of {demo.name if demo is not None else choice.demo_uid}"

    def _stop_playback(self, message: str | None) -> None:
        """If a playback runs: end it, hold the hand where it is and go idle (lock held)."""
        if not isinstance(self._mode, PlayingMode):
            return
        self._mode.stop(message or "Stopped")
        self._mode = IdleMode(self._jog)
        self._jog.hold_hand()
        if message:
            self.notify("info", message)

    def stop(self) -> Notice:
        """The Stop button: end the recording or the playback."""
        with self.lock:
            refused = self._refused("stop")
            if refused is not None:
                return refused
            if isinstance(self._mode, RecordingMode):
                return self.stop_recording()
            self._stop_playback(None)
            return self.notify("info", "Playback stopped")

    def set_speed(self, choice: str) -> Notice:
        """Play at one of the speeds of :data:`app.teaching.config.PLAYBACK_SPEEDS` (also during playback)."""
        if choice not in config.PLAYBACK_SPEEDS:
            return self.notify(
                "warning", f"Unknown speed {choice!r}; choose one of {', '.join(config.PLAYBACK_SPEEDS)}"
            )
        with self.lock:
            self.speed_choice = choice
            if self.playback is not None:
                self.playback.speed = config.PLAYBACK_SPEEDS[choice]
            return self.notify("info", f"Speed: {choice}")

    def pause(self) -> Notice:
        """Hold the robot where the playback has brought it (see :meth:`resume`)."""
        with self.lock:
            pb = self.playback
            if pb is None or not pb.running:
                return self.notify("info", "Nothing to pause: press Play first")
            pb.pause()
            return self.notify("info", "Paused: the robot holds its pose (Resume to go on)")

    def resume(self) -> Notice:
        """Continue a paused playback."""
        with self.lock:
            pb = self.playback
            if pb is None or not pb.paused:
                return self.notify("info", "Nothing to resume")
            pb.resume()
            return self.notify("info", "Resumed")

    def toggle_play(self) -> Notice:
        """Play, pause or resume, whichever comes next (the space key)."""
        with self.lock:
            if self.paused:
                return self.resume()
            if self.playback is not None and self.playback.running:
                return self.pause()
            return self.play()

    def marks_copy(self) -> list[Mark]:
        """The pushes and goal changes of the current (or last) playback, oldest first."""
        with self.lock:
            return [] if self._last_playing is None else list(self._last_playing.marks)

    @property
    def marks(self) -> list[Mark]:
        """The pushes and goal changes of the current (or last) playback (a copy)."""
        return self.marks_copy()

    # ------------------------------------------------------------------------------------------
    # goal
    def set_goal(self, p: np.ndarray, q: np.ndarray) -> Notice | None:
        """Switch the goal (position and orientation ``(w, x, y, z)``), live during playback.

        Returns a notice only when the goal is refused (not finite, out of reach); the goal
        then stays as it was.
        """
        try:
            p, q = check_point(p, "The goal"), check_quaternion(q, "The goal orientation")
        except InputError as exc:
            return self.notify("warning", str(exc))
        with self.lock:
            self._mark_goal_change(p)
            self._goal.choose(p, q, self.skill)
            self._log.changed()
            return None

    def _mark_goal_change(self, new_p: np.ndarray) -> None:
        if isinstance(self._mode, PlayingMode) and self._goal.p is not None:
            self._mode.mark_goal_change(self._goal.p, new_p)

    def goal_preset_names(self) -> list[str]:
        """The goals the GUI offers: the demonstrated one, then the presets."""
        return [DEMONSTRATED_GOAL, *self.goal_presets]

    def use_goal_preset(self, name: str) -> Notice:
        """Switch to a named goal (see :meth:`goal_preset_names`), live during playback."""
        if name == DEMONSTRATED_GOAL:
            return self.reset_goal()
        if name not in self.goal_presets:
            return self.notify("warning", f"Unknown goal {name!r}; choose one of {', '.join(self.goal_preset_names())}")
        with self.lock:
            if self.skill is None:
                return self.notify("info", "Train a skill first: a goal is where a skill ends")
            p, q = self.goal_presets[name]
            refused = self.set_goal(p, q)
            return refused or self.notify("info", f"Goal: {name}")

    def reset_goal(self) -> Notice:
        """Back to the demonstrated goal."""
        with self.lock:
            learned = self._goal.learned
            if learned is None or self.skill is None:
                return self.notify("info", "No trained skill yet")
            self._mark_goal_change(learned[0])
            self._goal.reset(self.skill)
            return self.notify("info", "Goal reset to the demonstrated one")

    # ------------------------------------------------------------------------------------------
    # push
    def push(self, force: np.ndarray, duration: float = config.PUSH_DURATION.default) -> Notice:
        """Push the hand with ``force`` (N, at most :data:`app.teaching.config.PUSH_FORCE`) for ``duration`` s."""
        try:
            force = np.array(force, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            return self.notify("warning", f"A push force must be three numbers (N), got {force!r}")
        if force.shape != (3,) or not np.all(np.isfinite(force)):
            return self.notify("warning", f"A push force must be three finite numbers (N), got {force.tolist()}")
        try:
            config.PUSH_FORCE.check(float(np.linalg.norm(force)), "The push force")
            config.PUSH_DURATION.check(duration, "The push duration")
        except InputError as exc:
            return self.notify("warning", str(exc))
        with self.lock:
            self.sim.push(force, duration)
            self.push_force_shown = force.copy()
            # A push of a quarter second is over before the eye finds the arrow.
            self._push_shown_until = self.sim.time + max(duration, config.PUSH_SHOWN_S)
            if isinstance(self._mode, PlayingMode):
                self._mode.mark_push(force)
            return self.notify("info", f"Pushed the hand with {np.linalg.norm(force):.0f} N for {duration:.2f} s")

    # ------------------------------------------------------------------------------------------
    # simulation
    def advance(self, wall_dt: float, *, max_steps: int = 250) -> int:
        """Advance the simulation by ``wall_dt`` seconds (at most ``max_steps`` physics steps).

        Returns the number of physics steps taken.
        """
        with self.lock:
            sim = self.sim
            self._unsimulated_s += wall_dt
            n = int(self._unsimulated_s / sim.dt)
            if n > max_steps:
                n = max_steps
                self._unsimulated_s = 0.0  # the simulation is behind real time: drop the backlog
            else:
                self._unsimulated_s -= n * sim.dt
            for _ in range(n):
                mode = self._mode
                mode.before_step(sim.dt)
                sim.step()
                mode.after_step(sim)
            self._note_train_to_motion()
            if isinstance(self._mode, RecordingMode) and self._mode.over_time():
                self.stop_recording()
            if self.push_force_shown is not None and sim.time > self._push_shown_until:
                self.push_force_shown = None
            return n

    def _note_train_to_motion(self) -> None:
        """Keep the wall time from the Train press to the first command of the playback it led to.

        Only a playback that moved after the press counts; the moment comes from the playback
        itself, so it does not matter how long the training thread still takes to finish.
        """
        pb, pressed = self.playback, self.train_pressed_wall
        if (
            self.latency_train_to_motion is None
            and pressed is not None
            and pb is not None
            and pb.moved_wall is not None
            and pb.moved_wall >= pressed
        ):
            self.latency_train_to_motion = pb.moved_wall - pressed

    def frame(self) -> Frame:
        """Snapshot of what the scene draws."""
        with self.lock:
            p, q = self.sim.ee_pose()
            pb = self.playback
            d = pb.desired if pb is not None else None
            return Frame(
                sim_time=self.sim.time,
                link_poses=self.sim.link_poses(),
                ee_p=np.array(p),
                ee_q=np.array(q),
                mode=self.mode,
                K_p=None if d is None else np.array(d.K_p),
                desired_p=None if d is None else np.array(d.p),
                desired_q=None if d is None else np.array(d.q),
                recording_path=self._mode.path() if isinstance(self._mode, RecordingMode) else None,
                trace=None,
                revision=self.revision,
                push_force=None if self.push_force_shown is None else self.push_force_shown.copy(),
                handle_version=self._jog.version,
                handle_p=self._jog.handle_p.copy(),
                handle_q=self._jog.handle_q.copy(),
            )

    def summary(self) -> dict[str, Any]:
        """A small, JSON-ready summary of the state (what :mod:`app.teaching.status` publishes).

        Keys: ``mode``, ``demos`` and ``visible_demos`` (counts), ``skill_trained``, ``skill``
        (the name of the skill in memory, or None), ``skill_saved``, ``skills`` (saved skills, count),
        ``sim_time`` (s), ``hand_position`` (m, base frame), ``handle_position`` (m: the hand
        handle, which the hand follows when it is dragged), ``goal_position`` (m) and
        ``goal_orientation`` (``w, x, y, z``), None before a skill, ``paused``, ``speed`` (skill
        seconds per second), ``frame_rate`` (Hz), ``realtime_factor``, ``notice`` (the last
        message: ``id``, ``level``, ``text``, or None).
        """
        with self.lock:
            p, _ = self.sim.ee_pose()
            last = self.notices[-1] if self.notices else None
            goal_p, goal_q = self._goal.p, self._goal.q
            return {
                "mode": self.mode,
                "demos": len(self.demos),
                "visible_demos": sum(not d.hidden for d in self.demos),
                "skill_trained": self.skill is not None,
                "skill": None if self.skill_record is None else self.skill_record.name,
                "skill_saved": self.skill_saved,
                "skills": len(self.skill_records),
                "sim_time": float(self.sim.time),
                "hand_position": [float(v) for v in p],
                "handle_position": [float(v) for v in self._jog.handle_p],
                "goal_position": None if goal_p is None else [float(v) for v in goal_p],
                "goal_orientation": None if goal_q is None else [float(v) for v in goal_q],
                "paused": self.paused,
                "speed": config.PLAYBACK_SPEEDS[self.speed_choice],
                "frame_rate": self.measured_frame_rate(),
                "realtime_factor": self.measured_realtime_factor(),
                "notice": None if last is None else {"id": last.id, "level": last.level, "text": last.text},
            }

    def activity(self) -> tuple[str, float | None]:
        """What the current mode is doing, in words, and the training progress (0..1) or None."""
        with self.lock:
            return self._mode.activity()

    def trace_arrays(self) -> dict[str, np.ndarray] | None:
        """The current (or last) playback's trace as arrays, or None."""
        with self.lock:
            return None if self._last_playing is None else self._last_playing.trace()

    # ------------------------------------------------------------------------------------------
    # the real-time loop (see :class:`app.teaching.loop.RealtimeLoop`)
    def add_frame_listener(self, fn: Callable[[Frame], None]) -> None:
        """Call ``fn(frame)`` from the loop thread after each frame's physics."""
        self.loop.add_listener(fn)

    def start_loop(self, frame_rate: float = RUNTIME.loop_rate_hz) -> None:
        """Start the real-time loop thread (physics, then the listeners, ``frame_rate`` times a second)."""
        self.loop.start(frame_rate)

    def stop_loop(self) -> None:
        """Stop the loop thread and wait for it."""
        self.loop.stop()

    def _on_loop_error(self, exc: Exception) -> None:
        """The simulation raised: stop a playback (it may be the cause) and tell the user."""
        with self.lock:
            self._stop_playback(None)
        self.notify("error", f"Simulation error: {type(exc).__name__}: {exc}")

    def measured_frame_rate(self) -> float:
        """Frames per second of the loop over the last two seconds."""
        return self.loop.measured_frame_rate()

    def measured_realtime_factor(self) -> float:
        """Simulation seconds per wall second over the loop's recent frames."""
        return self.loop.measured_realtime_factor()
