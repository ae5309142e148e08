"""Tempo octave of the robust tracker informed by the accents of the beats (after eq. 4's choice).

The tempo prior of eq. (4) (:func:`.beat_steps._interval_robust`, log-normal around 120 BPM)
decides between two octaves whenever R_DD is as high at one lag as at twice it, which is the case
for any steady pulse. The beats themselves then say which octave the music marks:

* :func:`halve`: beats that alternate strong-weak (each beat and its "and") and form no clear bar,
  while the grid at half the tempo forms bars: the slower grid is kept (the Dance-with-Melody waltz
  tracked at 174 BPM is in 3 at 88).
* :func:`double`: beats whose midpoints are as strong as the beats, with no strong-weak
  alternation in the grid of beats and midpoints (:func:`.meter.offbeat_ratio`,
  :func:`.meter.offbeat_alternation`): nothing in the
  music tells a beat from its "and", so the slower level was the prior's choice alone, and a
  metrical level the music does not accent is not a beat level. The grid at twice the tempo is
  kept (a 180 BPM click track tracked at 90, a salsa whose kick plays every beat at 176 tracked at
  88). The two rules exclude each other (alternation at least, or below, :data:`MIN_ALTERNATION`).

Both are skipped with a tempo hint (the user chose the octave); :func:`halve` also with a forced meter.
"""

from __future__ import annotations

import numpy as np

from .beat_steps import TEMPO_SMOOTH_FRAMES, _interval_robust, _smooth
from .meter import duple_evidence, estimate_meter, offbeat_alternation, offbeat_ratio

#: Halve: a grid at half the tempo replaces one without a clear bar when its meter has this confidence.
MIN_CONFIDENCE = 0.8
#: Evidence (-log10 p) of a strong-weak alternation: halve at or above it, double below it (equal clicks: 0).
MIN_ALTERNATION = 2.0
#: Double: the midpoints' mean accent must be at least this fraction of the beats' (they carry onsets too).
MIN_OFFBEAT_RATIO = 0.75


def _retrack(grid, d: np.ndarray, lag_lo: int, lag_hi: int, fps: float, near_bpm: float):
    """The grid of eq. (4)'s interval chosen near ``near_bpm`` (the prior re-centred there)."""
    smooth = _smooth(d / d.mean(), TEMPO_SMOOTH_FRAMES)
    return grid(_interval_robust(smooth, lag_lo, lag_hi, fps, near_bpm))


def halve(grid, frames, interval: float, lag_lo: int, lag_hi: int, fps: float, d: np.ndarray, low):
    """The grid at half the tempo when the beats alternate strong-weak and form no clear bar while
    the slower grid forms bars with a confidence of at least :data:`MIN_CONFIDENCE`.

    Parameters
    ----------
    grid : callable(interval frames) -> tuple, the tracker's grid for an interval
        (``(interval, half, start, frames, n_back, coasted)``).
    frames : array_like of int, the beats tracked at ``interval`` (onset frames)
    interval : float, their interval (frames)
    lag_lo, lag_hi : int, the interval range (frames) of the tempo range
    fps : float, onset frames per second
    d, low : np.ndarray [shape=(n_frames,)], D(t) of the whole spectrum and of the low band (or None)

    Returns
    -------
    ``(grid(...), note)`` or None
    """
    if 2 * interval > lag_hi:  # the cheap test first
        return None
    if (estimate_meter(frames, onset=d, low_onset=low).meter is not None
            or duple_evidence(frames, onset=d) < MIN_ALTERNATION):
        return None
    alt = _retrack(grid, d, lag_lo, lag_hi, fps, 30.0 * fps / interval)
    m = estimate_meter(alt[3], onset=d, low_onset=low)
    if m.meter is None or m.confidence < MIN_CONFIDENCE:
        return None
    before, after = 60.0 * fps / interval, 60.0 * fps / alt[0]
    return alt, (f"the beats at {before:.1f} BPM alternate strong-weak and form no clear bar; at {after:.1f} BPM "
                 f"they form bars of {m.meter}: tracked at {after:.1f} BPM (a tempo hint of {before:.0f} keeps "
                 "the faster grid)")


def double(grid, frames, interval: float, lag_lo: int, lag_hi: int, fps: float, d: np.ndarray, low):
    """The grid at twice the tempo when the beats' midpoints are as strong as the beats (ratio at least
    :data:`MIN_OFFBEAT_RATIO`) and the grid of beats and midpoints does not alternate strong-weak
    (below :data:`MIN_ALTERNATION`), and twice the tempo is inside the tempo range.

    Parameters and return as :func:`halve`.
    """
    if interval / 2.0 < lag_lo:
        return None
    if (offbeat_ratio(frames, onset=d) < MIN_OFFBEAT_RATIO  # the cheap test first
            or offbeat_alternation(frames, onset=d, low_onset=low) >= MIN_ALTERNATION):
        return None
    alt = _retrack(grid, d, lag_lo, lag_hi, fps, 120.0 * fps / interval)
    if not 1.6 < interval / alt[0] < 2.4:  # eq. (4) found no peak near twice the tempo
        return None
    before, after = 60.0 * fps / interval, 60.0 * fps / alt[0]
    return alt, (f"the beats at {before:.1f} BPM have onsets as strong as themselves halfway between them and "
                 f"no strong-weak alternation: tracked at {after:.1f} BPM (a tempo hint of {before:.0f} keeps "
                 "the slower grid)")
