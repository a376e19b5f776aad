"""The app's state, shared by every browser tab, and the real-time simulation loop.

:class:`Session` owns the one simulation, the demonstrations (through a
:class:`app.storage.DemoStore`), the recorder, the training job, the trained skill and the
playback, and the saved skills (through a :class:`app.skills.SkillStore`). Viser runs GUI
callbacks in a thread pool and the simulation loop runs in its own thread, so every method
takes :attr:`Session.lock`. User mistakes never raise: each action
returns a :class:`Notice` (also appended to :attr:`Session.notices`) that the GUI shows.

Skills
------
A training that succeeds is saved at once as the active skill ("skill 1", ...); on start the
session loads the active skill again, so Play works without Train. A skill whose files cannot be
written stays in memory, not saved (:attr:`Session.skill_record` has no ``uid``), and **Save as**
writes it once the folder is writable.

Modes
-----
``"idle"``       the robot holds its pose; the handle at the hand moves it (compliantly)
``"recording"``  the robot follows the handle compliantly and its hand pose is sampled
``"training"``   a :class:`app.training.TrainingJob` runs; the robot holds its pose
``"playing"``    a :class:`app.playback.Playback` drives the robot with the learned skill
"""

from __future__ import annotations

import copy
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Literal

import numpy as np

from app import config
from app.config import InputError, check_point, check_quaternion
from app.playback import Playback
from app.recorder import Recorder, RecordingTooShort
from app.skills import SkillRecord, SkillStore
from app.storage import Demo, DemoFormatError, DemoStore, bundle_to_bytes, parse_demo_bytes, unique_name
from app.text import name_problem, printable
from app.training import SkillFactory, TrainingJob, prepare_demos
from sdsrm.fileio import ModelFileError
from sdsrm.manifolds import UnitQuaternion, quat_slerp

_ROTATIONS = UnitQuaternion()

Mode = Literal["idle", "recording", "training", "playing"]
Level = Literal["info", "success", "warning", "error"]


@dataclass(frozen=True)
class Notice:
    """A message for the user."""

    level: Level
    text: str
    id: int = 0
    wall_time: float = field(default_factory=time.time)

    @property
    def ok(self) -> bool:
        """Whether the action succeeded (info or success)."""
        return self.level in ("info", "success")


