"""Files on disk: writes that never destroy what they replace, and ``.npz`` reads that trust nothing.

* :func:`atomic_write_bytes` writes to a temporary file in the destination's folder, flushes and
  fsyncs it, and only then moves it into place with :func:`os.replace` (or creates the name with
  :func:`os.link`, which never replaces anything, with ``exclusive=True``). If anything fails
  before the move (a full disk, a failing fsync, an exception), the file that was there is left
  as it was, byte for byte, and the temporary file is removed.
* :func:`read_npz` reads an ``.npz`` archive of plain arrays without pickle. Before any array is
  read, every member's ``.npy`` header is checked (a known format version, a plain dtype, no
  object arrays) and its size is added up, so a crafted header cannot make it allocate more than
  the given limits. Whatever is wrong with a file that exists, it raises :class:`ModelFileError`
  naming the file and the problem; a missing or unreadable file raises the :class:`OSError` of
  the operating system.
* :func:`migrated` brings the JSON object of a file written by an older version of the format up
  to the current one, through a table of migrations (one per version step), and refuses a file
  of a newer version, naming it and both versions.
"""

from __future__ import annotations

import io
import os
import secrets
import zipfile
import zlib
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import IO, Any

import numpy as np

#: Largest single array :func:`read_npz` reads by default (bytes).
MAX_ARRAY_BYTES = 64 * 2**20
#: Largest sum of the arrays of one archive :func:`read_npz` reads by default (bytes).
MAX_TOTAL_BYTES = 256 * 2**20
#: Most members :func:`read_npz` accepts in one archive.
MAX_MEMBERS = 256
#: Array kinds a model file may hold: booleans, integers, floats, text (no objects, no bytes).
_PLAIN_KINDS = frozenset("biufU")
#: Bytes per write call (a short write is continued where it stopped).
_CHUNK = 1 << 20


#: A migration: the JSON object of a file of version ``v`` -> that of version ``v + 1``.
Migration = Callable[[dict[str, Any]], dict[str, Any]]
#: The key of a file's format version; a file without it is version 0 (written before files
#: carried a version).
VERSION_KEY = "version"


def migrated(
    payload: dict[str, Any],
    migrations: Mapping[int, Migration],
    current: int,
    *,
    source: str,
    error: type[ValueError] = ValueError,
) -> dict[str, Any]:
    """The JSON object of a file brought up to format version ``current``.

    Parameters
    ----------
    payload : dict
        As read from the file; not modified.
    migrations : mapping of int to callable
        ``migrations[v]`` turns a version-``v`` object into a version-``v + 1`` one (it sets the
        new version); one for each ``v`` from 0 to ``current - 1``.
    current : int
        The version the reader understands (and the writer writes).
    source : str
        Names the file (and the entry in it) in messages.
    error : type of ValueError
        Raised for a version that cannot be read.

    Returns
    -------
    dict
        A version-``current`` object (``payload`` itself if it was one already).

    Raises
    ------
    error
        For a version that is not a whole number >= 0, or newer than ``current`` (naming
        ``source``, its version and ``current``).
    """
    version = payload.get(VERSION_KEY, 0)
    if isinstance(version, bool) or not isinstance(version, int) or version < 0:
        raise error(f"{source}: format version {version!r} is not a whole number >= 0")
    if version > current:
        raise error(
            f"{source} has format version {version}; this sdsrm reads version {current} and older "
            "(the file was written by a newer sdsrm)"
        )
    out = payload
    for step in range(version, current):
        out = migrations[step](dict(out))
        if out.get(VERSION_KEY) != step + 1:
            raise AssertionError(f"the migration from format version {step} did not set version {step + 1}")
    return out


def set_version(version: int) -> Migration:
    """A migration that only sets the version: the fields of the next version are the same."""

    def migration(payload: dict[str, Any]) -> dict[str, Any]:
        return {**payload, VERSION_KEY: version}

    return migration


class ModelFileError(ValueError):
    """A file that is not a valid sdsrm file; the message names the file and the problem."""


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes, *, exclusive: bool = False) -> None:
    """Write ``data`` to ``path`` so that the file is either the old one or all of the new one.

    Parameters
    ----------
    path : str or path-like
        The destination; its folder must exist.
    data : bytes
        The complete new content.
    exclusive : bool
        Create ``path`` with :func:`os.link`, which raises :class:`FileExistsError` instead of
        replacing an existing file (on filesystems without hard links: check, then replace).

    Raises
    ------
    OSError
        From the operating system (no space, no permission, missing folder, ...); an existing
        file at ``path`` is then unchanged and no temporary file is left.
    """
    target = Path(path)
    # The temporary file lives in the same folder: os.replace is atomic only within a filesystem.
    fd, tmp = _create_temporary(target)
    try:
        try:
            view = memoryview(data)
            while view:
                written = os.write(fd, view[:_CHUNK])
                view = view[written:]
            os.fsync(fd)
        finally:
            os.close(fd)
        if exclusive:
            try:
                os.link(tmp, target)
            except (AttributeError, NotImplementedError, PermissionError):
                if target.exists():
                    raise FileExistsError(target) from None
                os.replace(tmp, target)
        else:
            os.replace(tmp, target)
    finally:
        if os.path.lexists(tmp):
            os.unlink(tmp)
    _fsync_folder(target.parent)


