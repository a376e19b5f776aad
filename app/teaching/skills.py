"""Trained skills on disk: a model file and its description, written atomically, never overwritten.

A saved skill is two files with one stem, its uid (``skill-0003``):

- ``skill-0003.npz``, the model as :meth:`sdsrm.skill.PoseSkill.save` writes it, read back by
  :meth:`sdsrm.skill.PoseSkill.load` (which checks every entry and raises
  :class:`sdsrm.ModelFileError` for a bad file);
- ``skill-0003.json``, what the app knows about it::

    {"format": "sdsrm-skill", "version": 1, "name": "skill 1", "created": 1718000000.0,
     "train_params": {"n_components": 10, "gain": null, "k_p_goal": 1000.0, "k_o_goal": 150.0, "seed": 0},
     "report": {"train_time_s": 0.13, "rmse_position_m": 0.0064, ...},
     "demos": [{"uid": "demo-0001", "format": "sdsrm-demo", "name": "stack 1", ...}, ...]}

  ``demos`` are copies of the demonstrations the skill was trained on (format ``sdsrm-demo`` of
  :mod:`app.teaching.storage`, plus the ``uid`` each had then, ``""`` for one never saved), so a skill
  keeps its demos when their files are deleted. ``created`` is in seconds since the epoch.

The skill the app loads on start is named in ``active.json`` (``uid`` null: none)::

    {"format": "sdsrm-active-skill", "version": 1, "uid": "skill-0003"}

``version`` is the format version of each (:data:`VERSION`); a file without one is version 0
(the fields of version 1) and is read through :data:`DESCRIPTION_MIGRATIONS` /
:data:`ACTIVE_MIGRATIONS` (:func:`sdsrm.fileio.migrated`); a newer version is refused, naming
the file and both versions.

:class:`SkillStore` keeps a folder of skills by the rules of :class:`app.teaching.storage.DemoStore`:

- a new skill gets a fresh uid; both of its files are created with :func:`os.link`
  (:func:`sdsrm.fileio.atomic_write_bytes` with ``exclusive=True``), which fails rather than
  replace a file, so a skill never overwrites another;
- every write goes to a temporary file first and is moved into place, so a crash leaves the old
  file or the new one, never half a file;
- what is written is read back before it is written: a model file loads again, a description
  parses again;
- a file that cannot be read is skipped with a message naming it; it is never deleted or
  rewritten (``active.json`` excepted: it only points at a skill and is rewritten when another
  skill becomes active);
- deleting a skill moves its two files to ``trash/``;
- names follow :mod:`app.teaching.text`: new invalid names are refused, names in existing files are
  repaired in memory and reported.

A description has at most :data:`MAX_DESCRIPTION_BYTES` bytes. Quaternions are ``(w, x, y, z)``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import secrets
import threading
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from app.teaching.storage import Demo, DemoFormatError, checked_name, demo_from_dict, demo_to_dict
from sdsrm.fileio import Migration, atomic_write_bytes, migrated, set_version

FORMAT_SKILL = "sdsrm-skill"
FORMAT_ACTIVE = "sdsrm-active-skill"
#: The format version of the skill descriptions and of ``active.json``.
VERSION = 1
#: Version ``v`` of a skill description (or of ``active.json``) -> the migration to ``v + 1``.
DESCRIPTION_MIGRATIONS: dict[int, Migration] = {0: set_version(1)}
ACTIVE_MIGRATIONS: dict[int, Migration] = {0: set_version(1)}
ACTIVE_FILE = "active.json"
#: A description holds copies of the demos: room for a few long ones.
MAX_DESCRIPTION_BYTES = 64 * 1024 * 1024

_UID_RE = re.compile(r"^skill-\d{4,}$")
_DESCRIPTION_RE = re.compile(r"^(skill-\d{4,})\.json$")
#: Any file of a skill uid, in the folder or in the trash (``skill-0003.1.npz`` there).
_INDEX_RE = re.compile(r"^skill-(\d{4,})\.")

ModelLoader = Callable[[Path], Any]


class SkillFormatError(ValueError):
    """A skill description is not valid (the message names the file and what is wrong)."""


def _default_loader(path: Path) -> Any:
    from sdsrm.skill import PoseSkill

    return PoseSkill.load(path)


@dataclasses.dataclass
class SkillRecord:
    """What the app keeps about one trained skill besides its model.

    Parameters
    ----------
    name : str
        Name shown in the GUI; valid by :func:`app.teaching.text.name_problem`.
    train_params : dict
        The training parameters (``n_components``, ``gain``, ``k_p_goal``, ``k_o_goal``, ...).
    report : dict
        The training report (:attr:`app.teaching.training.TrainingJob.report`).
    demos : list of Demo
        Copies of the demos it was trained on; each ``uid`` is the one the demo had then.
    created : float
        When it was trained, seconds since the epoch.
    uid : str
        The file stem in the store (``""`` while not stored).
    """

    name: str
    train_params: dict[str, Any]
    report: dict[str, Any]
    demos: list[Demo]
    created: float = dataclasses.field(default_factory=time.time)
    uid: str = ""

    def __post_init__(self) -> None:
        self.name = checked_name(self.name, "skill name", None, error=SkillFormatError)

    @property
    def demo_uids(self) -> list[str]:
        """The uids of the demos it was trained on (``""`` for a demo never saved)."""
        return [d.uid for d in self.demos]

    def copy(self, **changes: Any) -> "SkillRecord":
        """Return a copy with some fields changed."""
        fields = dict(
            name=self.name,
            train_params=dict(self.train_params),
            report=dict(self.report),
            demos=list(self.demos),
            created=self.created,
            uid=self.uid,
        )
        fields.update(changes)
        return SkillRecord(**fields)


def _plain(value: Any) -> Any:
    """``value`` as strict JSON: numpy numbers and arrays as lists, non-finite numbers as null."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return str(value)


