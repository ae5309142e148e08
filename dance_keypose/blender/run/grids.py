"""The grids a key-pose run weighed, kept on ``Scene.dance_keypose.grids`` (issue 19, "alternatives, not
silence"): the grid it chose and its best runner-ups, each with its beats, so the Results offer each
alternative as a button (``dance_keypose.use_grid``) that refines again on it without tracking the music.

An alternative's beats are the chosen grid's laid anew (:func:`dance_keypose.core.grid_alternative.
alternative_grid`: doubled, halved, shifted by half a beat, counted in its meter), anchored on the music's
own candidate grid where this run tracked it (``BeatResult.candidates``), else on the report's first beat.

Which grids a run leaves (:func:`grids_after`): a run that chose among the music's candidates, its choice
(row 0, in use) and up to :data:`MAX_SHOWN` alternatives; a run handed its beats (Use, Adjust Beats, reused
beats) the grids kept from before, with the one Use named in use, none (-1) after a hand correction, else
as before; any other run none. Nothing here writes but :func:`store_grids`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ...core.errors import InvalidInputError
from ...run_result import Beats, TakeClock
from .state import settings

#: Most alternatives kept for the Results' buttons (the best of each other grid first, then by score).
MAX_SHOWN = 4


@dataclass(frozen=True)
class GridRow:
    """One grid as kept (``DanceKeyposeGrid``): tempo (BPM), meter (0 = unknown), how it lies on the chosen
    grid, the decision's why and total score, and its beats (the :class:`Beats` JSON)."""

    tempo_bpm: float
    meter: int
    how: str
    why: str
    score: float
    beats_json: str


def read_grids(scene) -> tuple[tuple[GridRow, ...], int]:
    """The grids kept on ``scene`` and the index of the one in use."""
    s = settings(scene)
    rows = tuple(GridRow(float(g.tempo_bpm), int(g.meter), g.how, g.why, float(g.score), g.beats_json)
                 for g in s.grids)
    return rows, int(s.grid_index)


def store_grids(scene, rows, active: int) -> None:
    """Keep ``rows`` on ``scene`` (replacing what was there), ``active`` the one in use."""
    s = settings(scene)
    s.grids.clear()
    for row in rows:
        item = s.grids.add()
        for name, value in dataclasses.asdict(row).items():
            setattr(item, name, value)
    s.grid_index = active if rows else 0


def _picked(alts: list[dict]) -> list[int]:
    """Indices of the alternatives shown: the best of each other grid (level and first beat), then the next
    best, at most :data:`MAX_SHOWN`, best first."""
    firsts: dict = {}
    for i, a in enumerate(alts):
        firsts.setdefault((a.get("level"), a.get("first_beat_s"), round(float(a["tempo_bpm"]))), i)
    picked = list(firsts.values())[:MAX_SHOWN]
    picked += [i for i in range(len(alts)) if i not in picked][:MAX_SHOWN - len(picked)]
    return sorted(picked)


def _anchor(alt: dict, beats: Beats, clock: TakeClock, tracked) -> tuple[float, float | None]:
    """A beat and a downbeat of ``alt`` in seconds of ``beats.grid(fps)`` (frames / fps): from the music's
    candidate grid of the same level, meter and phase where this run tracked it, else from its first beat."""
    fps, meter = clock.fps, alt.get("meter")
    cands = getattr(tracked, "candidates", ()) or ()
    match = [c for c in cands if c.level == alt.get("level") and c.meter == meter and c.phase == alt.get("phase")
             and round(float(c.tempo_bpm), 2) == alt["tempo_bpm"]]
    audio = None if beats.audio_s is None else np.asarray(beats.audio_s, dtype=float)
    if match and audio is not None and audio.size > 1 and np.all(np.isfinite(audio)):
        c = match[0]
        t = np.asarray(c.times_s, dtype=float)
        inside = (t >= audio[0]) & (t <= audio[-1])
        if inside.any():
            frames = np.interp(t, audio, np.asarray(beats.frames, dtype=float))  # music s -> scene frames
            downs = np.flatnonzero(inside & (np.asarray(c.beat_in_bar) == 1)) if c.beat_in_bar is not None else []
            down = float(frames[downs[0]]) / fps if len(downs) else None
            return float(frames[np.flatnonzero(inside)[0]]) / fps, down
    first = float(clock.frames(alt["first_beat_s"])) / fps
    return first, first + int(alt.get("phase") or 0) * 60.0 / float(alt["tempo_bpm"]) if meter else None


