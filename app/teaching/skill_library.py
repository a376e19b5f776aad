"""The skills of the teaching app: the one in memory and the ones saved by a :class:`SkillStore`.

:class:`SkillLibrary` keeps the trained skill in memory (the model, its report, its
:class:`app.teaching.skills.SkillRecord` and the demos as the learner saw them, for the teaching
view) and the list of saved skills. A skill that trains is used at once and saved as the active
skill; the active skill is loaded again on start; a saved skill may be loaded, renamed or
deleted, and the skill in memory saved under another name (**Save as**). A skill whose files
cannot be written stays in memory, not saved (its record has no ``uid``).

Like :class:`app.teaching.demos.DemoLibrary`, its actions return a
:class:`app.teaching.notices.Notice` instead of raising, and take the session's lock, which they
share with the rest of the session; model files are read and written without it (a model and
its copies of the demos may be large, and a playback must not stall meanwhile). What depends
on the session's mode (a playback of the skill stops, a training refuses a load, the loaded
skill's training parameters) comes in as small callbacks; the goal of the skill in memory is the
session's :class:`app.teaching.modes.SkillGoal`, which follows the skill.
"""

from __future__ import annotations

import copy
import threading
from collections.abc import Callable
from typing import Any

from app.teaching.modes import SkillGoal
from app.teaching.notices import Level, MessageLog, Notice
from app.teaching.skills import SkillRecord, SkillStore
from app.teaching.storage import Demo, unique_name
from app.teaching.text import name_problem
from app.teaching.training import TrainingJob, prepare_demos
from app.teaching.view import PreparedDemos
from sdsrm.fileio import ModelFileError

#: The answer when a skill was deleted meanwhile (another tab).
_NO_SUCH_SKILL = "No such skill (was it deleted in another tab?)"


def _prepared(record: SkillRecord) -> PreparedDemos | None:
    """The demos of ``record`` as the learner saw them, or None for a skill saved without its demos."""
    try:
        return prepare_demos(record.demos)
    except ValueError:
        return None


