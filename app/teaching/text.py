"""User text (demo names, file names, error texts) is text: checked, repaired, escaped.

viser renders GUI markdown as HTML, so a demo named ``<iframe srcdoc="<script>...">`` would run
its script in every tab, and viser's message encoder fails on a lone surrogate (``"\\ud800"``)
and closes every client. The rules, in one place:

- a *name* is 1 to :data:`MAX_NAME_LENGTH` characters with no control character, no lone
  surrogate and no bidirectional override (:func:`name_problem`); new names that break a rule
  are refused, names read from older files are repaired (:func:`repair_name`) and the user is told;
- any text shown to the user passes :func:`printable` (no surrogates or control characters);
- any user text put into markdown passes :func:`md` (HTML and markdown syntax escaped).
"""

from __future__ import annotations

import html
import re
import unicodedata

MAX_NAME_LENGTH = 80
#: Longest text shown in one message; longer ones are cut (an error text can quote a whole file).
MAX_MESSAGE_LENGTH = 600

_BIDI_CONTROLS = frozenset("\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069")
# Markdown syntax; "<", ">", "&" and quotes are left to html.escape, which runs second so that
# its entities are not broken by backslashes.
_MD_SPECIAL = re.compile(r"([\\`*_{}\[\]()#+\-.!|~])")


def _bad_char(c: str) -> bool:
    return unicodedata.category(c) in ("Cc", "Cs") or c in _BIDI_CONTROLS


def name_problem(name: object) -> str | None:
    """Why ``name`` is not a valid name, or None if it is."""
    if not isinstance(name, str):
        return f"a name must be text, got {type(name).__name__}"
    stripped = name.strip()
    if not stripped:
        return "a name cannot be empty"
    if len(stripped) > MAX_NAME_LENGTH:
        return f"a name has at most {MAX_NAME_LENGTH} characters, got {len(stripped)}"
    for i, c in enumerate(stripped):
        if _bad_char(c):
            return f"a name cannot hold the control character U+{ord(c):04X} (at position {i})"
    return None


def repair_name(name: object, fallback: str = "demo") -> str:
    """A valid name close to ``name``: bad characters become U+FFFD, the rest is cut to length."""
    text = name if isinstance(name, str) else fallback
    text = "".join("\ufffd" if _bad_char(c) else c for c in text).strip()[:MAX_NAME_LENGTH].strip()
    return text or fallback


def printable(text: object, limit: int = MAX_MESSAGE_LENGTH) -> str:
    """``text`` as a safe message: no surrogates or control characters (newlines kept), cut to ``limit``."""
    s = str(text)
    s = "".join(c if c == "\n" or not _bad_char(c) else "\ufffd" for c in s)
    return s if len(s) <= limit else s[: limit - 1] + "…"


def md(text: object) -> str:
    """``text`` escaped for viser markdown: shown literally, never read as HTML or markdown."""
    s = printable(text).replace("\n", " ")
    return html.escape(_MD_SPECIAL.sub(r"\\\1", s), quote=True)


def html_text(text: object) -> str:
    """``text`` escaped for an HTML element of the GUI: shown literally, never read as markup."""
    return html.escape(printable(text).replace("\n", " "), quote=True)
