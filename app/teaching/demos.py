"""The demonstrations of the teaching app: the list in memory and the files of a :class:`DemoStore`.

:class:`DemoLibrary` keeps the demos in the order they were added, the ones kept in memory
because their file could not be written (:attr:`DemoLibrary.unsaved`) and the deleted ones
that Undo delete can bring back (:attr:`DemoLibrary.deleted`). Its actions return a
:class:`app.teaching.notices.Notice` instead of raising, and take the session's lock, which they share
with the rest of the session; files are written without it where they may be large.
"""

from __future__ import annotations

import threading
from pathlib import Path

from app.teaching.notices import Level, MessageLog, Notice
from app.teaching.storage import Demo, DemoFormatError, DemoStore, bundle_to_bytes, parse_demo_bytes, unique_name
from app.teaching.text import name_problem

#: The answer when a demo was deleted meanwhile (another tab).
_NO_SUCH_DEMO = "No such demo (was it deleted in another tab?)"


class DemoLibrary:
    """The demos in memory and on disk.

    Parameters
    ----------
    store : DemoStore
        Where the demos live on disk (read by :meth:`reload`).
    lock : threading.RLock
        The session's lock, held while the list changes.
    log : MessageLog
        Where the notices go.
    """

    def __init__(self, store: DemoStore, lock: threading.RLock, log: MessageLog) -> None:
        self.store = store
        self._lock = lock
        self._log = log
        #: every demo, hidden ones too, in the order they were added
        self.demos: list[Demo] = []
        #: uids of recordings kept in memory because their file could not be written
        self.unsaved: set[str] = set()
        #: deleted demos and where their files went, for :meth:`undo_delete` (last one last)
        self.deleted: list[tuple[Demo, Path]] = []
        self._unsaved_count = 0
        self._names_being_written: set[str] = set()

    # -------------------------------------------------------------------------------- reading
    def reload(self) -> list[str]:
        """(Re)read the demos from the store; returns the messages about skipped files."""
        demos, problems = self.store.load()
        with self._lock:
            self.demos = demos
            for msg in problems:
                self._log.notify("warning", msg)
            self._log.changed()
        return problems

    def visible(self) -> list[Demo]:
        """The demos used for training and drawn in the scene."""
        with self._lock:
            return [d for d in self.demos if not d.hidden]

    def get(self, uid: str) -> Demo | None:
        """The demo with this uid, or None."""
        with self._lock:
            return next((d for d in self.demos if d.uid == uid), None)

    def next_recording_name(self) -> str:
        """The name a recording gets when the user gives none."""
        with self._lock:
            return f"demo {len(self.demos) + 1}"

    def as_saved_in_skill(self, demos: list[Demo]) -> list[Demo]:
        """Copies of ``demos`` for a skill's description: a demo never saved gets the uid ``""``."""
        with self._lock:
            return [d.copy(uid="" if d.uid in self.unsaved else d.uid) for d in demos]

    # -------------------------------------------------------------------------------- adding
    def add(self, demo: Demo) -> Demo:
        """Store a demo under a unique name and append it (the file is written first).

        The file is written without the lock (a large import must not stall the simulation);
        the name is reserved meanwhile, so names stay unique.

        Raises
        ------
        OSError
            If the file cannot be written; nothing is appended.
        """
        with self._lock:
            name = unique_name(demo.name, [d.name for d in self.demos] + sorted(self._names_being_written))
            self._names_being_written.add(name)
        try:
            stored = self.store.add(demo.copy(name=name))
        finally:
            with self._lock:
                self._names_being_written.discard(name)
        with self._lock:
            self.demos.append(stored)
            self._log.changed()
            return stored

    def add_recording(self, demo: Demo) -> Notice:
        """Save a new recording; one whose file cannot be written is kept in memory (see :meth:`save_unsaved`)."""
        try:
            stored = self.add(demo)
        except OSError as exc:
            with self._lock:
                kept = self._keep_unsaved(demo)
                return self._log.notify(
                    "error",
                    f"Could not save the recording ({exc}). It is kept in memory as "
                    f"{kept.name!r}: press Save again once the folder is writable",
                )
        with self._lock:
            return self._log.notify(
                "success",
                f"Saved {stored.name!r}: {stored.n_samples} samples, {stored.duration:.1f} s "
                f"({self.store.folder / (stored.uid + '.json')})",
            )

    def _keep_unsaved(self, demo: Demo) -> Demo:
        self._unsaved_count += 1
        kept = demo.copy(
            name=unique_name(demo.name, [d.name for d in self.demos]), uid=f"unsaved-{self._unsaved_count}"
        )
        self.demos.append(kept)
        self.unsaved.add(kept.uid)
        self._log.changed()
        return kept

    def save_unsaved(self) -> Notice:
        """Try again to write the demos kept in memory."""
        with self._lock:
            pending = [d for d in self.demos if d.uid in self.unsaved]
            if not pending:
                return self._log.notify("info", "Every demo is saved")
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
            self._log.changed()
            if failed:
                return self._log.notify(
                    "error",
                    f"Saved {len(saved)} of {len(pending)} demo(s); still not saved "
                    f"({failed}): they stay in memory, try again",
                )
            return self._log.notify("success", f"Saved {', '.join(repr(n) for n in saved)} to {self.store.folder}")

    def import_bytes(self, filename: str, data: bytes) -> Notice:
        """Import demos from an uploaded file (JSON demo, JSON bundle or .npz)."""
        try:
            demos = parse_demo_bytes(data, filename=filename)
        except DemoFormatError as exc:
            return self._notify("error", f"Import failed, nothing was added. {exc}")
        names = []
        for d in demos:
            try:
                names.append(self.add(d).name)
            except (OSError, DemoFormatError) as exc:
                added = f"; imported {len(names)} before it: {', '.join(names)}" if names else ""
                return self._notify(
                    "error", f"Import from {filename} stopped at {d.name!r}, which could not be saved ({exc}){added}"
                )
        return self._notify("success", f"Imported {len(names)} demo(s) from {filename}: {', '.join(names)}")

    def export_bytes(self) -> bytes:
        """All demos (hidden ones too) as one bundle file (serialised without the lock)."""
        with self._lock:
            demos = list(self.demos)
        return bundle_to_bytes(demos)

    # ------------------------------------------------------------------------------- changing
    def _replace(self, old: Demo, new: Demo) -> None:
        """Write ``new`` over ``old`` (not for a demo kept in memory) and put it in its place (lock held).

        Raises
        ------
        OSError
            If the file cannot be written; the list is unchanged.
        """
        if old.uid not in self.unsaved:
            self.store.update(new)
        self.demos[self.demos.index(old)] = new

    def rename(self, uid: str, name: str) -> Notice:
        """Rename a demo (names stay unique)."""
        with self._lock:
            d = self.get(uid)
            if d is None:
                return self._log.notify("error", _NO_SUCH_DEMO)
            problem = name_problem(name)
            if problem:
                return self._log.notify("warning", f"Not renamed: {problem}")
            name = name.strip()
            if name == d.name:
                return self._log.notify("info", f"Demo is already named {name!r}")
            new = unique_name(name, [x.name for x in self.demos if x.uid != uid])
            try:
                self._replace(d, d.copy(name=new))
            except OSError as exc:
                return self._log.notify("error", f"Could not rename {d.name!r}: {exc}")
            return self._log.notify("success", f"Renamed {d.name!r} to {new!r}")

    def set_hidden(self, uid: str, hidden: bool) -> Notice:
        """Hide (keep but do not draw or train on) or show a demo."""
        with self._lock:
            d = self.get(uid)
            if d is None:
                return self._log.notify("error", _NO_SUCH_DEMO)
            try:
                self._replace(d, d.copy(hidden=bool(hidden)))
            except OSError as exc:
                return self._log.notify("error", f"Could not change {d.name!r}: {exc}")
            return self._log.notify("info", f"{'Hid' if hidden else 'Showing'} {d.name!r}")

    def put_aside(self) -> Notice:
        """Hide every visible demo (kept, and shown again at will), to teach another motion."""
        with self._lock:
            aside = [d for d in self.demos if not d.hidden]
            failed = []
            for d in aside:
                try:
                    self._replace(d, d.copy(hidden=True))
                except OSError as exc:
                    failed.append(f"{d.name!r} ({exc})")
            self._log.changed()
            if failed:
                return self._log.notify("error", f"Could not put aside {', '.join(failed)}")
            return self._log.notify(
                "info",
                f"Put {len(aside)} demo(s) aside (hidden, not deleted): record the demos of the new skill, then Train",
            )

    def delete(self, uid: str) -> Notice:
        """Delete a demo: its file moves to the store's ``trash/`` folder."""
        with self._lock:
            d = self.get(uid)
            if d is None:
                return self._log.notify("error", _NO_SUCH_DEMO)
            if uid in self.unsaved:
                self.demos.remove(d)
                self.unsaved.discard(uid)
                self._log.changed()
                return self._log.notify("info", f"Deleted {d.name!r}, which was never saved to a file")
            try:
                where = self.store.delete(uid)
            except OSError as exc:
                return self._log.notify("error", f"Could not delete {d.name!r}: {exc}")
            self.demos.remove(d)
            self.deleted.append((d, where))
            self._log.changed()
            return self._log.notify(
                "info", f"Deleted {d.name!r} (its file was moved to {where.parent}; Undo delete brings it back)"
            )

    def undo_delete(self) -> Notice:
        """Bring back the demo deleted last (its file returns from ``trash/``)."""
        with self._lock:
            if not self.deleted:
                return self._log.notify("info", "Nothing to undo")
            d, where = self.deleted[-1]
            try:
                restored = self.store.restore(where, d.uid)
            except OSError as exc:
                return self._log.notify("error", f"Could not bring back {d.name!r}: {exc}")
            self.deleted.pop()
            name = unique_name(d.name, [x.name for x in self.demos])
            if name != d.name:  # the name was taken meanwhile
                restored = restored.copy(name=name)
                try:
                    self.store.update(restored)
                except OSError as exc:
                    return self._log.notify("warning", f"Brought back {d.name!r}, but could not rename it: {exc}")
            self.demos.append(restored)
            self._log.changed()
            return self._log.notify("info", f"Brought back {restored.name!r}")

    def _notify(self, level: Level, text: str) -> Notice:
        with self._lock:
            return self._log.notify(level, text)
