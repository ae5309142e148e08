"""The ``robust`` tracker's beat paths on an onset component (:func:`.beats.track_beats`): the dynamic programme at
one interval (:mod:`.beat_dp`), or, for music whose tempo changes, in sections each at its own interval
(:mod:`.tempo_sections`); the same for the mel-dB onsets' own beats (:mod:`.mel`)."""

from __future__ import annotations

import numpy as np
import scipy.ndimage

from .beat_dp import dp_path, settle_interval
from .beat_steps import ONSET_FLOOR_FRACTION, TEMPO_SMOOTH_FRAMES, active_range, gaussian_smooth, interval_robust
from .params import BeatParams
from .tempo_sections import WINDOW_S, join_sections, tempo_sections


def robust_path(dt: np.ndarray, smooth: np.ndarray, interval: float, sections, lag_lo: int, lag_hi: int, fps: float,
                params: BeatParams):
    """``(interval, half, start, frames, n_back, coasted, seams)`` of the beats on ``dt`` (``smooth``: the onsets the
    interval was measured on): at ``interval`` when ``sections`` is one range, else section by section (``seams``:
    the frames where the tempo changes, empty for one tempo)."""
    if len(sections) > 1:
        return _sections(dt, smooth, sections, lag_lo, lag_hi, fps, params)
    return (*_one_tempo(dt, interval, params), [])


def tempo_change_warning(frames, seams, n: int, fps: float) -> str:
    """The warning that names where the tempo changes and the tempo of each part."""
    edges = [0, *seams, n]
    inside = [np.asarray([f for f in frames if a <= f < b]) for a, b in zip(edges[:-1], edges[1:])]
    bpm = [f"{60.0 * fps * (f.size - 1) / float(f[-1] - f[0]):.0f}" for f in inside if f.size > 1]
    return (f"the tempo changes at {', '.join(f'{s / fps:.1f} s' for s in seams)} ({' -> '.join(bpm)} BPM): "
            "each part tracked at its own tempo")


def _one_tempo(dt: np.ndarray, interval: float, params: BeatParams):
    """``(interval, half, start, frames, n_back, coasted)`` of the dynamic programme on ``dt``
    (:func:`.beat_dp.dp_path`) at the interval settled on the period of its beats (:func:`.beat_dp.settle_interval`)."""
    interval, core = settle_interval(dt, interval)
    half = max(int(round(params.search_fraction * interval)), 1)
    dlevel = _level(dt)
    first, last = active_range(dt, dlevel)
    return (interval, half) + dp_path(dt, interval, half, ONSET_FLOOR_FRACTION * dlevel, first, last, core=core)


def _level(dt: np.ndarray) -> float:
    """The onsets' level: their 99th percentile (the floor of a coasted beat is a fraction of it)."""
    return float(np.percentile(dt[dt > 0], 99)) if np.any(dt > 0) else float(dt.max())


def _sections(dt: np.ndarray, smooth: np.ndarray, sections, lag_lo: int, lag_hi: int, fps: float,
              params: BeatParams):
    """``(interval, half, start, frames, n_back, coasted, seams)``: :func:`_one_tempo` run on each section of one
    tempo (:func:`.tempo_sections.tempo_sections`) at its own interval, over the section widened by one window a side,
    the beats joined where the tempo changes (the seams, :func:`.tempo_sections.join_sections`); ``interval`` is the
    beats' median interval."""
    margin = int(round(WINDOW_S * fps))
    tracks = []
    for a, b in sections:
        a, b = max(a - margin, 0), min(b + margin, dt.size)
        iv = interval_robust(smooth[a:b], lag_lo, min(lag_hi, (b - a - 3) // 2), fps, params.tempo_hint_bpm)
        tracks.append(np.asarray(_one_tempo(dt[a:b], iv, params)[3], int) + a)
    joined, seams = join_sections(tracks, sections, dt, margin)
    frames = joined.tolist()
    interval = float(np.median(np.diff(frames))) if len(frames) > 1 else float(lag_lo)
    half = max(int(round(params.search_fraction * interval)), 1)
    # coasted: the beats kept with no onset near them (as :func:`.beat_dp.dp_path` counts; not those in the margins)
    peak = scipy.ndimage.maximum_filter1d(dt, 2 * half + 1, mode="constant")
    coasted = int(np.count_nonzero(peak[joined] < ONSET_FLOOR_FRACTION * _level(dt))) if joined.size else 0
    return interval, half, frames[0] if frames else 0, frames, 0, coasted, seams


def mel_beats(mel_onset, lag_lo: int, lag_hi: int, fps: float, params: BeatParams) -> tuple:
    """``(("mel", beat frames),)``: the beats the mel-dB onsets give on their own (their tempo and programme,
    no low band); ``()`` without such onsets."""
    if mel_onset is None or not mel_onset.mean() > 0:
        return ()
    dm = mel_onset / mel_onset.mean()
    smooth = gaussian_smooth(dm, TEMPO_SMOOTH_FRAMES)
    interval = interval_robust(smooth, lag_lo, lag_hi, fps, params.tempo_hint_bpm)
    sections = tempo_sections(smooth, interval, lag_lo, lag_hi, fps, params.tempo_hint_bpm)
    return (("mel", np.asarray(robust_path(dm, smooth, interval, sections, lag_lo, lag_hi, fps, params)[3], int)),)


__all__ = ["mel_beats", "robust_path", "tempo_change_warning"]