def _alternative_check(alt: dict, check: dict) -> dict:
    """The ``beat_check`` of a run on an alternative: chosen by the user among the run's grids."""
    return {"method": check.get("method", "motion"), "evidence": check.get("evidence"), "decided_by": "you",
            "verdict": "chosen", "corrected": False, "why": "", "grid_why": alt.get("why", ""),
            "alternative": {k: alt.get(k) for k in ("tempo_bpm", "meter", "phase", "level", "score")},
            "run_choice": check.get("grid_why", "")}


def grid_rows(beats: Beats, clock: TakeClock, tracked=None) -> tuple[GridRow, ...]:
    """The chosen grid ``beats`` (its ``check`` holds the decision's alternatives) and its alternatives as
    rows; an alternative that cannot be laid on these beats (outside the tempo limits) is left out."""
    from ...core.grid_alternative import alternative_grid

    check = dict(beats.check or {})
    alts = list(check.get("alternatives") or ())
    chosen_score = float(check.get("music_score") or 0.0) + float(check.get("dancer_score") or 0.0)
    rows = [GridRow(float(beats.tempo_bpm or 0.0), int(beats.meter or 0), "chosen",
                    check.get("grid_why") or check.get("why") or "", chosen_score, beats.to_json())]
    grid = beats.grid(clock.fps)
    for i in _picked(alts):
        alt = alts[i]
        beat_s, down_s = _anchor(alt, beats, clock, tracked)
        try:
            laid, how = alternative_grid(grid, tempo_bpm=float(alt["tempo_bpm"]), meter=alt.get("meter"),
                                         beat_s=beat_s, downbeat_s=down_s)
        except InvalidInputError:
            continue
        alt_beats = dataclasses.replace(beats.with_grid(laid), result=None, audio=None, warnings=(),
                                        check=_alternative_check(alt, check))
        rows.append(GridRow(float(laid.tempo_bpm), int(laid.meter or 0), how, alt.get("why", ""),
                            float(alt.get("score") or 0.0), alt_beats.to_json()))
    return tuple(rows)


def grids_after(*, check, beats: Beats | None, clock: TakeClock, tracked, handed_in: bool, kept, kept_active: int,
                used: int | None = None) -> tuple[tuple[GridRow, ...], int]:
    """The grids a run leaves and the one in use (module docstring); ``check`` is the analysis's record of the
    grid decision (None when the grid was handed in), ``kept``/``kept_active`` those from before the run,
    ``used`` the grid Use asked for."""
    if check and "alternatives" in check and beats is not None and beats.frames.size > 1:
        return grid_rows(beats, clock, tracked), 0
    if handed_in and kept:
        if used is not None:
            return tuple(kept), int(used)
        return tuple(kept), -1 if check and check.get("verdict") == "skipped" else int(kept_active)
    return (), 0


def grid_beats(scene, index: int) -> Beats:
    """The beats of grid ``index`` kept on ``scene`` (0 = the one the run chose).

    Raises
    ------
    InvalidInputError
        No such grid (nothing is changed).
    """
    rows, _ = read_grids(scene)
    if not rows:
        raise InvalidInputError("no grids to choose from: run Detect Key Poses on the music first")
    if not 0 <= int(index) < len(rows):
        others = f"1-{len(rows) - 1} its alternatives" if len(rows) > 1 else "no alternative"
        raise InvalidInputError(f"no grid {index}: the last run kept {len(rows)} (0 = the grid it chose, {others}); "
                                "nothing was changed")
    return Beats.from_json(rows[int(index)].beats_json)


__all__ = ["MAX_SHOWN", "GridRow", "grid_beats", "grid_rows", "grids_after", "read_grids", "store_grids"]
