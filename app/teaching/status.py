"""A read-only status file of a running app: ``sdsrm-app --status FILE``.

Scripts and the browser tests watch a running app through it instead of sharing its Python
process. About four times a second the app replaces ``FILE`` (temporary file, then rename, so a
reader never sees half a file) with one JSON object::

    {"format": 1, "pid": 1234, "url": "http://127.0.0.1:8080", "wall_time": 1765853000.0,
     "clients": 1, "mode": "playing", "demos": 3, "visible_demos": 3, "skill_trained": true,
     "skill": "skill 1", "skill_saved": true, "skills": 1,
     "sim_time": 12.3, "hand_position": [0.41, -0.12, 0.33], "handle_position": [0.41, -0.12, 0.33],
     "goal_position": [0.47, 0.19, 0.15],
     "paused": false, "speed": 1.0, "cameras": [{"position": [1.0, -1.05, 0.62], "look_at": [0.38, -0.3, 0.2],
     "up": [0.0, 0.0, 1.0], "fov": 1.3, "aspect": 1.78}], "frame_rate": 44.8,
     "realtime_factor": 1.0, "notice": {"id": 7, "level": "info", "text": "Playing from first demo"}}

``clients`` counts the connected browser tabs and ``cameras`` gives each tab's view (so a script
can find where a thing is drawn on its page); the other keys are :meth:`app.teaching.session.Session.summary`.
The file is written, never read: it gives no control over the app. It is removed when the app
stops.
"""

from __future__ import annotations

import json
import os
import threading
import time
from pathlib import Path
from typing import Any, Callable

from sdsrm.fileio import atomic_write_bytes

STATUS_FORMAT = 1


class StatusFile:
    """A thread that keeps ``path`` up to date with ``snapshot()``.

    Parameters
    ----------
    path : path
        The status file; its folder must exist.
    snapshot : callable
        Returns the JSON-ready dict to publish (``format``, ``pid`` and ``wall_time`` are added).
    period : float
        Seconds between writes.
    """

    def __init__(
        self, path: str | os.PathLike[str], snapshot: Callable[[], dict[str, Any]], *, period: float = 0.25
    ) -> None:
        self.path = Path(path)
        self.snapshot = snapshot
        self.period = period
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def write_once(self) -> None:
        """Write the current snapshot now."""
        doc = {"format": STATUS_FORMAT, "pid": os.getpid(), "wall_time": time.time(), **self.snapshot()}
        atomic_write_bytes(self.path, json.dumps(doc).encode("utf-8"))

    def start(self) -> None:
        """Write once, then keep writing in a daemon thread until :meth:`stop`."""
        self.write_once()
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="sdsrm-status", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(self.period):
            try:
                self.write_once()
            except Exception as exc:  # noqa: BLE001 - a status writer must never take the app down
                print(f"sdsrm-app: could not write the status file {self.path}: {exc}", flush=True)

    def stop(self) -> None:
        """Stop writing and remove the file."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
            self._thread = None
        self.path.unlink(missing_ok=True)
