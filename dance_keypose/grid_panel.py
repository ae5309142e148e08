"""The Results' beat grid (issue 19, "alternatives, not silence"): the grid the results are on and why, in
one line, and below it each other grid the last key-pose run kept (``Scene.dance_keypose.grids``,
:mod:`dance_keypose.blender.run.grids`) as a button of ``dance_keypose.use_grid``; once an alternative is
in use, the run's own choice is a button too ("Back to ..."). Drawn from what is stored: nothing is run.

The why is the grid decision's own (``beat_check.grid_why``, the dancer's support in
:mod:`dance_keypose.core.dancer_grid`'s words), shortened to fit a 300-px sidebar.
"""

from __future__ import annotations

import re
import textwrap

#: Characters of the one grid line (a 300-px sidebar, as the panels' ``WRAP_CHARS``).
LINE_CHARS = 44
#: A corrected grid (the music's tempo doubled, halved, or its beats shifted, as the dancer says), in words.
CORRECTED = {"double": "the dancer steps twice per beat", "halve": "the dancer moves half as often",
             "half_beat_off": "the dancer is on the off-beats"}
#: The dancer's support of the grid (how the decision's why starts) -> its short form.
DANCER = (("the dancer agrees", "the dancer agrees"), ("the dancer says nothing", "the music decides"),
          ("the dancer follows", "the music outweighs the dancer"))
#: How an alternative lies on the chosen grid -> the words its button adds (the same beats differ only in
#: their counts: unknown counts are said).
SUFFIX = {"off-beats": " on the Off-Beats", "halved, other beats": " on the Other Beats"}
UNKNOWN_METER = ", Meter Unknown"


def _suffix(g) -> str:
    return SUFFIX.get(g.how, "") + (UNKNOWN_METER if g.how == "same beats" and not g.meter else "")


def grid_title(tempo_bpm: float, meter: int) -> str:
    """``"118 BPM in 4"``, or ``"236 BPM"`` when the meter is unknown (0)."""
    return f"{tempo_bpm:.0f} BPM" + (f" in {meter}" if meter else "")


def grid_name(g) -> str:
    """A kept grid (``DanceKeyposeGrid``) in a sentence: ``"87 BPM on the off-beats"``."""
    return grid_title(g.tempo_bpm, g.meter) + _suffix(g).lower()


def _without_brackets(text: str) -> str:
    while True:
        shorter = re.sub(r"\s*\([^()]*\)", "", text)
        if shorter == text:
            return text.strip()
        text = shorter


def reason(check: dict) -> str:
    """Why the grid in use was chosen, in a few words (empty when the decision said nothing)."""
    if check.get("decided_by") == "you":
        return "your choice"
    if check.get("corrected"):
        return CORRECTED.get(check.get("verdict"), check.get("correction") or "")
    why = _without_brackets(check.get("grid_why") or "")
    clause = why.split(", ", 1)[1] if ", " in why else ""
    return next((short for start, short in DANCER if clause.startswith(start)), clause)


def grid_line(s, report: dict) -> str:
    """The one line: the grid the results are on and why (``"87 BPM in 4, the music decides"``)."""
    meter = report.get("meter") or 0
    title = grid_title(report.get("tempo_bpm") or s.tempo_bpm, meter)
    if s.grid_index < 0:
        return f"{title}, adjusted by hand"
    why = reason(report.get("beat_check") or {})
    return textwrap.shorten(f"{title}, {why}" if why else title, LINE_CHARS, placeholder="…")


def button_text(g, index: int) -> str:
    """``"Use 59 BPM in 3"``, ``"Use 87 BPM on the Off-Beats"``, ``"Use 87 BPM, Meter Unknown"`` (the chosen
    beats, plain counts); the run's own choice ``"Back to 87 BPM in 4"``."""
    title = grid_title(g.tempo_bpm, g.meter)
    return f"Back to {title}" if index == 0 else f"Use {title}{_suffix(g)}"


def likelihood(chosen_score: float, score: float) -> str:
    """How the run weighed a grid against its choice (scores in log10 odds), in words."""
    gap = chosen_score - score
    if gap > 0.2:
        times = 10.0 ** min(gap, 6.0)
        return f"the run found it {'over ' if gap > 6.0 else ''}{times:,.0f} times less likely"
    if gap < -0.2:
        return "the run scored it higher but chose the grid that agrees best with the others"
    return "the run found it about as likely"


def draw_grids(layout, s, report: dict) -> None:
    """The grid line and the other grids' buttons (nothing before a key-pose run kept its grids)."""
    if not len(s.grids) or not report.get("armature"):
        return
    col = layout.column(align=True)
    col.label(text=grid_line(s, report), icon="TIME")
    for index, g in enumerate(s.grids):
        if index != s.grid_index:
            op = col.operator("dance_keypose.use_grid", text=button_text(g, index),
                              icon="LOOP_BACK" if index == 0 else "NONE")
            op.index = index


__all__ = ["button_text", "draw_grids", "grid_line", "grid_name", "grid_title", "likelihood", "reason"]
