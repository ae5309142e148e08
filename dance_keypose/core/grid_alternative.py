"""A runner-up grid of the grid decision laid on the chosen grid: the chosen grid doubled, halved, shifted
by half a beat and counted in the alternative's meter (:mod:`.beat_grid`'s operations), so the panel's
alternative buttons (issue 19) re-run the refinement on that grid without tracking the music again.

The grid decision's record names each alternative by its tempo, meter, phase (index of its first downbeat
among its first ``meter`` beats) and first beat (:func:`.joint_grid.alternatives_record`); its beats are
the chosen grid's, their midpoints, or every other one of either (the candidates are built that way,
:mod:`.grid_choice`), so they are found again from the chosen grid alone.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import beat_grid
from .beat_grid import BeatGrid
from .errors import InvalidInputError

#: How far (in octaves) an alternative's tempo may be from a power of two times the chosen tempo.
OCTAVE_SLACK = 0.2
#: A grid's beat this close to the alternative's first beat (fraction of its interval) is on it.
ON_BEAT_FRACTION = 0.25


def _nearest(grid: BeatGrid, at_s: float) -> tuple[int, float]:
    """Index of the beat nearest ``at_s`` (the grid's seconds) and its distance in beat intervals."""
    t = grid.seconds()
    i = int(np.argmin(np.abs(t - at_s)))
    interval = float(np.median(np.diff(t)))
    return i, abs(float(t[i]) - at_s) / interval


def _into(t: np.ndarray, at_s: float, step_s: float) -> float:
    """``at_s`` moved on by whole ``step_s`` to the first such time not before the grid's first beat ``t[0]``
    (less half a beat): an alternative's first beat may lie before a grid cut to the take."""
    lo = float(t[0]) - 0.5 * float(np.median(np.diff(t)))
    return at_s + math.ceil((lo - at_s) / step_s) * step_s if at_s < lo else at_s


def _counted(grid: BeatGrid, meter: int | None, downbeat_s: float | None) -> BeatGrid:
    """``grid`` counted in ``meter`` from its beat nearest ``downbeat_s`` (moved on by whole bars into the
    grid); unknown counts without a meter or a downbeat."""
    if not meter or downbeat_s is None:
        return dataclasses.replace(grid, beat_in_bar=None, meter=None, meter_confidence=0.0, bar=None)
    t = grid.seconds()
    down = _into(t, float(downbeat_s), int(meter) * float(np.median(np.diff(t))))
    counted = beat_grid.with_downbeat(grid, at=down * grid.rate, on="times", meter=int(meter))
    return dataclasses.replace(counted, meter_confidence=0.0)


def alternative_grid(chosen: BeatGrid, *, tempo_bpm: float, meter: int | None, beat_s: float,
                     downbeat_s: float | None = None) -> tuple[BeatGrid, str]:
    """The alternative grid of ``tempo_bpm`` that has a beat at ``beat_s``, from ``chosen``.

    Parameters
    ----------
    chosen : BeatGrid, the grid the run chose (any clock; at least 2 beats)
    tempo_bpm : float, the alternative's tempo
    meter : int or None, its beats per bar (None or 0: unknown, plain counts)
    beat_s : float, one of its beats on ``chosen``'s seconds (``chosen.seconds()``), best one inside ``chosen``
        (one before ``chosen``'s first beat is moved on by whole beats into it)
    downbeat_s : float, optional, one of its downbeats on the same clock (needed for the counts)

    Returns
    -------
    grid : BeatGrid, on ``chosen``'s clock, ``adjusted`` as ``chosen``'s, its tempo ``chosen``'s doubled or halved
        (``tempo_bpm`` is the decision's, from its own median interval), counts confidence 0
    how : str, what was done to ``chosen``: ``"doubled"`` (once or more), ``"halved"``, ``"halved, other
        beats"`` (halved keeping the other beats, or the midpoints), ``"off-beats"`` (shifted by half a beat)
        or ``"same beats"`` (only the counts)

    Raises
    ------
    InvalidInputError
        ``chosen`` has fewer than 2 beats, the tempo is no power of two of the chosen one's, or the grid
        would leave :data:`.params.TEMPO_LIMITS_BPM`.
    """
    base = beat_grid.tempo_of(chosen)
    if chosen.size < 2 or base is None or not math.isfinite(float(tempo_bpm)) or tempo_bpm <= 0:
        raise InvalidInputError(f"no grid at {tempo_bpm!r} BPM can be laid on {chosen.size} beat(s)")
    octaves = math.log2(float(tempo_bpm) / base)
    k = round(octaves)
    if abs(octaves - k) > OCTAVE_SLACK:
        raise InvalidInputError(f"{tempo_bpm:.1f} BPM is not twice, half or the tempo of {base:.1f} BPM")
    at_s = _into(chosen.seconds(), float(beat_s), 60.0 / float(tempo_bpm))
    grid, halvings, shifted, odd = chosen, max(-k, 0), False, False
    for _ in range(max(k, 0)):
        grid = beat_grid.double(grid)
    if _nearest(grid, at_s)[1] > ON_BEAT_FRACTION:  # its beats are the midpoints
        grid, halvings, shifted = beat_grid.double(grid), halvings + 1, True
    for _ in range(halvings):
        i, _ = _nearest(grid, at_s)
        odd = odd or bool(i % 2)
        grid = beat_grid.halve(grid, keep_odd=bool(i % 2))
    if k > 0:
        how = "doubled"
    elif k == 0:
        how = "off-beats" if shifted else "same beats"
    else:
        how = "halved, other beats" if odd else "halved"
    if grid.size < 2:
        raise InvalidInputError(f"the grid at {tempo_bpm:.1f} BPM keeps {grid.size} beat(s) in these frames")
    grid = dataclasses.replace(grid, adjusted=chosen.adjusted)  # the tempo: the chosen one's, doubled or halved
    return _counted(grid, meter, downbeat_s), how


__all__ = ["alternative_grid", "OCTAVE_SLACK", "ON_BEAT_FRACTION"]