def description_bytes(record: SkillRecord) -> bytes:
    """The description file of ``record``, checked to parse again (else SkillFormatError)."""
    payload = {
        "format": FORMAT_SKILL,
        "version": VERSION,
        "name": record.name,
        "created": float(record.created),
        "train_params": _plain(record.train_params),
        "report": _plain(record.report),
        "demos": [{"uid": d.uid, **demo_to_dict(d)} for d in record.demos],
    }
    data = json.dumps(payload, separators=(",", ":"), allow_nan=False).encode("utf-8")
    parse_description(data, filename=f"skill {record.name!r} as stored")
    return data


def parse_description(data: bytes, *, filename: str = "skill", repairs: list[str] | None = None) -> SkillRecord:
    """Read a skill description (see the module docstring).

    Parameters
    ----------
    data : bytes
        File content.
    filename : str
        Names the source in error messages.
    repairs : list of str, optional
        Given, invalid names (of the skill and of its demo copies) are repaired and reported
        here; else they are refused.

    Returns
    -------
    SkillRecord
        With ``uid`` empty.

    Raises
    ------
    SkillFormatError
        Naming ``filename`` and what is wrong.
    """
    if len(data) > MAX_DESCRIPTION_BYTES:
        raise SkillFormatError(
            f"{filename}: {len(data) / 1e6:.1f} MB is too large; a skill description has at "
            f"most {MAX_DESCRIPTION_BYTES / 1e6:.0f} MB"
        )
    try:
        payload = json.loads(data.decode("utf-8"))
    except UnicodeDecodeError:
        raise SkillFormatError(f"{filename}: not a skill description (binary content, expected JSON)") from None
    except json.JSONDecodeError as exc:
        raise SkillFormatError(
            f"{filename}: not a skill description (invalid JSON: {exc.msg} at line {exc.lineno})"
        ) from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT_SKILL:
        raise SkillFormatError(f"{filename}: not a skill description (expected format {FORMAT_SKILL!r})")
    payload = migrated(payload, DESCRIPTION_MIGRATIONS, VERSION, source=filename, error=SkillFormatError)
    name = checked_name(payload.get("name"), filename, repairs, error=SkillFormatError, fallback="skill")
    created = payload.get("created", 0.0)
    if isinstance(created, bool) or not isinstance(created, (int, float)) or not math.isfinite(created):
        raise SkillFormatError(f"{filename}: created must be a number of seconds, got {created!r}")
    sections = {}
    for key in ("train_params", "report"):
        value = payload.get(key, {})
        if not isinstance(value, dict):
            raise SkillFormatError(f"{filename}: {key} must be a JSON object, got {type(value).__name__}")
        sections[key] = value
    items = payload.get("demos", [])
    if not isinstance(items, list):
        raise SkillFormatError(f"{filename}: demos must be a list, got {type(items).__name__}")
    demos = []
    for i, item in enumerate(items):
        where = f"{filename}, demo {i}"
        try:
            demo = demo_from_dict(item, where=where, repairs=repairs)
        except DemoFormatError as exc:
            raise SkillFormatError(str(exc)) from None
        uid = item.get("uid", "")
        if not isinstance(uid, str):
            raise SkillFormatError(f"{where}: uid must be text, got {type(uid).__name__}")
        demo.uid = uid
        demos.append(demo)
    return SkillRecord(
        name=name, train_params=sections["train_params"], report=sections["report"], demos=demos, created=float(created)
    )