class SkillLibrary:
    """The skill in memory and the saved skills.

    Parameters
    ----------
    store : SkillStore
        Where the skills live on disk (read by :meth:`reload`).
    lock : threading.RLock
        The session's lock, held while the skill in memory or the list changes.
    log : MessageLog
        Where the notices go.
    goal : SkillGoal
        The goal of the skill in memory: it adopts each skill used and forgets an unloaded one;
        files get its learned goal, not the one the user moved it to.
    release : callable
        Called with the lock held before a saved skill replaces the skill in memory or the skill
        in memory is deleted (the session stops a playback of it).
    on_loaded : callable
        Called with the lock held and the record of a saved skill just loaded (the session takes
        its training parameters for the next training).
    """

    def __init__(
        self,
        store: SkillStore,
        lock: threading.RLock,
        log: MessageLog,
        goal: SkillGoal,
        *,
        release: Callable[[], None],
        on_loaded: Callable[[SkillRecord], None],
    ) -> None:
        self.store = store
        self._lock = lock
        self._log = log
        self._goal = goal
        self._release = release
        self._on_loaded = on_loaded
        #: the skill in memory (the learner's object), or None
        self.skill: Any = None
        #: the training report of the skill in memory
        self.report: dict[str, Any] = {}
        #: what is known about the skill in memory (``uid`` empty while it is not saved)
        self.record: SkillRecord | None = None
        #: the demos the skill in memory was trained on, as the learner saw them (teaching view)
        self.demos_prepared: PreparedDemos | None = None
        #: the saved skills, in file order, as listed in the GUI
        self.records: list[SkillRecord] = []
        self._names_being_written: set[str] = set()

    # -------------------------------------------------------------------------------- reading
    def reload(self, *, may_use: Callable[[], bool]) -> list[str]:
        """(Re)read the list of saved skills and use the active one if ``may_use()`` (asked with
        the lock held); returns the messages about what was skipped."""
        records, problems = self.store.load()
        active, more = self.store.active()
        problems += more
        loaded: tuple[Any, SkillRecord] | None = None
        record = next((r for r in records if r.uid == active), None)
        if active is not None and record is None:
            problems.append(f"The active skill {active} is not among the saved skills; no skill was loaded")
        elif record is not None:
            try:
                loaded = (self.store.read_model(record.uid), record)
            except (ModelFileError, OSError) as exc:
                problems.append(f"Skipped the skill {record.name!r}: {exc}. The file was left untouched.")
        with self._lock:
            self.records = records
            for msg in problems:
                self._log.notify("warning", msg)
            if loaded is not None and may_use():
                self._use(loaded[0], loaded[1], _prepared(loaded[1]))
                self._on_loaded(loaded[1])
            self._log.changed()
        return problems

    def get(self, uid: str) -> SkillRecord | None:
        """The saved skill with this uid, or None."""
        with self._lock:
            return next((r for r in self.records if r.uid == uid), None)

    @property
    def saved(self) -> bool:
        """Whether the skill in memory is saved (False when there is none)."""
        with self._lock:
            return self.record is not None and bool(self.record.uid)

    # ------------------------------------------------------------------- the skill in memory
    def _use(self, skill: Any, record: SkillRecord, prepared: PreparedDemos | None) -> None:
        """Make ``skill`` the one in memory (lock held)."""
        self.skill = skill
        self.report = dict(record.report)
        self.record = record
        self.demos_prepared = prepared
        self._goal.adopt(skill)
        self._log.changed()

    def use_trained(self, job: TrainingJob, demos: list[Demo]) -> tuple[Any, SkillRecord]:
        """Make the skill ``job`` trained the one in memory, named "skill n" (lock held).

        ``demos`` are the copies of the job's demos for its description (see
        :meth:`app.teaching.demos.DemoLibrary.as_saved_in_skill`). Returns what
        :meth:`save_files` writes: a copy of the model with its learned goal, and its record.
        """
        names = [r.name for r in self.records] + sorted(self._names_being_written)
        record = SkillRecord(
            name=unique_name(f"skill {len(self.records) + 1}", names),
            train_params=dict(job.params),
            report=dict(job.report),
            demos=demos,
        )
        self._use(job.skill, record, job.prepared)
        return self._model_for_file(), record

    def _model_for_file(self) -> Any:
        """A copy of the skill in memory with its learned goal, for writing while it plays (lock held)."""
        model = copy.deepcopy(self.skill)
        if self._goal.learned is not None:
            model.goal_position, model.goal_orientation = (x.copy() for x in self._goal.learned)
        return model

    # -------------------------------------------------------------------------------- writing
    def save_files(self, model: Any, record: SkillRecord, *, replaces: SkillRecord) -> Notice:
        """Write ``model`` as a new skill without the lock; if the skill in memory is still the
        one described by ``replaces``, the new record describes it and becomes the active one."""
        with self._lock:
            self._names_being_written.add(record.name)
        try:
            stored = self.store.add(model, record)
        except Exception as exc:  # noqa: BLE001 - a disk or learner error must not lose the skill in memory
            return self._notify(
                "error",
                f"Could not save the skill {record.name!r} ({type(exc).__name__}: {exc}). "
                "The skill in memory is kept until the app stops: press Save as to try "
                "again",
            )
        finally:
            with self._lock:
                self._names_being_written.discard(record.name)
        with self._lock:
            self.records.append(stored)
            self._log.changed()
            where = self.store.model_path(stored.uid)
            if self.record is not replaces:  # trained or loaded another one meanwhile
                return self._log.notify("success", f"Saved the skill {stored.name!r} ({where})")
            self.record = stored
            try:
                self.store.set_active(stored.uid)
            except OSError as exc:
                return self._log.notify(
                    "warning",
                    f"Saved the skill {stored.name!r} ({where}), but could not mark it "
                    f"as the one to load on start ({exc})",
                )
            return self._log.notify("success", f"Saved the skill {stored.name!r} ({where}); it is loaded on start")

    def save(self, name: str | None = None) -> Notice:
        """Save the skill in memory under a new name (default: its own) and make that the active one."""
        with self._lock:
            current = self.record
            if self.skill is None or current is None:
                return self._log.notify("warning", "No skill to save: train one first (press Train)")
            name = current.name if name is None else name
            problem = name_problem(name)
            if problem:
                return self._log.notify("warning", f"Not saved: {problem}")
            taken = [r.name for r in self.records] + sorted(self._names_being_written)
            record = current.copy(name=unique_name(name.strip(), taken), uid="")
            model = self._model_for_file()
        return self.save_files(model, record, replaces=current)

    # ------------------------------------------------------------------------------- changing
    def load(self, uid: str, *, refusal: Callable[[], Notice | None]) -> Notice:
        """Make a saved skill the one in memory and the active one.

        ``refusal()`` (asked with the lock held, before the model file is read and again after)
        returns the notice of why no skill may be loaded now, or None.
        """
        with self._lock:
            record = self.get(uid)
            if record is None:
                return self._log.notify("error", _NO_SUCH_SKILL)
            refused = refusal()
            if refused is not None:
                return refused
        # The model file is read without the lock.
        try:
            model = self.store.read_model(record.uid)
        except (ModelFileError, OSError) as exc:
            return self._notify(
                "error", f"Could not load the skill {record.name!r}: {exc}. The file was left untouched."
            )
        prepared = _prepared(record)
        with self._lock:
            refused = refusal()  # the mode may have changed while the file was read
            if refused is not None:
                return refused
            self._release()
            self._use(model, record, prepared)
            self._on_loaded(record)
            try:
                self.store.set_active(record.uid)
            except OSError as exc:
                return self._log.notify(
                    "warning",
                    f"Loaded the skill {record.name!r}, but could not mark it as the one to load on start ({exc})",
                )
            return self._log.notify("success", f"Loaded the skill {record.name!r}: press Play")

    def rename(self, uid: str, name: str) -> Notice:
        """Rename a saved skill (names stay unique)."""
        problem = name_problem(name)
        if problem:
            return self._notify("warning", f"Not renamed: {problem}")
        with self._lock:
            record = self.get(uid)
            if record is None:
                return self._log.notify("error", _NO_SUCH_SKILL)
            name = name.strip()
            if name == record.name:
                return self._log.notify("info", f"The skill is already named {name!r}")
            taken = [r.name for r in self.records if r.uid != uid] + sorted(self._names_being_written)
            updated = record.copy(name=unique_name(name, taken))
            self._names_being_written.add(updated.name)
        try:
            self.store.update(updated)  # the description holds the demo copies: without the lock
        except OSError as exc:
            return self._notify("error", f"Could not rename the skill {record.name!r}: {exc}")
        finally:
            with self._lock:
                self._names_being_written.discard(updated.name)
        with self._lock:
            if record in self.records:
                self.records[self.records.index(record)] = updated
            if self.record is record:
                self.record = updated
            self._log.changed()
            return self._log.notify("success", f"Renamed the skill {record.name!r} to {updated.name!r}")

    def delete(self, uid: str) -> Notice:
        """Delete a saved skill: its files move to ``trash/``; if it is in memory it is unloaded."""
        with self._lock:
            record = self.get(uid)
            if record is None:
                return self._log.notify("error", _NO_SUCH_SKILL)
            try:
                where = self.store.delete(uid)
            except OSError as exc:
                return self._log.notify("error", f"Could not delete the skill {record.name!r}: {exc}")
            self.records.remove(record)
            self._log.changed()
            text = f"Deleted the skill {record.name!r} (its files were moved to {where})"
            if self.record is not record:
                return self._log.notify("info", text)
            self._release()
            self.skill, self.record, self.report = None, None, {}
            self.demos_prepared = None
            self._goal.forget_learned()
            try:
                self.store.set_active(None)
            except OSError as exc:
                return self._log.notify("warning", f"{text}; it was in use and is unloaded, but {exc}")
            return self._log.notify("info", f"{text}; it was in use and is unloaded: train or load another")

    def _notify(self, level: Level, text: str) -> Notice:
        with self._lock:
            return self._log.notify(level, text)
