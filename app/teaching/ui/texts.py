"""What the panel says: the status box, the keyboard shortcuts and the stiffness legend."""

from __future__ import annotations

from app.teaching.text import html_text

#: Keyboard shortcuts: (key, command, what it does). Keys do nothing while a text field has focus.
SHORTCUTS = (
    ("space", "Play / pause", "Play the skill, pause it, or resume it"),
    ("R", "Record / stop recording", "Start a recording, or end and save it"),
    ("P", "Push", "Push the hand with the force and direction of the Push folder"),
    ("G", "Drag goal / hand", "Switch the handle you drag between the goal and the hand"),
    ("V", "Reset view", "The initial view, with the robot beside the panel"),
)

STIFFNESS_LEGEND = (
    "**Orange ellipsoids**: the stiffness the skill will command along the predicted path (light blue "
    "line). **Pink ellipsoid**: the stiffness commanded at the hand now. Each axis is the stiffness "
    "in that direction: a semi-axis of {radius_cm:.0f} cm is the goal stiffness ({k_goal:.0f} N/m now), a round "
    "ball is equally stiff in every direction, a flat disc is soft along its thin axis.  \n"
    "{numbers}"
)


def shortcuts_markdown() -> str:
    """The keyboard shortcuts as a markdown table."""
    rows = ["| key | does |", "|---|---|"] + [f"| {key} | {text} |" for key, _, text in SHORTCUTS]
    return "\n".join(rows) + "\n\nAll commands also in the command palette (Ctrl+K)."


def status_box(status: str, mode: str, extra: str) -> str:
    """The status box: the last message (two lines at most) and the mode line, in a fixed height."""
    line = "white-space:nowrap;overflow:hidden;text-overflow:ellipsis"
    return (
        '<div style="height:4.4em;overflow:hidden;font-size:0.85em;line-height:1.45em">'
        '<div style="height:2.9em;overflow:hidden;display:-webkit-box;-webkit-line-clamp:2;'
        f'-webkit-box-orient:vertical"><b>Status:</b> {html_text(status)}</div>'
        f'<div style="{line}">Mode: <b>{html_text(mode)}</b>{html_text(extra)}</div></div>'
    )
