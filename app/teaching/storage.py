"""Demonstrations on disk: one JSON file per demo, written atomically, never overwritten.

A demo file holds one demonstration::

    {"format": "sdsrm-demo", "version": 1, "name": "demo 1", "hidden": false,
     "t": [...], "p": [[x, y, z], ...], "q": [[w, x, y, z], ...]}

and a *bundle* (export, import, the embedded default set) holds several::

    {"format": "sdsrm-demos", "version": 1, "demos": [<demo>, ...]}

``version`` is the format version (:data:`VERSION`); a file without one is version 0 (the
fields of version 1) and is read through :data:`DEMO_MIGRATIONS` / :data:`BUNDLE_MIGRATIONS`
(:func:`sdsrm.fileio.migrated`); a newer version is refused, naming the file and both versions.

:class:`DemoStore` keeps a folder of demo files:

- a new demo gets a fresh file name (``demo-0007.json``) created with :func:`os.link`, which
  fails rather than replace an existing file, so a recording is never overwritten;
- every write goes to a temporary file first and is moved into place with :func:`os.replace`
  (or linked), so a crash leaves either the old file or the new one, never half a file
  (:func:`sdsrm.fileio.atomic_write_bytes`);
- a file that cannot be read is skipped with a message naming it; it is never deleted or
  rewritten;
- deleting a demo moves its file to ``trash/`` instead of unlinking it;
- what is written is read back before it is written: a demo that is stored loads again.

Limits (a file from a browser is untrusted): a file has at most :data:`MAX_FILE_BYTES` bytes,
a bundle at most :data:`MAX_DEMOS_PER_BUNDLE` demos, a demo at most :data:`MAX_SAMPLES` samples
(and an ``.npz`` demo at most :data:`MAX_NPZ_ARRAY_BYTES` of arrays once decompressed, checked
on its headers before anything is read);
names follow :mod:`app.teaching.text` (new names that break its rules are refused, names in existing
files are repaired in memory and reported).

Quaternions are ``(w, x, y, z)``.
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import threading
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from app.teaching.config import UNIT_QUATERNION_TOLERANCE
from app.teaching.text import name_problem, repair_name
from sdsrm.fileio import Migration, ModelFileError, atomic_write_bytes, migrated, read_npz, set_version

FORMAT_DEMO = "sdsrm-demo"
FORMAT_BUNDLE = "sdsrm-demos"
#: The format version of the demo and bundle files written here.
VERSION = 1
#: Version ``v`` of a demo file (or a bundle) -> the migration to ``v + 1``.
DEMO_MIGRATIONS: dict[int, Migration] = {0: set_version(1)}
BUNDLE_MIGRATIONS: dict[int, Migration] = {0: set_version(1)}
MIN_SAMPLES = 2
#: 10 minutes at 100 Hz.
MAX_SAMPLES = 60_000
MAX_DEMOS_PER_BUNDLE = 200
MAX_FILE_BYTES = 20 * 1024 * 1024
#: Arrays of one ``.npz`` demo, decompressed: MAX_SAMPLES samples of t, p and q in float64, and room.
MAX_NPZ_ARRAY_BYTES = 8 * 8 * MAX_SAMPLES + 4096

_FILE_RE = re.compile(r"^demo-(\d+)\.json$")


class DemoFormatError(ValueError):
    """A file or a payload is not a valid demonstration (the message says what is wrong)."""


@dataclasses.dataclass
class Demo:
    """One demonstration of an end-effector pose trajectory.

    Parameters
    ----------
    name : str
        Name shown in the GUI; unique within a :class:`DemoStore`.
    t : array, shape (L,)
        Sample times in seconds, strictly increasing.
    p : array, shape (L, 3)
        Positions in metres, in the robot base frame.
    q : array, shape (L, 4)
        Unit quaternions ``(w, x, y, z)``.
    hidden : bool
        Hidden demos are kept but neither drawn nor used for training.
    uid : str
        The file stem in the store (``""`` while not stored).
    """

    name: str
    t: np.ndarray
    p: np.ndarray
    q: np.ndarray
    hidden: bool = False
    uid: str = ""

    def __post_init__(self) -> None:
        problem = name_problem(self.name)
        if problem:
            raise DemoFormatError(f"demo name {repair_name(self.name)!r}: {problem}")
        self.name = self.name.strip()
        self.t, self.p, self.q = validate_arrays(self.t, self.p, self.q, where=f"demo {self.name!r}")

    @property
    def n_samples(self) -> int:
        """Number of samples ``L``."""
        return int(self.t.shape[0])

    @property
    def duration(self) -> float:
        """Duration in seconds."""
        return float(self.t[-1] - self.t[0])

    @property
    def dt(self) -> float:
        """Mean sampling period in seconds."""
        return self.duration / max(self.n_samples - 1, 1)

    def copy(self, **changes: Any) -> "Demo":
        """Return a copy with some fields changed."""
        fields = dict(
            name=self.name, t=self.t.copy(), p=self.p.copy(), q=self.q.copy(), hidden=self.hidden, uid=self.uid
        )
        fields.update(changes)
        return Demo(**fields)


def validate_arrays(t: Any, p: Any, q: Any, *, where: str = "demo") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Check and normalise the arrays of a demonstration.

    Parameters
    ----------
    t : array_like, shape (L,)
    p : array_like, shape (L, 3)
    q : array_like, shape (L, 4)
        Quaternions ``(w, x, y, z)``; normalised here (they must be within
        :data:`app.teaching.config.UNIT_QUATERNION_TOLERANCE` of unit norm).
    where : str
        Names the demonstration in error messages.

    Returns
    -------
    t, p, q : arrays of float64

    Raises
    ------
    DemoFormatError
        With a message naming ``where``, the field and what was expected.
    """
    try:
        t = np.asarray(t, dtype=float)
        p = np.asarray(p, dtype=float)
        q = np.asarray(q, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DemoFormatError(f"{where}: t, p and q must be numeric arrays ({exc})") from None
    if t.ndim != 1:
        raise DemoFormatError(f"{where}: t must have shape (L,), got {t.shape}")
    n = t.shape[0]
    if n < MIN_SAMPLES:
        raise DemoFormatError(f"{where}: needs at least {MIN_SAMPLES} samples, got {n}")
    if n > MAX_SAMPLES:
        raise DemoFormatError(f"{where}: has {n} samples; at most {MAX_SAMPLES} are accepted")
    if p.shape != (n, 3):
        raise DemoFormatError(f"{where}: p must have shape ({n}, 3) to match t, got {p.shape}")
    if q.shape != (n, 4):
        raise DemoFormatError(f"{where}: q must have shape ({n}, 4) (w, x, y, z) to match t, got {q.shape}")
    for label, arr in (("t", t), ("p", p), ("q", q)):
        if not np.all(np.isfinite(arr)):
            bad = int(np.argwhere(~np.isfinite(arr.reshape(n, -1)))[0, 0])
            raise DemoFormatError(f"{where}: {label} is not finite at sample {bad}")
    if np.any(np.diff(t) <= 0):
        bad = int(np.argwhere(np.diff(t) <= 0)[0, 0]) + 1
        raise DemoFormatError(f"{where}: t must be strictly increasing; sample {bad} is not")
    norms = np.linalg.norm(q, axis=1)
    if np.any(np.abs(norms - 1.0) > UNIT_QUATERNION_TOLERANCE):
        bad = int(np.argmax(np.abs(norms - 1.0)))
        raise DemoFormatError(
            f"{where}: q must hold unit quaternions (w, x, y, z); sample {bad} has norm {norms[bad]:.3f}"
        )
    return t, p, q / norms[:, None]


def demo_to_dict(demo: Demo) -> dict[str, Any]:
    """Serialise one demo to a JSON-ready dict (format ``sdsrm-demo``)."""
    return {
        "format": FORMAT_DEMO,
        "version": VERSION,
        "name": demo.name,
        "hidden": bool(demo.hidden),
        "t": demo.t.tolist(),  # exact: rounded times can stop increasing
        "p": np.round(demo.p, 7).tolist(),
        "q": np.round(demo.q, 8).tolist(),
    }


def demo_from_dict(d: Any, *, where: str = "demo", repairs: list[str] | None = None) -> Demo:
    """Build a :class:`Demo` from a dict as written by :func:`demo_to_dict`.

    Parameters
    ----------
    d : dict
    where : str
        Names the source in error messages.
    repairs : list of str, optional
        Given, a name that breaks the rules of :mod:`app.teaching.text` is repaired and a message is
        appended here; else it is refused.

    Raises
    ------
    DemoFormatError
        If a key is missing, an array is malformed or (without ``repairs``) the name is invalid.
    """
    if not isinstance(d, dict):
        raise DemoFormatError(f"{where}: expected a JSON object, got {type(d).__name__}")
    fmt = d.get("format", FORMAT_DEMO)
    if fmt != FORMAT_DEMO:
        raise DemoFormatError(f"{where}: format is {fmt!r}, expected {FORMAT_DEMO!r}")
    d = migrated(d, DEMO_MIGRATIONS, VERSION, source=where, error=DemoFormatError)
    missing = [k for k in ("t", "p", "q") if k not in d]
    if missing:
        raise DemoFormatError(f"{where}: missing key(s) {', '.join(missing)}; a demo needs t, p and q")
    name = checked_name(d.get("name") or "demo", where, repairs)
    hidden = d.get("hidden", False)
    if not isinstance(hidden, bool):
        raise DemoFormatError(f"{where}: hidden must be true or false, got {hidden!r}")
    t, p, q = validate_arrays(d["t"], d["p"], d["q"], where=f"{where} ({name!r})")
    return Demo(name=name, t=t, p=p, q=q, hidden=hidden)


def checked_name(
    raw: Any,
    where: str,
    repairs: list[str] | None,
    *,
    error: type[ValueError] = DemoFormatError,
    fallback: str = "demo",
) -> str:
    """A name read from a file: valid as it is, else repaired and reported, or refused.

    Parameters
    ----------
    raw : object
        The name as read.
    where : str
        Names the file (or the item in it) in messages.
    repairs : list of str, optional
        Given, an invalid name is repaired (:func:`app.teaching.text.repair_name`) and a message appended
        here; else it is refused.
    error : type of ValueError
        Raised for a refused name.
    fallback : str
        The repaired name when nothing of ``raw`` is left.
    """
    problem = name_problem(raw)
    if problem is None:
        return raw.strip()
    if repairs is None:
        raise error(f"{where}: {problem}")
    name = repair_name(raw, fallback)
    repairs.append(f"{where}: {problem}; it is shown as {name!r} (rename it to fix the file)")
    return name


def bundle_to_bytes(demos: Iterable[Demo]) -> bytes:
    """Serialise demos to a bundle file (format ``sdsrm-demos``) as UTF-8 JSON bytes."""
    payload = {"format": FORMAT_BUNDLE, "version": VERSION, "demos": [demo_to_dict(d) for d in demos]}
    return json.dumps(payload, separators=(",", ":")).encode("utf-8")


def parse_demo_bytes(data: bytes, *, filename: str = "upload", repairs: list[str] | None = None) -> list[Demo]:
    """Read one demo or a bundle from the content of a file.

    Accepts the JSON demo and bundle formats, and ``.npz`` files with arrays ``t``, ``p``, ``q``
    (and optionally ``name``).

    Parameters
    ----------
    data : bytes
        File content.
    filename : str
        Used to pick the format (``.npz``) and in error messages.
    repairs : list of str, optional
        Repair invalid names instead of refusing them (see :func:`demo_from_dict`).

    Returns
    -------
    list of Demo

    Raises
    ------
    DemoFormatError
        If the content is not a demo file or is too large; the message names ``filename``.
    """
    if len(data) > MAX_FILE_BYTES:
        raise DemoFormatError(
            f"{filename}: {len(data) / 1e6:.1f} MB is too large; a demo file has at most {MAX_FILE_BYTES / 1e6:.0f} MB"
        )
    if filename.lower().endswith(".npz") or data[:2] == b"PK":
        try:
            z = read_npz(data, name=filename, max_total_bytes=MAX_NPZ_ARRAY_BYTES, max_array_bytes=MAX_NPZ_ARRAY_BYTES)
        except ModelFileError as exc:
            raise DemoFormatError(f"not a readable .npz demo file: {exc}") from None
        missing = [k for k in ("t", "p", "q") if k not in z]
        if missing:
            raise DemoFormatError(f"{filename}: .npz lacks array(s) {', '.join(missing)}")
        raw_name = str(z["name"]) if "name" in z else Path(filename).stem
        name = checked_name(raw_name, filename, repairs)
        t, p, q = validate_arrays(z["t"], z["p"], z["q"], where=filename)
        return [Demo(name=name, t=t, p=p, q=q)]
    try:
        payload = json.loads(data.decode("utf-8"))
    except UnicodeDecodeError:
        raise DemoFormatError(f"{filename}: not a demo file (binary content, expected JSON or .npz)") from None
    except json.JSONDecodeError as exc:
        raise DemoFormatError(f"{filename}: not a demo file (invalid JSON: {exc.msg} at line {exc.lineno})") from None
    if isinstance(payload, dict) and payload.get("format") == FORMAT_BUNDLE:
        payload = migrated(payload, BUNDLE_MIGRATIONS, VERSION, source=filename, error=DemoFormatError)
        items = payload.get("demos")
        if not isinstance(items, list) or not items:
            raise DemoFormatError(f"{filename}: bundle has no demos")
        if len(items) > MAX_DEMOS_PER_BUNDLE:
            raise DemoFormatError(
                f"{filename}: bundle has {len(items)} demos; at most {MAX_DEMOS_PER_BUNDLE} are accepted"
            )
        return [demo_from_dict(item, where=f"{filename}, demo {i}", repairs=repairs) for i, item in enumerate(items)]
    if isinstance(payload, dict) and ("format" in payload or "t" in payload):
        return [demo_from_dict(payload, where=filename, repairs=repairs)]
    raise DemoFormatError(f"{filename}: not a demo file (expected format {FORMAT_DEMO!r} or {FORMAT_BUNDLE!r})")


def _demo_file_bytes(demo: Demo) -> bytes:
    """The file content of ``demo``, checked to read back (else DemoFormatError, nothing written)."""
    data = json.dumps(demo_to_dict(demo), separators=(",", ":")).encode("utf-8")
    parse_demo_bytes(data, filename=f"{demo.name!r} as stored")
    return data


class DemoStore:
    """A folder of demo files, one per demonstration.

    Parameters
    ----------
    folder : path
        Created if missing. Deleted demos go to ``folder/trash``.

    Notes
    -----
    The store is thread-safe; its methods take an internal lock.
    """

    def __init__(self, folder: str | os.PathLike[str]) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.trash = self.folder / "trash"
        self._lock = threading.RLock()

    # -- reading -------------------------------------------------------------------------------
    def load(self) -> tuple[list[Demo], list[str]]:
        """Read every demo file of the folder, in file-name order.

        Returns
        -------
        demos : list of Demo
            With ``uid`` set to the file stem.
        problems : list of str
            One message per file that was skipped (it is left untouched).
        """
        demos: list[Demo] = []
        problems: list[str] = []
        with self._lock:
            for path in sorted(self.folder.glob("*.json")):
                if path.name.startswith("."):
                    continue
                repairs: list[str] = []
                try:
                    items = parse_demo_bytes(path.read_bytes(), filename=path.name, repairs=repairs)
                    if len(items) != 1:
                        raise DemoFormatError(f"{path.name}: holds {len(items)} demos, expected one per file")
                except (DemoFormatError, OSError) as exc:
                    problems.append(f"Skipped {path}: {exc}. The file was left untouched.")
                    continue
                problems.extend(repairs)
                demo = items[0]
                demo.uid = path.stem
                demos.append(demo)
        return demos, problems

    def is_empty(self) -> bool:
        """Whether the folder holds no demo file at all (readable or not, trash included)."""
        return not any(p for p in self.folder.glob("*.json") if not p.name.startswith(".")) and not (
            self.trash.exists() and any(self.trash.iterdir())
        )

    # -- writing -------------------------------------------------------------------------------
    def _next_index(self) -> int:
        used = [0]
        for folder in (self.folder, self.trash):
            if folder.exists():
                for p in folder.iterdir():
                    m = _FILE_RE.match(p.name)
                    if m:
                        used.append(int(m.group(1)))
        return max(used) + 1

    def add(self, demo: Demo) -> Demo:
        """Store a new demo in a new file; its ``uid`` is set and returned in a copy.

        The file name is fresh; if another process took it meanwhile the next one is used, so
        an existing file is never replaced.
        """
        data = _demo_file_bytes(demo)
        with self._lock:
            index = self._next_index()
            for _ in range(1000):
                path = self.folder / f"demo-{index:04d}.json"
                try:
                    atomic_write_bytes(path, data, exclusive=True)
                except FileExistsError:
                    index += 1
                    continue
                return demo.copy(uid=path.stem)
            raise OSError(f"could not find a free file name in {self.folder}")

    def update(self, demo: Demo) -> None:
        """Rewrite the file of a stored demo (rename, hide) atomically."""
        if not demo.uid:
            raise ValueError(f"demo {demo.name!r} is not stored yet; use add()")
        data = _demo_file_bytes(demo)
        with self._lock:
            path = self.folder / f"{demo.uid}.json"
            if not path.exists():
                raise FileNotFoundError(f"{path} is gone; cannot update demo {demo.name!r}")
            atomic_write_bytes(path, data)

    def delete(self, uid: str) -> Path:
        """Move a demo's file to ``trash/`` (nothing is unlinked); returns its new path."""
        with self._lock:
            path = self.folder / f"{uid}.json"
            self.trash.mkdir(exist_ok=True)
            target = self.trash / path.name
            n = 1
            while target.exists():
                target = self.trash / f"{path.stem}.{n}.json"
                n += 1
            os.replace(path, target)
            return target

    def restore(self, trashed: Path, uid: str) -> Demo:
        """Move a file that :meth:`delete` put in ``trash/`` back as demo ``uid`` and return the demo.

        Raises
        ------
        FileExistsError
            If a demo file ``uid`` exists again (nothing is overwritten).
        DemoFormatError
            If the file in the trash is no longer a demo (it stays there).
        """
        with self._lock:
            target = self.folder / f"{uid}.json"
            if target.exists():
                raise FileExistsError(f"{target} exists; {trashed.name} stays in {self.trash}")
            items = parse_demo_bytes(trashed.read_bytes(), filename=trashed.name)
            if len(items) != 1:
                raise DemoFormatError(f"{trashed.name}: holds {len(items)} demos, expected one per file")
            os.replace(trashed, target)
            return items[0].copy(uid=uid)


def unique_name(name: str, existing: Iterable[str]) -> str:
    """Return ``name``, or ``name (2)``, ``name (3)``, ... so that it is not in ``existing``."""
    taken = set(existing)
    base = name.strip() or "demo"
    if base not in taken:
        return base
    m = re.match(r"^(.*) \((\d+)\)$", base)
    stem, n = (m.group(1), int(m.group(2))) if m else (base, 1)
    while True:
        n += 1
        candidate = f"{stem} ({n})"
        if candidate not in taken:
            return candidate
