"""The ``robust`` tracker's grid decision on the music alone (:func:`.beats.track_beats` calls it): the candidate
grids around the tracker's beats (:func:`.grid_choice.music_candidates`), the choice among them
(:func:`.grid_choice.choose`), the chosen bar's confidence and a warning when the grid is not the tracker's.
Every candidate is kept for the grid decision with the dancer (:mod:`.joint_grid`)."""

from __future__ import annotations

import numpy as np

from .grid_choice import METERS, MusicEvidence, choose, meter_confidence, music_candidates
from .meter import counts_from_downbeat
from .params import BeatParams

#: Interval of each candidate level relative to the tracker's.
LEVEL_FACTOR = {"tracker": 1.0, "shifted": 1.0, "x2": 0.5, "x1/2": 2.0}


def decide_music_grid(ev: MusicEvidence, frames: np.ndarray, interval_s: float, params: BeatParams, warns: list[str],
                      more=()):
    """The grid decision of the ``robust`` tracker on its beat ``frames`` of interval ``interval_s`` (s): the
    candidates within ``params``' tempo range (the tracker's level only with a tempo hint; bars of ``params.meter``
    only when forced, counted from the first beat at confidence 0 when the music marks none), the choice, and
    a warning in ``warns`` when the grid is not the tracker's; ``more``: other trackers' ``(name, frames)``
    (:func:`.grid_choice.music_candidates`). Returns ``(times_s, beat_in_bar, meter,
    confidence, interval_s, {"alternatives", "grid_why", "candidates"})``."""
    forced = params.meter
    cands = music_candidates(ev, frames, tempo_range_bpm=(params.tempo_min_bpm, params.tempo_max_bpm),
                             levels=params.tempo_hint_bpm is None, meters=(forced,) if forced else METERS, more=more)
    choice = choose(cands)
    c, conf = choice.chosen, meter_confidence(choice, cands)
    counts, meter = c.beat_in_bar, c.meter
    if forced and meter is None:  # the music does not mark the forced bar: counted from the first beat
        counts, meter, conf = counts_from_downbeat(c.times_s.size, forced, 0), forced, 0.0
    own = c.level in LEVEL_FACTOR  # a level of this tracker's grid, or another tracker's grid (its own tempo)
    after_s = interval_s * LEVEL_FACTOR[c.level] if own else 60.0 / c.tempo_bpm
    if c.level != "tracker":
        before, after = 60.0 / interval_s, 60.0 / after_s
        note = ("shifted by half a beat" if c.level == "shifted" else f"tracked at {after:.1f} BPM" if own else
                f"the beats of the onsets in mel bands and decibels at {after:.1f} BPM (quiet notes count)")
        hint = f"; a tempo hint of {before:.0f} keeps the tracker's level" if own and c.level != "shifted" else ""
        warns.append(f"the beats at {before:.1f} BPM are not the music's best grid: {note} ({c.level}{hint}): "
                     f"{c.why}")
    # the chosen candidate first: the grid decision with the dancer starts from it (:mod:`.joint_grid`)
    fields = {"alternatives": choice.alternatives, "grid_why": choice.why,
              "candidates": (c, *(x for x in cands if x is not c))}
    return c.times_s, counts, meter, conf, after_s, fields


__all__ = ["decide_music_grid", "LEVEL_FACTOR"]
