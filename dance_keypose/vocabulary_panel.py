"""The Results' line of the move vocabulary (issue 20): which file the last run named its moves after, how
many entries it has now, and how many of the take's segments were matched to an entry met before or added
as new figures, in one line of a 300-px sidebar. Drawn from the stored report (its ``vocabulary``).
"""

from __future__ import annotations

import os

#: Characters of the line (a 300-px sidebar, as the panels' ``WRAP_CHARS``).
LINE_CHARS = 44
#: The icon of the line.
ICON = "ASSET_MANAGER"


def shortened(name: str, room: int) -> str:
    """``name`` in at most ``room`` characters: its middle replaced by an ellipsis when too long."""
    if len(name) <= room:
        return name
    keep = max(room - 1, 2)
    return name[:(keep + 1) // 2] + "\u2026" + name[len(name) - keep // 2:]


def vocabulary_line(report: dict) -> str:
    """``"salsa.json: 7 entries, 9 matched, 3 new"`` (the file's name, its entries now, the take's segments
    matched to an entry met before and those of a figure it added); ``""`` when the run used none."""
    use = report.get("vocabulary") if report else None
    if not use:
        return ""
    n = int(use.get("entries") or 0)
    tail = (f": {n} {'entry' if n == 1 else 'entries'}, {int(use.get('segments_matched') or 0)} matched, "
            f"{int(use.get('segments_added') or 0)} new")
    return shortened(os.path.basename(use.get("file") or "") or "?", LINE_CHARS - len(tail)) + tail


def draw_vocabulary(layout, report: dict) -> None:
    """The line, when the last run used a move vocabulary."""
    line = vocabulary_line(report)
    if line:
        layout.label(text=line, icon=ICON)
