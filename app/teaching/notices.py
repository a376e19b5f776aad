"""Messages for the user, and the revision counter that tells the GUI to redraw its lists.

Every action of :class:`app.teaching.session.Session` returns a :class:`Notice`; the :class:`MessageLog`
keeps the recent ones, the status line (the last message) and :attr:`MessageLog.revision`, which
grows whenever something the GUI lists (demos, skills, the goal) changes. The log takes no lock
of its own: its owner calls it with the session's lock held.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field
from typing import Literal

from app.teaching.text import printable

Level = Literal["info", "success", "warning", "error"]

#: How many messages the log keeps.
LOG_LENGTH = 200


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


class MessageLog:
    """The recent notices, the status line and the revision of what the GUI lists."""

    def __init__(self) -> None:
        self.notices: deque[Notice] = deque(maxlen=LOG_LENGTH)
        self.status = "Ready"
        self.revision = 0
        self._last_id = 0

    def notify(self, level: Level, text: str) -> Notice:
        """Keep a message (made printable: see :mod:`app.teaching.text`), make it the status line and return it."""
        self._last_id += 1
        notice = Notice(level, printable(text), self._last_id)
        self.notices.append(notice)
        self.status = notice.text
        self.revision += 1
        return notice

    def changed(self) -> None:
        """Something the GUI lists has changed."""
        self.revision += 1
