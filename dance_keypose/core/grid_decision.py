"""The grid stage of :func:`.analyse.analyse`: which beat grid the key poses and moves are placed on.

:func:`decide_grid` is ONE call from the music's beats (on the take's clock) and the dancer's joint
tracks to the grid the run uses, the record of how it was decided (the report's ``beat_check``) and
its warnings. Today it is the dancer's check of the music's grid (:func:`.beat_check.check_beats`):
when the dancer's own tempo or phase says the grid is at twice or half the dance's tempo
or half a beat off, the grid the dancer follows replaces it (:func:`.beat_grid.regrid`: the music's
times, the tracker's strength there and the counts found again from the music's onsets, or renumbered
from the old first downbeat when a meter is forced). Its evidence of the dancer's beat is the
stillness of a dancer who stops (the stop modes) or the steps of one who never does (``moves``).
Beats the user adjusted by hand are not checked (their grid is the user's word).

With the robust tracker's candidate grids the music and the dancer choose together (:mod:`.joint_grid`);
the check above decides for beats that come without them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .beat_grid import BeatGrid, regrid
from .errors import InvalidInputError
from .joint_grid import CORRECTIONS, joint_choice
from .params import mode_traits

#: How the grid is decided: the dancer checks the music's grid (``motion``), or the music's grid is kept.
GRID_CHECKS = ("motion", "none")


@dataclass(frozen=True)
class GridDecision:
    """The grid a run uses and how it was decided.

    Attributes
    ----------
    grid : BeatGrid, on the caller's clock (the take's seconds)
    record : mapping, what the check said and corrected (the report's ``beat_check``): ``method``, and with
        ``motion`` ``verdict``, ``ratio``, ``motion_tempo_bpm``, ``phase_offset_beats``, ``confidence`` (0..1: of the
        grid in use against the best other grid, on the music and the dancer together; ``verdict`` is the dancer's),
        ``corrected``, ``why``, ``tempo_before_bpm``, ``n_beats_before`` (corrected: ``correction``,
        ``tempo_after_bpm``, ``n_beats_after``, ``meter_after``)
    warnings : tuple of str
    """

    grid: BeatGrid
    record: Mapping
    warnings: tuple[str, ...] = ()


def evidence_for(mode: str) -> str:
    """The dancer's evidence of the beat in ``mode``: ``"stillness"`` for the stop modes (a key pose is a
    stop on the beat), ``"steps"`` for ``moves`` (flowing dances that never stop)."""
    return "stillness" if mode_traits(mode).uses_stops else "steps"


def _finite(value) -> float | None:
    return None if value is None or not math.isfinite(float(value)) else float(value)


def _what(c) -> str:
    """What the correction did, in words."""
    return (CORRECTIONS[c.verdict][2] if c.verdict in CORRECTIONS else c.verdict) + \
        (f", offset {c.phase_offset_beats:g} beat" if c.verdict != "half_beat_off" and c.phase_offset_beats else "")


def decide_grid(beats: BeatGrid, positions, *, fps: float, mode: str, check: str = "motion",
                meter: int | None = None, onset=None, onset_fps: float = 0.0, candidates=()) -> GridDecision:
    """The grid the key poses (or moves) are placed on, from the music's ``beats`` and the dancer.

    Parameters
    ----------
    beats : BeatGrid, sorted and unique, ``times`` in seconds on the take's clock (0 = motion frame 0)
    positions : mapping role -> np.ndarray [shape=(n_frames, 3)], metres, z up
    fps : float, frames per second of ``positions``
    mode : str, the detector's mode (its evidence, :func:`evidence_for`)
    check : one of :data:`GRID_CHECKS`
    meter : int, optional, the user's forced meter (kept on a corrected grid)
    onset : np.ndarray, optional, the tracker's D(t) (music clock) and ``onset_fps`` its frame rate: the
        corrected grid's strength and counts are read there
    candidates : sequence of :class:`.grid_choice.GridCandidate`, optional, the music's candidate grids
        (``BeatResult.candidates``, its choice first): given, the music and the dancer choose among them together
        (:func:`.joint_grid.joint_choice`); else (beats from a file or markers, the paper's tracker, a tempo
        hint) the dancer's check of the music's grid decides

    Returns
    -------
    GridDecision
    """
    from .beat_check import check_beats

    if check not in GRID_CHECKS:
        raise InvalidInputError(f"beat check must be one of {GRID_CHECKS}, got {check!r}")
    if check == "none":
        return GridDecision(beats, {"method": "none"})
    if beats.adjusted:
        return GridDecision(beats, {"method": "motion", "verdict": "skipped", "corrected": False,
                                    "why": f"the beats were adjusted by hand ({beats.adjusted})"})
    evidence = evidence_for(mode)
    joint = joint_choice(beats, candidates, positions, fps=fps, evidence=evidence, onset=onset,
                         onset_fps=onset_fps) if len(candidates) else None
    if joint is not None:
        return GridDecision(*joint)
    c = check_beats(beats.seconds(), positions, fps=fps, motion_start_s=0.0, corrected=True, evidence=evidence)
    record = {"method": "motion", "evidence": evidence, "verdict": c.verdict,
              "ratio": None if c.ratio is None else str(c.ratio), "motion_tempo_bpm": _finite(c.motion_tempo_bpm),
              "phase_offset_beats": float(c.phase_offset_beats), "confidence": float(c.confidence),
              "corrected": False, "why": c.warning, "tempo_before_bpm": _finite(beats.tempo_bpm),
              "n_beats_before": beats.size}
    warnings = (c.warning,) if c.warning else ()
    if not c.corrects or c.corrected_beats_s is None or c.corrected_beats_s.size < 2:
        return GridDecision(beats, record, warnings)
    fixed = regrid(beats, np.asarray(c.corrected_beats_s, dtype=float) * beats.rate, tempo_bpm=c.motion_tempo_bpm,
                   onset=onset, onset_fps=onset_fps, meter=meter)
    record.update(corrected=True, correction=_what(c), tempo_after_bpm=_finite(fixed.tempo_bpm),
                  n_beats_after=fixed.size, meter_after=fixed.meter)
    warnings += (f"beat check: corrected the beat grid ({_what(c)}); --beat-check none keeps the music's grid",)
    return GridDecision(fixed, record, warnings)


__all__ = ["GRID_CHECKS", "GridDecision", "decide_grid", "evidence_for"]