@dataclass
class Frame:
    """A consistent snapshot of what the scene draws, taken under the lock."""

    sim_time: float
    joint_config: np.ndarray
    ee_p: np.ndarray
    ee_q: np.ndarray
    mode: Mode
    K_p: np.ndarray | None
    desired_p: np.ndarray | None
    desired_q: np.ndarray | None
    recording_path: np.ndarray | None
    trace: dict[str, np.ndarray] | None  # filled by :meth:`Session.trace_arrays` when needed
    revision: int
    push_force: np.ndarray | None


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
        The simulation (see :class:`app.simlink.SimLink`); also needs ``step()``, ``dt``,
        ``joint_config()`` and ``push(force, duration)``.
    skill_factory : callable, optional
        Builds the learner; default :func:`app.training.default_skill_factory`.
    record_rate : float
        Sampling rate of recordings (Hz of simulation time).
    follow_stiffness : (float, float)
        Translational (N/m) and rotational (Nm/rad) stiffness with which the robot follows the
        handle: low, so the hand lags and moves smoothly like a hand-guided robot.
    handle_time_constant : float
        Low-pass filter (s) between the handle and the commanded pose.
    auto_play : bool
        Start playback as soon as training ends.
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
        record_rate: float = 50.0,
        follow_stiffness: tuple[float, float] = (500.0, 40.0),
        hold_stiffness: tuple[float, float] = (1000.0, 100.0),
        handle_time_constant: float = 0.05,
        auto_play: bool = True,
        max_recording_s: float = 60.0,
        skill_store: SkillStore | None = None,
        goal_presets: dict[str, tuple[np.ndarray, np.ndarray]] | None = None,
    ) -> None:
        self.lock = threading.RLock()
        self.store = store
        self.sim = sim
        self.skill_factory = skill_factory
        self.recorder = Recorder(record_rate)
        self.follow_stiffness = follow_stiffness
        self.hold_stiffness = hold_stiffness
        self.handle_tc = handle_time_constant
        self.auto_play = auto_play
        self.max_recording_s = max_recording_s
        self.mode: Mode = "idle"
        self.status = "Ready"
        self.notices: deque[Notice] = deque(maxlen=200)
        self._notice_id = 0
        self.revision = 0
        self.demos: list[Demo] = []
        self.skill: Any = None
        self.report: dict[str, Any] = {}
        self.skill_store = skill_store if skill_store is not None else SkillStore(store.folder / "skills")
        #: the saved skills, as listed in the GUI
        self.skill_records: list[SkillRecord] = []
        #: what is known about the skill in memory (``uid`` empty while it is not saved)
        self.skill_record: SkillRecord | None = None
        #: the demos the skill in memory was trained on, as the learner saw them (teaching view)
        self.skill_demos_prepared: tuple[list[np.ndarray], list[np.ndarray], float] | None = None
        self._pending_skill_names: set[str] = set()
        self.job: TrainingJob | None = None
        self.playback: Playback | None = None
        self.last_trace: dict[str, np.ndarray] | None = None
        self.goal_p: np.ndarray | None = None
        self.goal_q: np.ndarray | None = None
        self.learned_goal: tuple[np.ndarray, np.ndarray] | None = None
        self.train_params: dict[str, Any] = dict(
            n_components=int(config.GAUSSIANS.default),
            gain=None,
            k_p_goal=config.GOAL_STIFFNESS.default,
            k_o_goal=config.GOAL_ROTATIONAL_STIFFNESS.default,
        )
        #: uids of recordings kept in memory because their file could not be written
        self.unsaved: set[str] = set()
        self._unsaved_count = 0
        self._pending_names: set[str] = set()
        self.start_choice = "first demo"
        self.push_force_shown: np.ndarray | None = None
        self._push_shown_until = -1.0
        self.goal_presets = {
            name: (
                check_point(p, f"The goal preset {name!r}"),
                check_quaternion(q, f"The orientation of the goal preset {name!r}"),
            )
            for name, (p, q) in (goal_presets or {}).items()
        }
        #: the playback speed's label (a key of :data:`app.config.PLAYBACK_SPEEDS`)
        self.speed_choice = config.DEFAULT_PLAYBACK_SPEED
        #: pushes and goal changes of the current (or last) playback, oldest first
        self.marks: list[Mark] = []
        #: deleted demos and where their files went, for :meth:`undo_delete` (last one last)
        self.deleted: list[tuple[Demo, Path]] = []
        # timing, for the benchmark and the status line
        self.train_pressed_wall: float | None = None
        self.latency_train_to_motion: float | None = None
        self._frame_times: deque[float] = deque(maxlen=120)
        self._rt_window: deque[tuple[float, float]] = deque(maxlen=240)
        # handle / commanded pose while idle or recording
        self.handle_version = 0
        p, q = sim.ee_pose()
        self.handle_p, self.handle_q = np.array(p), np.array(q)
        self._cmd_p, self._cmd_q = np.array(p), np.array(q)
        self._hold(p, q)
        # loop
        self._loop_thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._listeners: list[Callable[[Frame], None]] = []
        self.frame_rate = 60.0
        self.realtime_factor = 1.0
        self.reload()
        self.reload_skills()

    # ------------------------------------------------------------------------------------------
    # messages
    def notify(self, level: Level, text: str) -> Notice:
        """Record a message for the GUI and return it (made printable: see :mod:`app.text`)."""
        with self.lock:
            self._notice_id += 1
            text = printable(text)
            n = Notice(level, text, self._notice_id)
            self.notices.append(n)
            self.status = text
            self.revision += 1
            return n

    def _changed(self) -> None:
        self.revision += 1

    # ------------------------------------------------------------------------------------------
    # demos
    def reload(self) -> list[str]:
        """(Re)read the demos from the store; returns the messages about skipped files."""
        demos, problems = self.store.load()
        with self.lock:
            self.demos = demos
            for msg in problems:
                self.notify("warning", msg)
            self._changed()
        return problems

    def visible_demos(self) -> list[Demo]:
        """Demos used for training and drawn in the scene."""
        with self.lock:
            return [d for d in self.demos if not d.hidden]

    def demo(self, uid: str) -> Demo | None:
        """The demo with this uid, or None."""
        with self.lock:
            return next((d for d in self.demos if d.uid == uid), None)

    def add_demo(self, demo: Demo) -> Demo:
        """Store a demo under a unique name and append it (the file is written first).

        The file is written without the session lock (a large import must not stall the
        simulation); the name is reserved meanwhile, so names stay unique.

        Raises
        ------
        OSError
            If the file cannot be written; nothing is appended.
        """
        with self.lock:
            name = unique_name(demo.name, [d.name for d in self.demos] + sorted(self._pending_names))
            self._pending_names.add(name)
        try:
            stored = self.store.add(demo.copy(name=name))
        finally:
            with self.lock:
                self._pending_names.discard(name)
        with self.lock:
            self.demos.append(stored)
            self._changed()
            return stored

    def _keep_unsaved(self, demo: Demo) -> Demo:
        """Keep a demo whose file could not be written in memory (see :meth:`save_unsaved`)."""
        self._unsaved_count += 1
        kept = demo.copy(
            name=unique_name(demo.name, [d.name for d in self.demos]), uid=f"unsaved-{self._unsaved_count}"
        )
        self.demos.append(kept)
        self.unsaved.add(kept.uid)
        self._changed()
        return kept

    def save_unsaved(self) -> Notice:
        """Try again to write the demos kept in memory."""
        with self.lock:
            pending = [d for d in self.demos if d.uid in self.unsaved]
            if not pending:
                return self.notify("info", "Every demo is saved")
            saved, failed = [], ""
            for d in pending:
                try:
                    stored = self.store.add(d.copy(uid=""))
                except OSError as exc:
                    failed = f"{exc}"
                    break
                self.demos[self.demos.index(d)] = stored
                self.unsaved.discard(d.uid)
                saved.append(stored.name)
            self._changed()
            if failed:
                return self.notify(
                    "error",
                    f"Saved {len(saved)} of {len(pending)} demo(s); still not saved "
                    f"({failed}): they stay in memory, try again",
                )
            return self.notify("success", f"Saved {', '.join(repr(n) for n in saved)} to {self.store.folder}")

    def rename_demo(self, uid: str, name: str) -> Notice:
        """Rename a demo (names stay unique)."""
        with self.lock:
            d = self.demo(uid)
            if d is None:
                return self.notify("error", "No such demo (was it deleted in another tab?)")
            problem = name_problem(name)
            if problem:
                return self.notify("warning", f"Not renamed: {problem}")
            name = name.strip()
            if name == d.name:
                return self.notify("info", f"Demo is already named {name!r}")
            new = unique_name(name, [x.name for x in self.demos if x.uid != uid])
            updated = d.copy(name=new)
            try:
                if uid not in self.unsaved:
                    self.store.update(updated)
            except OSError as exc:
                return self.notify("error", f"Could not rename {d.name!r}: {exc}")
            self.demos[self.demos.index(d)] = updated
            return self.notify("success", f"Renamed {d.name!r} to {new!r}")

    def set_hidden(self, uid: str, hidden: bool) -> Notice:
        """Hide (keep but do not draw or train on) or show a demo."""
        with self.lock:
            d = self.demo(uid)
            if d is None:
                return self.notify("error", "No such demo (was it deleted in another tab?)")
            updated = d.copy(hidden=bool(hidden))
            try:
                if uid not in self.unsaved:
                    self.store.update(updated)
            except OSError as exc:
                return self.notify("error", f"Could not change {d.name!r}: {exc}")
            self.demos[self.demos.index(d)] = updated
            return self.notify("info", f"{'Hid' if hidden else 'Showing'} {d.name!r}")

    def delete_demo(self, uid: str) -> Notice:
        """Delete a demo: its file moves to the store's ``trash/`` folder."""
        with self.lock:
            d = self.demo(uid)
            if d is None:
                return self.notify("error", "No such demo (was it deleted in another tab?)")
            if uid in self.unsaved:
                self.demos.remove(d)
                self.unsaved.discard(uid)
                self._changed()
                return self.notify("info", f"Deleted {d.name!r}, which was never saved to a file")
            try:
                where = self.store.delete(uid)
            except OSError as exc:
                return self.notify("error", f"Could not delete {d.name!r}: {exc}")
            self.demos.remove(d)
            self.deleted.append((d, where))
            self._changed()
            return self.notify(
                "info", f"Deleted {d.name!r} (its file was moved to {where.parent}; Undo delete brings it back)"
            )

    def undo_delete(self) -> Notice:
        """Bring back the demo deleted last (its file returns from ``trash/``)."""
        with self.lock:
            if not self.deleted:
                return self.notify("info", "Nothing to undo")
            d, where = self.deleted[-1]
            try:
                restored = self.store.restore(where, d.uid)
            except OSError as exc:
                return self.notify("error", f"Could not bring back {d.name!r}: {exc}")
            self.deleted.pop()
            name = unique_name(d.name, [x.name for x in self.demos])
            if name != d.name:  # the name was taken meanwhile
                restored = restored.copy(name=name)
                try:
                    self.store.update(restored)
                except OSError as exc:
                    return self.notify("warning", f"Brought back {d.name!r}, but could not rename it: {exc}")
            self.demos.append(restored)
            self._changed()
            return self.notify("info", f"Brought back {restored.name!r}")

    def new_skill(self) -> Notice:
        """Start a fresh set of demos: the visible ones are hidden (kept, and shown again at will)."""
        with self.lock:
            if self.mode in ("recording", "training"):
                return self.notify("warning", f"Wait until the {self.mode} ends")
            aside = [d for d in self.demos if not d.hidden]
            failed = []
            for d in aside:
                updated = d.copy(hidden=True)
                try:
                    if d.uid not in self.unsaved:
                        self.store.update(updated)
                except OSError as exc:
                    failed.append(f"{d.name!r} ({exc})")
                    continue
                self.demos[self.demos.index(d)] = updated
            self._changed()
            if failed:
                return self.notify("error", f"Could not put aside {', '.join(failed)}")
            return self.notify(
                "info",
                f"Put {len(aside)} demo(s) aside (hidden, not deleted): record the demos of the new skill, then Train",
            )

    def import_bytes(self, filename: str, data: bytes) -> Notice:
        """Import demos from an uploaded file (JSON demo, JSON bundle or .npz)."""
        try:
            demos = parse_demo_bytes(data, filename=filename)
        except DemoFormatError as exc:
            return self.notify("error", f"Import failed, nothing was added. {exc}")
        names = []
        for d in demos:
            try:
                names.append(self.add_demo(d).name)
            except (OSError, DemoFormatError) as exc:
                added = f"; imported {len(names)} before it: {', '.join(names)}" if names else ""
                return self.notify(
                    "error", f"Import from {filename} stopped at {d.name!r}, which could not be saved ({exc}){added}"
                )
        return self.notify("success", f"Imported {len(names)} demo(s) from {filename}: {', '.join(names)}")

    def export_bytes(self) -> bytes:
        """All demos (hidden ones too) as one bundle file (serialised without the session lock)."""
        with self.lock:
            demos = list(self.demos)
        return bundle_to_bytes(demos)

    # ------------------------------------------------------------------------------------------
    # holding / handle
    def _hold(self, p: np.ndarray, q: np.ndarray, stiffness: tuple[float, float] | None = None) -> None:
        kp, ko = stiffness or self.hold_stiffness
        self.sim.set_target(np.asarray(p, float), np.asarray(q, float), None, None, kp * np.eye(3), ko * np.eye(3))

    def set_handle(self, p: np.ndarray, q: np.ndarray) -> Notice | None:
        """The user moved the handle at the hand (idle: jog the robot; recording: guide it).

        Returns a notice only when the pose is refused (not finite, out of reach).
        """
        try:
            p, q = check_point(p, "The hand target"), check_quaternion(q, "The hand orientation")
        except InputError as exc:
            return self.notify("warning", str(exc))
        with self.lock:
            if self.mode not in ("idle", "recording"):
                return None
            self.handle_p, self.handle_q = p, q
            return None

    def _follow_handle(self, dt: float) -> None:
        a = min(1.0, dt / self.handle_tc)
        self._cmd_p = self._cmd_p + a * (self.handle_p - self._cmd_p)
        self._cmd_q = quat_slerp(self._cmd_q, self.handle_q, a)
        self._hold(self._cmd_p, self._cmd_q, self.follow_stiffness)

    def _reset_handle_to_hand(self) -> None:
        self.handle_version += 1
        p, q = self.sim.ee_pose()
        self.handle_p, self.handle_q = np.array(p), np.array(q)
        self._cmd_p, self._cmd_q = np.array(p), np.array(q)

    # ------------------------------------------------------------------------------------------
    # recording
    def start_recording(self) -> Notice:
        """Start sampling the hand; drag the handle to guide the robot."""
        with self.lock:
            if self.mode == "recording":
                return self.notify("info", "Already recording: drag the handle, then press Stop")
            if self.mode == "training":
                return self.notify("warning", "Wait until training ends before recording")
            if self.mode == "playing":
                self._stop_playback("Playback stopped for recording")
            self._reset_handle_to_hand()
            self.recorder.start(self.sim.time)
            self.mode = "recording"
            return self.notify("info", "Recording: drag the handle at the hand, then press Stop")

    def stop_recording(self, name: str | None = None) -> Notice:
        """Stop and save the recording (or explain why it was not kept)."""
        with self.lock:
            if self.mode != "recording":
                return self.notify("info", "Not recording")
            self.mode = "idle"
            base = name or f"demo {len(self.demos) + 1}"
            try:
                demo = self.recorder.stop(name=base)
            except RecordingTooShort as exc:
                return self.notify("warning", str(exc))
            try:
                stored = self.add_demo(demo)
            except OSError as exc:
                kept = self._keep_unsaved(demo)
                return self.notify(
                    "error",
                    f"Could not save the recording ({exc}). It is kept in memory as "
                    f"{kept.name!r}: press Save again once the folder is writable",
                )
            return self.notify(
                "success",
                f"Saved {stored.name!r}: {stored.n_samples} samples, {stored.duration:.1f} s "
                f"({self.store.folder / (stored.uid + '.json')})",
            )

    # ------------------------------------------------------------------------------------------
    # training
    def set_train_params(self, **params: Any) -> None:
        """Set ``n_components``, ``gain`` (None: automatic), ``k_p_goal``, ``k_o_goal`` for the next training.

        Raises
        ------
        KeyError
            For an unknown parameter.
        InputError
            For a value outside the range of :mod:`app.config` (nothing is changed).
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

    def train(self) -> Notice:
        """Start training on the visible demos in the background."""
        with self.lock:
            self.train_pressed_wall = time.perf_counter()
            self.latency_train_to_motion = None
            if self.mode == "training":
                return self.notify("info", "Training is already running")
            if self.mode == "recording":
                return self.notify("warning", "Stop the recording before training")
            demos = self.visible_demos()
            if not demos:
                hidden = len(self.demos)
                hint = f" ({hidden} hidden demo(s): show them first)" if hidden else ""
                return self.notify("error", f"No demonstration to train on{hint}: record one or import a demo file")
            spread = demo_end_spread(demos)
            if spread is not None:
                self.notify("warning", spread)
            if self.mode == "playing":
                self._stop_playback("Playback stopped for training")
            self.mode = "training"
            self.job = TrainingJob(
                demos, **self.train_params, skill_factory=self.skill_factory, on_done=self._on_trained
            )
            self.job.start()
            k = self.train_params["n_components"]
            return self.notify("info", f"Training on {len(demos)} demo(s) with {k} Gaussians...")

    def _on_trained(self, job: TrainingJob) -> None:
        with self.lock:
            if job is not self.job:
                return
            self.mode = "idle"
            if job.status != "done":
                self.notify("error", job.message)
                return
            names = [r.name for r in self.skill_records] + sorted(self._pending_skill_names)
            record = SkillRecord(
                name=unique_name(f"skill {len(self.skill_records) + 1}", names),
                train_params=dict(job.params),
                report=dict(job.report),
                demos=[d.copy(uid="" if d.uid in self.unsaved else d.uid) for d in job.demos],
            )
            self._use_skill(job.skill, record, job.prepared)
            to_save = self._skill_for_file()
            self.notify("success", job.message)
            if self.auto_play:
                self.play()
        # The playback runs while the files are written.
        self._save_skill_files(to_save, record, replaces=record)

    def _use_skill(
        self, skill: Any, record: SkillRecord, prepared: tuple[list[np.ndarray], list[np.ndarray], float] | None
    ) -> None:
        """Make ``skill`` the one in memory (call with the lock held)."""
        self.skill = skill
        self.report = dict(record.report)
        self.skill_record = record
        self.skill_demos_prepared = prepared
        self.learned_goal = (
            np.array(self.skill.goal_position, float).copy(),
            np.array(self.skill.goal_orientation, float).copy(),
        )
        if self.goal_p is not None and self.goal_q is not None and self._goal_user_set:
            self._apply_goal()
        else:
            self.goal_p, self.goal_q = self.learned_goal
        self._changed()

    _goal_user_set = False

    # ------------------------------------------------------------------------------------------
    # saved skills
    def reload_skills(self) -> list[str]:
        """(Re)read the list of saved skills and load the active one; returns the messages."""
        records, problems = self.skill_store.load()
        active, more = self.skill_store.active()
        problems += more
        loaded: tuple[Any, SkillRecord] | None = None
        record = next((r for r in records if r.uid == active), None)
        if active is not None and record is None:
            problems.append(f"The active skill {active} is not among the saved skills; no skill was loaded")
        elif record is not None:
            try:
                loaded = (self.skill_store.read_model(record.uid), record)
            except (ModelFileError, OSError) as exc:
                problems.append(f"Skipped the skill {record.name!r}: {exc}. The file was left untouched.")
        with self.lock:
            self.skill_records = records
            for msg in problems:
                self.notify("warning", msg)
            if loaded is not None and self.mode not in ("training", "playing"):
                self._use_skill(loaded[0], loaded[1], self._prepared(loaded[1]))
                self._adopt_train_params(loaded[1])
            self._changed()
        return problems

    def skills(self) -> list[SkillRecord]:
        """The saved skills, in file order."""
        with self.lock:
            return list(self.skill_records)

    def skill_by_uid(self, uid: str) -> SkillRecord | None:
        """The saved skill with this uid, or None."""
        with self.lock:
            return next((r for r in self.skill_records if r.uid == uid), None)

    @property
    def skill_saved(self) -> bool:
        """Whether the skill in memory is saved (False when there is none)."""
        with self.lock:
            return self.skill_record is not None and bool(self.skill_record.uid)

    @staticmethod
    def _prepared(record: SkillRecord) -> tuple[list[np.ndarray], list[np.ndarray], float] | None:
        try:
            return prepare_demos(record.demos)
        except ValueError:  # a skill saved without its demos
            return None

    def _adopt_train_params(self, record: SkillRecord) -> None:
        """Take the training parameters of a loaded skill for the next training, where valid."""
        known = {k: v for k, v in record.train_params.items() if k in self.train_params}
        try:
            self.set_train_params(**known)
        except InputError:
            pass  # the sliders keep their values; the skill itself is loaded as it was saved

    def _skill_for_file(self) -> Any:
        """A copy of the skill in memory with its learned goal, for writing while it plays (lock held)."""
        model = copy.deepcopy(self.skill)
        if self.learned_goal is not None:
            model.goal_position, model.goal_orientation = (x.copy() for x in self.learned_goal)
        return model

    def _save_skill_files(self, model: Any, record: SkillRecord, *, replaces: SkillRecord) -> Notice:
        """Write ``model`` as a new skill without the lock; if the skill in memory is still the
        one described by ``replaces``, the new record describes it and becomes the active one."""
        with self.lock:
            self._pending_skill_names.add(record.name)
        try:
            stored = self.skill_store.add(model, record)
        except Exception as exc:  # noqa: BLE001 - a disk or learner error must not lose the skill in memory
            return self.notify(
                "error",
                f"Could not save the skill {record.name!r} ({type(exc).__name__}: {exc}). "
                "The skill in memory is kept until the app stops: press Save as to try "
                "again",
            )
        finally:
            with self.lock:
                self._pending_skill_names.discard(record.name)
        with self.lock:
            self.skill_records.append(stored)
            self._changed()
            where = self.skill_store.model_path(stored.uid)
            if self.skill_record is not replaces:  # trained or loaded another one meanwhile
                return self.notify("success", f"Saved the skill {stored.name!r} ({where})")
            self.skill_record = stored
            try:
                self.skill_store.set_active(stored.uid)
            except OSError as exc:
                return self.notify(
                    "warning",
                    f"Saved the skill {stored.name!r} ({where}), but could not mark it "
                    f"as the one to load on start ({exc})",
                )
            return self.notify("success", f"Saved the skill {stored.name!r} ({where}); it is loaded on start")

    def save_skill(self, name: str | None = None) -> Notice:
        """Save the skill in memory under a new name (default: its own) and make that the active one."""
        with self.lock:
            current = self.skill_record
            if self.skill is None or current is None:
                return self.notify("warning", "No skill to save: train one first (press Train)")
            name = current.name if name is None else name
            problem = name_problem(name)
            if problem:
                return self.notify("warning", f"Not saved: {problem}")
            taken = [r.name for r in self.skill_records] + sorted(self._pending_skill_names)
            record = current.copy(name=unique_name(name.strip(), taken), uid="")
            model = self._skill_for_file()
        return self._save_skill_files(model, record, replaces=current)

    def load_skill(self, uid: str) -> Notice:
        """Make a saved skill the one in memory and the active one (a playback stops)."""
        with self.lock:
            record = self.skill_by_uid(uid)
            if record is None:
                return self.notify("error", "No such skill (was it deleted in another tab?)")
            if self.mode == "training":
                return self.notify("warning", "Wait until training ends")
        # The model file is read without the lock.
        try:
            model = self.skill_store.read_model(record.uid)
        except (ModelFileError, OSError) as exc:
            return self.notify(
                "error", f"Could not load the skill {record.name!r}: {exc}. The file was left untouched."
            )
        prepared = self._prepared(record)
        with self.lock:
            if self.mode == "training":
                return self.notify("warning", "Wait until training ends")
            if self.mode == "playing":
                self._stop_playback(None)
            self._use_skill(model, record, prepared)
            self._adopt_train_params(record)
            try:
                self.skill_store.set_active(record.uid)
            except OSError as exc:
                return self.notify(
                    "warning",
                    f"Loaded the skill {record.name!r}, but could not mark it as the one to load on start ({exc})",
                )
            return self.notify("success", f"Loaded the skill {record.name!r}: press Play")

    def rename_skill(self, uid: str, name: str) -> Notice:
        """Rename a saved skill (names stay unique)."""
        problem = name_problem(name)
        if problem:
            return self.notify("warning", f"Not renamed: {problem}")
        with self.lock:
            record = self.skill_by_uid(uid)
            if record is None:
                return self.notify("error", "No such skill (was it deleted in another tab?)")
            name = name.strip()
            if name == record.name:
                return self.notify("info", f"The skill is already named {name!r}")
            taken = [r.name for r in self.skill_records if r.uid != uid] + sorted(self._pending_skill_names)
            updated = record.copy(name=unique_name(name, taken))
            self._pending_skill_names.add(updated.name)
        try:
            self.skill_store.update(updated)  # the description holds the demo copies: without the lock
        except OSError as exc:
            return self.notify("error", f"Could not rename the skill {record.name!r}: {exc}")
        finally:
            with self.lock:
                self._pending_skill_names.discard(updated.name)
        with self.lock:
            if record in self.skill_records:
                self.skill_records[self.skill_records.index(record)] = updated
            if self.skill_record is record:
                self.skill_record = updated
            self._changed()
            return self.notify("success", f"Renamed the skill {record.name!r} to {updated.name!r}")

    def delete_skill(self, uid: str) -> Notice:
        """Delete a saved skill: its files move to ``trash/``; if it is in memory it is unloaded."""
        with self.lock:
            record = self.skill_by_uid(uid)
            if record is None:
                return self.notify("error", "No such skill (was it deleted in another tab?)")
            try:
                where = self.skill_store.delete(uid)
            except OSError as exc:
                return self.notify("error", f"Could not delete the skill {record.name!r}: {exc}")
            self.skill_records.remove(record)
            self._changed()
            text = f"Deleted the skill {record.name!r} (its files were moved to {where})"
            if self.skill_record is not record:
                return self.notify("info", text)
            if self.mode == "playing":
                self._stop_playback(None)
            self.skill, self.skill_record, self.report = None, None, {}
            self.skill_demos_prepared, self.learned_goal = None, None
            try:
                self.skill_store.set_active(None)
            except OSError as exc:
                return self.notify("warning", f"{text}; it was in use and is unloaded, but {exc}")
            return self.notify("info", f"{text}; it was in use and is unloaded: train or load another")

    # ------------------------------------------------------------------------------------------
    # playback
    def start_options(self) -> list[str]:
        """Choices for where a playback starts: the hand's current pose or a demo's start."""
        with self.lock:
            return ["current pose", "first demo"] + [f"start of {d.name}" for d in self.demos if not d.hidden]

    def _start_pose(self, choice: str) -> tuple[np.ndarray, np.ndarray] | None:
        visible = self.visible_demos()
        if choice == "first demo" and visible:
            return visible[0].p[0], visible[0].q[0]
        for d in visible:
            if choice == f"start of {d.name}":
                return d.p[0], d.q[0]
        return None

    def start_pose(self, choice: str) -> tuple[np.ndarray, np.ndarray]:
        """Where a playback from ``choice`` (see :meth:`start_options`) starts: a demo's start or the hand."""
        with self.lock:
            pose = self._start_pose(choice)
            return pose if pose is not None else self.hand_pose()

    def hand_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The simulated hand's pose now: position (3,) and orientation ``(w, x, y, z)`` (4,)."""
        with self.lock:
            p, q = self.sim.ee_pose()
            return np.array(p, float), np.array(q, float)

    def play(self, start: str | None = None) -> Notice:
        """Run the trained skill from ``start`` (see :meth:`start_options`)."""
        with self.lock:
            if start is not None and start not in self.start_options():
                return self.notify("warning", f"Cannot start from {start!r}: choose one of the listed starts")
            if self.skill is None:
                msg = "Training is still running" if self.mode == "training" else "Train a skill first (press Train)"
                return self.notify("warning", msg)
            if self.mode == "recording":
                return self.notify("warning", "Stop the recording before playing")
            if self.mode == "training":
                return self.notify("warning", "Wait until training ends")
            if self.playback is not None:
                self._stop_playback(None)
            choice = start or self.start_choice
            try:
                self.playback = Playback(self.skill, self.sim, start_pose=self._start_pose(choice))
            except Exception as exc:  # noqa: BLE001 - a learner error must not kill the GUI
                return self.notify("error", f"Could not start the playback: {type(exc).__name__}: {exc}")
            self.playback.speed = config.PLAYBACK_SPEEDS[self.speed_choice]
            self.mode = "playing"
            self.marks = []
            return self.notify("info", f"Playing from {choice}")

    def _stop_playback(self, message: str | None) -> None:
        pb = self.playback
        if pb is None:
            return
        pb.stop(message or "Stopped")
        self.last_trace = pb.trace.arrays()
        self.playback = None
        p, q = self.sim.ee_pose()
        self._reset_handle_to_hand()
        self._hold(p, q)
        if self.mode == "playing":
            self.mode = "idle"
        if message:
            self.notify("info", message)

    def stop(self) -> Notice:
        """The Stop button: end the recording or the playback."""
        with self.lock:
            if self.mode == "recording":
                return self.stop_recording()
            if self.mode == "playing":
                self._stop_playback(None)
                return self.notify("info", "Playback stopped")
            return self.notify("info", "Nothing to stop")

    def set_speed(self, choice: str) -> Notice:
        """Play at one of the speeds of :data:`app.config.PLAYBACK_SPEEDS` (also during playback)."""
        if choice not in config.PLAYBACK_SPEEDS:
            return self.notify(
                "warning", f"Unknown speed {choice!r}; choose one of {', '.join(config.PLAYBACK_SPEEDS)}"
            )
        with self.lock:
            self.speed_choice = choice
            if self.playback is not None:
                self.playback.speed = config.PLAYBACK_SPEEDS[choice]
            return self.notify("info", f"Speed: {choice}")

    @property
    def paused(self) -> bool:
        """Whether a playback is paused."""
        pb = self.playback
        return pb is not None and pb.paused

    def pause(self) -> Notice:
        """Hold the robot where the playback has brought it (see :meth:`resume`)."""
        with self.lock:
            if self.playback is None or not self.playback.running:
                return self.notify("info", "Nothing to pause: press Play first")
            self.playback.pause()
            return self.notify("info", "Paused: the robot holds its pose (Resume to go on)")

    def resume(self) -> Notice:
        """Continue a paused playback."""
        with self.lock:
            if not self.paused:
                return self.notify("info", "Nothing to resume")
            self.playback.resume()
            return self.notify("info", "Resumed")

    def toggle_play(self) -> Notice:
        """Play, pause or resume, whichever comes next (the space key)."""
        with self.lock:
            if self.paused:
                return self.resume()
            if self.playback is not None and self.playback.running:
                return self.pause()
            return self.play()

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
            self.goal_p, self.goal_q = p, q
            self._goal_user_set = True
            if self.skill is not None:
                self._apply_goal()
            self._changed()
            return None

    def _mark_goal_change(self, new_p: np.ndarray) -> None:
        """Mark a goal change in the plots; a drag sends many, one mark per half second is enough."""
        pb = self.playback
        if pb is None or self.goal_p is None:
            return
        t = pb.elapsed
        moved = float(np.linalg.norm(new_p - self.goal_p))
        last = next((m for m in reversed(self.marks) if m.kind == "goal"), None)
        if last is not None and t - last.t <= 0.5:
            self.marks[self.marks.index(last)] = Mark(last.t, "goal", last.size + moved)
        elif moved > 0.0:
            self.marks.append(Mark(t, "goal", moved))

    def marks_copy(self) -> list[Mark]:
        """The marks of the current (or last) playback."""
        with self.lock:
            return list(self.marks)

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
            if self.learned_goal is None:
                return self.notify("info", "No trained skill yet")
            self._goal_user_set = False
            self._mark_goal_change(self.learned_goal[0])
            self.goal_p, self.goal_q = (x.copy() for x in self.learned_goal)
            self._apply_goal()
            return self.notify("info", "Goal reset to the demonstrated one")

    def _apply_goal(self) -> None:
        self.skill.goal_position = self.goal_p.copy()
        self.skill.goal_orientation = self.goal_q.copy()

    def push(self, force: np.ndarray, duration: float = config.PUSH_DURATION.default) -> Notice:
        """Push the hand with ``force`` (N, at most :data:`app.config.PUSH_FORCE`) for ``duration`` s."""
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
            if self.playback is not None:
                self.marks.append(Mark(self.playback.elapsed, "push", float(np.linalg.norm(force))))
            return self.notify("info", f"Pushed the hand with {np.linalg.norm(force):.0f} N for {duration:.2f} s")

    # ------------------------------------------------------------------------------------------
    # simulation loop
    def advance(self, wall_dt: float, *, max_steps: int = 250) -> int:
        """Advance the simulation by ``wall_dt`` seconds (at most ``max_steps`` physics steps).

        Returns the number of physics steps taken.
        """
        with self.lock:
            sim = self.sim
            self._carry = getattr(self, "_carry", 0.0) + wall_dt
            n = int(self._carry / sim.dt)
            if n > max_steps:
                n = max_steps
                self._carry = 0.0  # the simulation is behind real time: drop the backlog
            else:
                self._carry -= n * sim.dt
            for _ in range(n):
                if self.mode in ("idle", "recording") and self.playback is None:
                    self._follow_handle(sim.dt)
                sim.step()
                if self.mode == "recording":
                    p, q = sim.ee_pose()
                    self.recorder.sample(sim.time, p, q)
                elif self.playback is not None:
                    self.playback.tick()
            self._note_train_to_motion()
            if self.mode == "recording" and self.recorder.elapsed > self.max_recording_s:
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
                joint_config=np.array(self.sim.joint_config()),
                ee_p=np.array(p),
                ee_q=np.array(q),
                mode=self.mode,
                K_p=None if d is None else np.array(d.K_p),
                desired_p=None if d is None else np.array(d.p),
                desired_q=None if d is None else np.array(d.q),
                recording_path=self.recorder.path() if self.mode == "recording" else None,
                trace=None,
                revision=self.revision,
                push_force=None if self.push_force_shown is None else self.push_force_shown.copy(),
            )

    def summary(self) -> dict[str, Any]:
        """A small, JSON-ready summary of the state (what :mod:`app.status` publishes).

        Keys: ``mode``, ``demos`` and ``visible_demos`` (counts), ``skill_trained``, ``skill``
        (the name of the skill in memory, or None), ``skill_saved``, ``skills`` (saved skills, count),
        ``sim_time`` (s), ``hand_position`` (m, base frame), ``goal_position`` (m) and
        ``goal_orientation`` (``w, x, y, z``), None before a skill, ``paused``, ``speed`` (skill
        seconds per second), ``frame_rate`` (Hz), ``realtime_factor``, ``notice`` (the last
        message: ``id``, ``level``, ``text``, or None).
        """
        with self.lock:
            p, _ = self.sim.ee_pose()
            last = self.notices[-1] if self.notices else None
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
                "goal_position": None if self.goal_p is None else [float(v) for v in self.goal_p],
                "goal_orientation": None if self.goal_q is None else [float(v) for v in self.goal_q],
                "paused": self.paused,
                "speed": config.PLAYBACK_SPEEDS[self.speed_choice],
                "frame_rate": self.measured_frame_rate(),
                "realtime_factor": self.measured_realtime_factor(),
                "notice": None if last is None else {"id": last.id, "level": last.level, "text": last.text},
            }

    def activity(self) -> tuple[str, float | None]:
        """What the current mode is doing, in words, and the training progress (0..1) or None."""
        with self.lock:
            if self.mode == "recording":
                return f"{self.recorder.elapsed:.1f} s, {self.recorder.n_samples} samples", None
            if self.mode == "training" and self.job is not None:
                return self.job.message, float(self.job.progress)
            if self.mode == "playing" and self.playback is not None:
                return self.playback.message, None
            return "", None

    def trace_arrays(self) -> dict[str, np.ndarray] | None:
        """The current (or last) playback's trace as arrays, or None."""
        with self.lock:
            pb = self.playback
            return pb.trace.arrays() if pb is not None else self.last_trace

    def add_frame_listener(self, fn: Callable[[Frame], None]) -> None:
        """Call ``fn(frame)`` from the loop thread after each frame's physics."""
        self._listeners.append(fn)

    def start_loop(self, frame_rate: float = 45.0) -> None:
        """Start the real-time loop thread (physics, then the listeners, ``frame_rate`` times a second)."""
        self.frame_rate = frame_rate
        self._stop.clear()
        self._loop_thread = threading.Thread(target=self._loop, name="sdsrm-sim-loop", daemon=True)
        self._loop_thread.start()

    def stop_loop(self) -> None:
        """Stop the loop thread and wait for it."""
        self._stop.set()
        if self._loop_thread is not None:
            self._loop_thread.join(timeout=5)
            self._loop_thread = None

    def _loop(self) -> None:
        period = 1.0 / self.frame_rate
        last = time.perf_counter()
        next_frame = last
        while not self._stop.is_set():
            now = time.perf_counter()
            dt, last = now - last, now
            t_sim0 = self.sim.time
            try:
                self.advance(dt)
            except Exception as exc:  # noqa: BLE001 - keep the app alive, tell the user
                import traceback

                traceback.print_exc()
                with self.lock:
                    if self.playback is not None:
                        self._stop_playback(None)
                    self.mode = "idle" if self.mode == "playing" else self.mode
                self.notify("error", f"Simulation error: {type(exc).__name__}: {exc}")
            self._rt_window.append((now, self.sim.time - t_sim0))
            if self._listeners:
                fr = self.frame()
                for fn in list(self._listeners):
                    try:
                        fn(fr)
                    except Exception:  # noqa: BLE001
                        import traceback

                        traceback.print_exc()
            self._frame_times.append(time.perf_counter())
            next_frame += period
            delay = next_frame - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            else:
                next_frame = time.perf_counter()

    def measured_frame_rate(self) -> float:
        """Frames per second of the loop over the last two seconds."""
        ts = list(self._frame_times)
        if len(ts) < 2:
            return 0.0
        return (len(ts) - 1) / (ts[-1] - ts[0])

    def measured_realtime_factor(self) -> float:
        """Simulation seconds per wall second over the loop's recent frames."""
        w = list(self._rt_window)
        if len(w) < 2:
            return 0.0
        span = w[-1][0] - w[0][0]
        return sum(s for _, s in w[1:]) / span if span > 0 else 0.0