class SkillStore:
    """A folder of saved skills (see the module docstring).

    Parameters
    ----------
    folder : path
        Created if missing. Deleted skills go to ``folder/trash``.
    loader : callable, optional
        Reads a model file: ``loader(path) -> skill``, raising :class:`sdsrm.ModelFileError` for a
        bad file; default :meth:`sdsrm.skill.PoseSkill.load`. Tests pass the loader of a fake.

    Notes
    -----
    The store is thread-safe; its methods take an internal lock.
    """

    def __init__(self, folder: str | os.PathLike[str], *, loader: ModelLoader | None = None) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.trash = self.folder / "trash"
        self.loader: ModelLoader = loader or _default_loader
        self._lock = threading.RLock()

    def _path(self, uid: str, suffix: str) -> Path:
        # A uid names a file here and nothing else: no separators, no "..".
        if not isinstance(uid, str) or not _UID_RE.match(uid):
            raise ValueError(f"{uid!r} is not a skill uid (expected skill-NNNN)")
        return self.folder / f"{uid}{suffix}"

    def model_path(self, uid: str) -> Path:
        """The model file of the skill ``uid``."""
        return self._path(uid, ".npz")

    # -- reading -------------------------------------------------------------------------------
    def load(self) -> tuple[list[SkillRecord], list[str]]:
        """Read every skill description of the folder, in file-name order (models are not read).

        Returns
        -------
        records : list of SkillRecord
            With ``uid`` set to the file stem.
        problems : list of str
            One message per file that was skipped (it is left untouched) or name repaired.
        """
        records: list[SkillRecord] = []
        problems: list[str] = []
        with self._lock:
            described = set()
            for path in sorted(self.folder.glob("skill-*.json")):
                m = _DESCRIPTION_RE.match(path.name)
                if not m:
                    continue
                described.add(m.group(1))
                repairs: list[str] = []
                try:
                    if path.stat().st_size > MAX_DESCRIPTION_BYTES:
                        raise SkillFormatError(f"{path.name}: larger than {MAX_DESCRIPTION_BYTES / 1e6:.0f} MB")
                    record = parse_description(path.read_bytes(), filename=path.name, repairs=repairs)
                    if not self.model_path(m.group(1)).is_file():
                        raise SkillFormatError(f"{path.name}: its model file {m.group(1)}.npz is missing")
                except (SkillFormatError, OSError) as exc:
                    problems.append(f"Skipped {path}: {exc}. The file was left untouched.")
                    continue
                problems.extend(repairs)
                record.uid = m.group(1)
                records.append(record)
            for path in sorted(self.folder.glob("skill-*.npz")):
                if _UID_RE.match(path.stem) and path.stem not in described:
                    problems.append(
                        f"Skipped {path}: a model file without its description {path.stem}.json. "
                        "The file was left untouched."
                    )
        return records, problems

    def read_model(self, uid: str) -> Any:
        """Load the model of the skill ``uid`` with the store's loader.

        Raises
        ------
        sdsrm.ModelFileError
            The file is not a valid model file (it is left untouched).
        OSError
            The file is missing or unreadable.
        """
        return self.loader(self.model_path(uid))

    def active(self) -> tuple[str | None, list[str]]:
        """The uid named in ``active.json`` (None: none or no file), and messages if it is unreadable."""
        path = self.folder / ACTIVE_FILE
        with self._lock:
            if not path.exists():
                return None, []
            try:
                if path.stat().st_size > 4096:
                    raise ValueError("larger than 4 kB")
                payload = json.loads(path.read_bytes().decode("utf-8"))
                if not isinstance(payload, dict) or payload.get("format") != FORMAT_ACTIVE:
                    raise ValueError(f"expected format {FORMAT_ACTIVE!r}")
                payload = migrated(payload, ACTIVE_MIGRATIONS, VERSION, source=ACTIVE_FILE)
                uid = payload.get("uid")
                if uid is not None and not (isinstance(uid, str) and _UID_RE.match(uid)):
                    raise ValueError(f"uid {uid!r} is not a skill uid")
            except (OSError, ValueError) as exc:  # JSON and Unicode errors are ValueErrors
                return None, [
                    f"Ignored {path}: {exc}; no skill was loaded (the file is rewritten when a skill is "
                    "loaded or saved)"
                ]
            return uid, []

    # -- writing -------------------------------------------------------------------------------
    def _next_index(self) -> int:
        used = [0]
        for folder in (self.folder, self.trash):
            if folder.exists():
                for p in folder.iterdir():
                    m = _INDEX_RE.match(p.name)
                    if m:
                        used.append(int(m.group(1)))
        return max(used) + 1

    def add(self, skill: Any, record: SkillRecord) -> SkillRecord:
        """Store a new skill (its model and its description) under a fresh uid.

        Parameters
        ----------
        skill : PoseSkill-like
            Has ``save(path)``.
        record : SkillRecord
            Its description; the returned copy has ``uid`` set.

        Raises
        ------
        OSError
            A file cannot be written; no file of another skill is changed.
        sdsrm.ModelFileError, SkillFormatError
            What would be written does not read back; nothing is written.
        """
        description = description_bytes(record)
        with self._lock:
            # PoseSkill.save replaces whatever is at its path, so it writes to a private name and
            # the bytes are then created exclusively under the fresh uid.
            staging = self.folder / f".staging-{secrets.token_hex(6)}.npz"
            try:
                skill.save(staging)
                model = staging.read_bytes()
                self.loader(staging)
            finally:
                staging.unlink(missing_ok=True)
            index = self._next_index()
            for _ in range(1000):
                uid = f"skill-{index:04d}"
                index += 1
                try:
                    atomic_write_bytes(self._path(uid, ".npz"), model, exclusive=True)
                except FileExistsError:
                    continue
                try:
                    atomic_write_bytes(self._path(uid, ".json"), description, exclusive=True)
                except BaseException as exc:
                    # The model file was created a moment ago by this call; alone it is of no use.
                    self._path(uid, ".npz").unlink(missing_ok=True)
                    if isinstance(exc, FileExistsError):
                        continue
                    raise
                return record.copy(uid=uid)
            raise OSError(f"could not find a free skill file name in {self.folder}")

    def update(self, record: SkillRecord) -> None:
        """Rewrite the description of a stored skill (a rename) atomically; its model is not touched."""
        description = description_bytes(record)
        with self._lock:
            path = self._path(record.uid, ".json")
            if not path.exists():
                raise FileNotFoundError(f"{path} is gone; cannot update skill {record.name!r}")
            atomic_write_bytes(path, description)

    def set_active(self, uid: str | None) -> None:
        """Name the skill the app loads on start (None: none), atomically."""
        if uid is not None:
            self._path(uid, ".npz")  # checks the uid
        data = json.dumps({"format": FORMAT_ACTIVE, "version": VERSION, "uid": uid}).encode("utf-8")
        with self._lock:
            atomic_write_bytes(self.folder / ACTIVE_FILE, data)

    def delete(self, uid: str) -> Path:
        """Move both files of a skill to ``trash/`` (nothing is unlinked); returns the trash folder."""
        with self._lock:
            sources = [self._path(uid, ".json"), self._path(uid, ".npz")]
            self.trash.mkdir(exist_ok=True)
            n = 0
            while True:
                tag = f".{n}" if n else ""
                targets = [self.trash / f"{uid}{tag}.json", self.trash / f"{uid}{tag}.npz"]
                if not any(t.exists() for t in targets):
                    break
                n += 1
            # The description first: without it the skill is no longer listed, whatever follows.
            for source, target in zip(sources, targets):
                if source.exists():
                    os.replace(source, target)
            return self.trash