def write_output(path: str | os.PathLike[str], data: str | bytes) -> Path:
    """Write a command's output file (a report, a figure, a JSON summary): its folders are
    created, and the file is replaced atomically (:func:`atomic_write_bytes`); text as UTF-8.

    Returns
    -------
    Path
        ``path``.
    """
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(out, data.encode("utf-8") if isinstance(data, str) else data)
    return out


def _create_temporary(target: Path) -> tuple[int, Path]:
    """A new empty file beside ``target``, open for writing, with the permissions ``open`` gives."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)
    while True:
        tmp = target.with_name(f".{target.name}.{secrets.token_hex(6)}.tmp")
        try:
            return os.open(tmp, flags, 0o666), tmp
        except FileExistsError:
            continue


def _fsync_folder(folder: Path) -> None:
    """Make the rename durable where the platform allows it; the new file is in place either way."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """The bytes of an uncompressed ``.npz`` archive of ``arrays`` (as :func:`numpy.savez` writes it)."""
    buf = io.BytesIO()
    np.savez(buf, **arrays)  # type: ignore[arg-type]  # numpy types **kwds as its bool option
    return buf.getvalue()


def read_npz(
    path: str | os.PathLike[str] | bytes,
    *,
    max_array_bytes: int = MAX_ARRAY_BYTES,
    max_total_bytes: int = MAX_TOTAL_BYTES,
    name: str | None = None,
) -> dict[str, np.ndarray]:
    """All arrays of an ``.npz`` archive, read without pickle and within size limits.

    Parameters
    ----------
    path : str, path-like or bytes
        The file, or its content (an upload, say).
    max_array_bytes, max_total_bytes : int
        Limits on one array and on all of them, checked on the headers before reading.
    name : str, optional
        Names the source in messages (default: the path; ``"data"`` for bytes).

    Returns
    -------
    dict of str to array
        By member name without the ``.npy`` suffix, in the archive's order.

    Raises
    ------
    ModelFileError
        The file is not a zip archive, is truncated or corrupt, holds anything but ``.npy``
        members of plain dtypes, or holds arrays larger than the limits.
    OSError
        The file does not exist or cannot be opened.
    """
    if isinstance(path, (bytes, bytearray, memoryview)):
        name = name or "data"
        opened: Any = io.BytesIO(bytes(path))
    else:
        name = name or os.fspath(path)
        opened = open(os.fspath(path), "rb")  # noqa: SIM115 - closed by the with below
    with opened as fh:
        head = fh.read(6)
        if head.startswith(b"\x93NUMPY"):
            raise ModelFileError(f"{name}: a single .npy array, not an .npz archive of a saved model")
        if not head.startswith(b"PK"):
            raise ModelFileError(f"{name}: not an .npz archive (it does not start like a zip file)")
        fh.seek(0)
        try:
            with zipfile.ZipFile(fh) as archive:
                return _read_members(name, archive, max_array_bytes, max_total_bytes)
        except ModelFileError:
            raise
        except (
            zipfile.BadZipFile,
            zipfile.LargeZipFile,
            zlib.error,
            EOFError,
            ValueError,
            KeyError,
            NotImplementedError,
        ) as exc:
            raise ModelFileError(f"{name}: truncated or corrupt .npz archive ({type(exc).__name__}: {exc})") from None


def _read_members(
    name: str, archive: zipfile.ZipFile, max_array_bytes: int, max_total_bytes: int
) -> dict[str, np.ndarray]:
    members = archive.infolist()
    if len(members) > MAX_MEMBERS:
        raise ModelFileError(f"{name}: {len(members)} members; a saved model has at most {MAX_MEMBERS}")
    total = 0
    for info in members:
        if not info.filename.endswith(".npy"):
            raise ModelFileError(f"{name}: member {info.filename!r} is not an .npy array")
        with archive.open(info) as member:
            shape, dtype = _npy_header(name, info.filename, member)
        nbytes = int(np.prod(shape, dtype=object)) * dtype.itemsize
        if nbytes > max_array_bytes:
            raise ModelFileError(
                f"{name}: array {info.filename!r} of shape {shape} would need {nbytes} bytes; "
                f"at most {max_array_bytes} are read"
            )
        total += nbytes
        if total > max_total_bytes:
            raise ModelFileError(f"{name}: the arrays would need more than {max_total_bytes} bytes together")
    out: dict[str, np.ndarray] = {}
    for info in members:
        key = info.filename[: -len(".npy")]
        if key in out:
            raise ModelFileError(f"{name}: array {key!r} appears twice")
        with archive.open(info) as member:
            out[key] = np.lib.format.read_array(member, allow_pickle=False)
    return out


def _npy_header(name: str, member: str, fh: IO[bytes]) -> tuple[tuple[int, ...], np.dtype]:
    """Shape and dtype from the header of one ``.npy`` member, refusing anything but plain arrays."""
    try:
        version = np.lib.format.read_magic(fh)
    except ValueError as exc:
        raise ModelFileError(f"{name}: member {member!r} is not an .npy array ({exc})") from None
    readers = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}
    if version not in readers:
        raise ModelFileError(f"{name}: member {member!r} has .npy format version {version}; expected 1.0 or 2.0")
    try:
        shape, _, dtype = readers[version](fh)
    except ValueError as exc:
        raise ModelFileError(f"{name}: member {member!r} has a bad .npy header ({exc})") from None
    if dtype.kind not in _PLAIN_KINDS or dtype.fields is not None or dtype.subdtype is not None:
        raise ModelFileError(
            f"{name}: member {member!r} has dtype {dtype}; a saved model holds only plain numbers and text"
        )
    return tuple(int(s) for s in shape), dtype
