"""What the GUI reads from a :class:`app.teaching.session.Session`: snapshots taken under its lock.

:class:`Frame` is what the scene draws each frame (the loop hands it to its listeners);
:class:`SessionView` is everything else the GUI shows, read in one go by
:meth:`app.teaching.session.Session.view`. Both hold copies, so the GUI never reaches into the session.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from app.teaching.modes import Mode, StartChoice
from app.teaching.notices import Notice
from app.teaching.skills import SkillRecord
from app.teaching.storage import Demo

#: The demos the skill in memory was trained on, as the learner saw them: positions (n_i, 3)
#: and orientations (n_i, 4) of each demo, and the sampling time (s).
PreparedDemos = tuple[list[np.ndarray], list[np.ndarray], float]


@dataclass
class Frame:
    """A consistent snapshot of what the scene draws, taken under the lock."""

    sim_time: float
    link_poses: dict[str, tuple[np.ndarray, np.ndarray]]  # URDF link -> (position (3,), (w, x, y, z))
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
    #: the handle at the hand: grows when it is put back at the hand (see :class:`app.teaching.modes.HandleJog`)
    handle_version: int = 0
    handle_p: np.ndarray | None = None
    handle_q: np.ndarray | None = None


@dataclass(frozen=True)
class SessionView:
    """What the GUI shows, read in one go under the session's lock (see :meth:`Session.view`).

    Arrays are copies; ``skill`` is the model in memory itself, for predicting its path (read only).

    Attributes
    ----------
    mode : {"idle", "recording", "training", "playing"}
    paused : bool
        Whether a playback is paused.
    status : str
        The last message.
    notices : tuple of Notice
        The recent messages, oldest first.
    activity : str
        What the mode is doing, in words ("" when idle).
    progress : float or None
        The training's progress (0..1), None when not training.
    frame_rate, realtime_factor : float
        What the loop measures (Hz; simulated seconds per wall second).
    revision : int
        Grows whenever something listed here changes.
    demos : tuple of Demo
        Every demo, hidden ones too, in order.
    unsaved : frozenset of str
        Uids of the demos kept in memory because their file could not be written.
    can_undo_delete : bool
        Whether a deleted demo can be brought back.
    start_options : tuple of StartChoice
        Where a playback may start; ``start_choice`` is the chosen one.
    start_pose : (array (3,), array (4,)) or None
        Where a playback from ``start_choice`` starts; None without a skill.
    speed_choice : str
        A key of :data:`app.teaching.config.PLAYBACK_SPEEDS`.
    goal : (array (3,), array (4,)) or None
        The goal in use: position (m) and orientation ``(w, x, y, z)``; None before a skill.
    learned_goal : (array (3,), array (4,)) or None
        The goal the skill learned.
    goal_presets : tuple of str
        The goals the GUI offers (see :meth:`Session.goal_preset_names`).
    skill : object or None
        The skill in memory.
    skill_record : SkillRecord or None
        What is known about it (``uid`` empty while it is not saved).
    skill_demos_prepared : PreparedDemos or None
        Its demos as the learner saw them.
    report : dict
        Its training report.
    skill_records : tuple of SkillRecord
        The saved skills.
    train_params : dict
        The parameters of the next training.
    auto_play : bool
        Whether a playback starts when a training ends.
    handle_version : int
    handle_p : array, shape (3,)
    handle_q : array, shape (4,)
        The handle at the hand (see :class:`app.teaching.modes.HandleJog`).
    """

    mode: Mode
    paused: bool
    status: str
    notices: tuple[Notice, ...]
    activity: str
    progress: float | None
    frame_rate: float
    realtime_factor: float
    revision: int
    demos: tuple[Demo, ...]
    unsaved: frozenset[str]
    can_undo_delete: bool
    start_options: tuple[StartChoice, ...]
    start_choice: StartChoice
    start_pose: tuple[np.ndarray, np.ndarray] | None
    speed_choice: str
    goal: tuple[np.ndarray, np.ndarray] | None
    learned_goal: tuple[np.ndarray, np.ndarray] | None
    goal_presets: tuple[str, ...]
    skill: Any
    skill_record: SkillRecord | None
    skill_demos_prepared: PreparedDemos | None
    report: dict[str, Any]
    skill_records: tuple[SkillRecord, ...]
    train_params: dict[str, Any]
    auto_play: bool
    handle_version: int
    handle_p: np.ndarray
    handle_q: np.ndarray

    @property
    def visible_demos(self) -> list[Demo]:
        """The demos drawn and trained on."""
        return [d for d in self.demos if not d.hidden]
