"""Meter and downbeats from the music: beats per bar (2, 3 or 4; 6/8 is felt in 2) and which
beat opens each bar, with a confidence; and the counts renumbered from a chosen downbeat.

Method (measured on the annotated waltz and the synthetic tracks, see ``tools/eval_beats.py``):
at every tracked beat, the accent of the beat is read from the onset components, the whole
spectrum's D(t) and the low band's (drums, bass), each as its sum over a few frames around
the beat and divided by the median over the beats. A bar of ``m`` beats whose first beat is
at phase ``p`` predicts that the beats ``p, p + m, p + 2m, ...`` are accented: its score is a
Welch t statistic of the accents on those beats against the accents on the other beats, summed
over the two features. The best meter and phase win; 4 is told from 2 by the beat 3 of a
4-bar being weaker than its beat 1 (otherwise the bar is of 2). The confidence grows with
the winner's statistic and its margin over the best meter of the other family (3 against 2/4);
below :data:`MIN_CONFIDENCE` the meter is reported as unknown (``None``).

Counts: ``beat_in_bar`` is 1 on a downbeat, 2 .. meter after it, and 0 when the meter is unknown.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.stats

from .errors import InvalidInputError
from .params import METER_LIMITS

#: Meters considered (beats per bar).
METERS = (2, 3, 4)
#: Half-width (onset frames) of the window around each beat in which its accent is read.
ACCENT_HALF_FRAMES = 3
#: Fewest full bars for a meter decision (fewer: unknown).
MIN_BARS = 3
#: Confidence below which the meter is reported as unknown.
MIN_CONFIDENCE = 0.5
#: Statistic (Welch t, or -log10 p) that maps to a confidence of 1 - 1/e (scale of the confidence).
T_SCALE = 2.0
#: Accents that differ by less than this fraction of their median make no pattern (equal clicks).
MIN_CONTRAST = 0.25
#: Welch t of beat 1 over beat 3 below which a duple pattern is a bar of 2, not 4.
MIN_T_BAR_OF_4 = 2.0
#: A forced meter: evidence (-log10 p, summed over the features) of accents repeating every bar below which
#: the music does not mark the bar and the first beat is counted as one (measured: 0-0.5 on the flowing
#: dances' music, whose kick plays every beat alike; >= 4.6 on the annotated waltz and Hainsworth piece).
MIN_PHASE_EVIDENCE = 2.0
#: A grid is steady (its beats fall at a repeating place between onset frames) within this rms (frames).
STEADY_FRAMES = 0.75
#: Longest period (beats) of the place between frames considered, and how far (frames) that place may drift
#: over the whole piece (clicks at 85 BPM, 88.22 frames a beat, drift 0.68 frames over 24 beats: no period).
#: Over more places the beats of one bar position spread across the frame and the sampling averages out
#: (the Dance-with-Melody cha-cha, a steady studio grid at 60.58 frames a beat, repeats every 12 beats:
#: taking those 12 places out took its bar of 4 with them). Up to 8 places (two bars of 4) the places and the
#: bar positions are one and the same and the sampling is taken out (clicks at 160 BPM, 46.875 frames a beat,
#: showed a false bar of 4 on 8 places).
MAX_PHASE_PERIOD = 8
PHASE_TOLERANCE_FRAMES = 0.25
#: Largest ratio of accents that where a beat falls between frames makes (measured: 1.65 on clicks).
MAX_SAMPLING_SPREAD = 2.0


@dataclass(frozen=True)
class MeterResult:
    """Meter of one piece.

    Attributes
    ----------
    meter : int or None
        Beats per bar, None when unsure (confidence below :data:`MIN_CONFIDENCE` or too few bars).
    beat_in_bar : np.ndarray [shape=(n_beats,), dtype=int]
        1 on a downbeat, 2 .. meter after it; 0 for every beat when ``meter`` is None.
    confidence : float
        0..1.
    scores : dict of int -> float
        Best statistic of each meter considered (for figures and tests).
    """

    meter: int | None
    beat_in_bar: np.ndarray
    confidence: float
    scores: dict


def _accents(beat_frames: np.ndarray, features: list[np.ndarray]) -> np.ndarray:
    """(n_features, n_beats): each feature's sum within +-ACCENT_HALF_FRAMES of each beat, / its median
    (a sum, not a maximum: an onset split over two frames counts the same wherever it falls in them)."""
    out = []
    for f in features:
        n = f.size
        lo = np.clip(beat_frames - ACCENT_HALF_FRAMES, 0, n)
        hi = np.clip(beat_frames + ACCENT_HALF_FRAMES + 1, 0, n)
        csum = np.concatenate([[0.0], np.cumsum(f)])
        acc = csum[hi] - csum[lo]
        med = np.median(acc)
        out.append(acc / med if med > 0 else acc)
    return np.array(out)


def _frame_phase_period(frames: np.ndarray) -> int | None:
    """Period q (2 .. :data:`MAX_PHASE_PERIOD` beats) with which a steady grid's beats fall at the same place
    between two onset frames, or None. The accent of a sharp onset depends on where it falls between frames
    (measured: +-30 % on clicks), so a click track at 180 BPM (41.67 frames a beat, the same place every 3
    beats) shows a false bar of 3. The place must repeat to within :data:`PHASE_TOLERANCE_FRAMES` over the
    whole piece. A grid is steady when its frames stay within :data:`STEADY_FRAMES` (rms)
    of a straight line; played music drifts further and has no such period."""
    k = np.arange(frames.size)
    slope, icpt = np.polyfit(k, frames, 1)
    if np.sqrt(np.mean((frames - (icpt + slope * k)) ** 2)) > STEADY_FRAMES:
        return None
    for q in range(1, min(MAX_PHASE_PERIOD, frames.size // MIN_BARS) + 1):  # >= MIN_BARS beats at each place
        if abs(q * slope - round(q * slope)) * frames.size / q < PHASE_TOLERANCE_FRAMES:
            return q if q > 1 else None  # q = 1: every beat at the same place, nothing to tell apart
    return None


def without_frame_phase(acc: np.ndarray, frames: np.ndarray) -> np.ndarray:
    """Accents divided by the mean of the beats at the same place between frames (:func:`_frame_phase_period`):
    what is left is the music's accent (a bar of 4 on a grid whose beats alternate between two places keeps
    its beat 1 against beat 3). A feature whose means at those places differ by more than the frame sampling
    makes (:data:`MAX_SAMPLING_SPREAD`) is the music's pattern and is kept (a waltz at 180 BPM: bars of 3
    on places repeating every 3 beats)."""
    q = _frame_phase_period(frames)
    if q is None:
        return acc
    k = np.arange(frames.size) % q
    out = acc.copy()
    for i, a in enumerate(acc):
        means = np.maximum([a[k == p].mean() for p in range(q)], 1e-12)
        if means.max() < MAX_SAMPLING_SPREAD * means.min():
            out[i] = a / means[k]
    return out


def beat_accents(beat_frames, features) -> np.ndarray:
    """(n_features, n_beats): the accent of each beat in each onset feature (its sum within
    +-:data:`ACCENT_HALF_FRAMES` frames, over its median), with what the place of a steady grid's beats
    between onset frames makes taken out (:func:`_frame_phase_period`); features with no onset are dropped.

    Parameters
    ----------
    beat_frames : array_like of int [shape=(n_beats,)], increasing
    features : sequence of np.ndarray [shape=(n_frames,)], e.g. D(t) and the low band's D(t)
    """
    frames = np.asarray(beat_frames, dtype=int).ravel()
    feats = [np.asarray(f, dtype=float) for f in features if f is not None and np.any(f)]
    if frames.size == 0 or not feats:
        return np.zeros((len(feats), frames.size))
    return without_frame_phase(_accents(frames, feats), frames)


def _welch(a: np.ndarray, b: np.ndarray) -> float:
    """Welch t statistic of mean(a) - mean(b) (0 when either has fewer than 2 values)."""
    if a.size < 2 or b.size < 2:
        return 0.0
    se = np.sqrt(a.var(ddof=1) / a.size + b.var(ddof=1) / b.size)
    return float((a.mean() - b.mean()) / max(se, 1e-9))


def _periodicity(acc: np.ndarray, m: int) -> float:
    """Evidence (-log10 p of a one-way ANOVA, beats grouped by ``k % m``) that the accents repeat every
    ``m`` beats; 0 when the group means differ by less than :data:`MIN_CONTRAST` of the median."""
    k = np.arange(acc.size)
    groups = [acc[k % m == p] for p in range(m)]
    means = np.array([g.mean() for g in groups])
    if means.max() - means.min() < MIN_CONTRAST or min(g.size for g in groups) < 2:
        return 0.0
    p = scipy.stats.f_oneway(*groups).pvalue
    return float(-np.log10(max(p, 1e-300))) if np.isfinite(p) else 0.0


def _phase(acc: np.ndarray, m: int) -> tuple[int, float]:
    """The phase 0..m-1 whose beats are the most accented against the others, and its Welch t."""
    k = np.arange(acc.size)
    t = [_welch(acc[k % m == p], acc[k % m != p]) for p in range(m)]
    return int(np.argmax(t)), float(max(t))


def counts_from_downbeat(n_beats: int, meter: int, downbeat_index: int) -> np.ndarray:
    """``beat_in_bar`` of ``n_beats`` beats with beat ``downbeat_index`` a downbeat: 1 .. meter, repeating
    (beats before it count back: ..., meter - 1, meter, 1 at ``downbeat_index``)."""
    return (np.arange(n_beats) - int(downbeat_index)) % int(meter) + 1


def estimate_meter(beat_frames, *, onset: np.ndarray, low_onset: np.ndarray | None = None,
                   meter: int | None = None) -> MeterResult:
    """Beats per bar and the downbeats of a tracked beat sequence.

    Parameters
    ----------
    beat_frames : array_like of int [shape=(n_beats,)]
        Onset frames of the beats, increasing.
    onset : np.ndarray [shape=(n_frames,)]
        D(t) of the whole spectrum (eq. 3).
    low_onset : np.ndarray [shape=(n_frames,)], optional
        D(t) of the low band (drums, bass); adds a second accent feature.
    meter : int, optional
        Force the beats per bar (2 .. 12); only the downbeat phase is estimated then. When no accent repeats
        every bar (:data:`MIN_PHASE_EVIDENCE`), the first beat is counted as one, with a confidence of 0.

    Returns
    -------
    MeterResult
    """
    frames = np.asarray(beat_frames, dtype=int).ravel()
    n = frames.size
    if meter is not None:
        meter = check_meter(meter)
    features = [np.asarray(onset, dtype=float)]
    if low_onset is not None and np.any(low_onset):
        features.append(np.asarray(low_onset, dtype=float))
    candidates = (meter,) if meter is not None else METERS
    if n < MIN_BARS * max(candidates):
        if meter is None:
            return MeterResult(None, np.zeros(n, dtype=int), 0.0, {})
        return MeterResult(meter, counts_from_downbeat(n, meter, 0), 0.0, {})
    acc = without_frame_phase(_accents(frames, features), frames)
    down = acc[-1]  # the downbeat is read from the low band (kick, bass on the one) when there is one
    if meter is not None:
        if sum(_periodicity(a, meter) for a in acc) < MIN_PHASE_EVIDENCE:
            return MeterResult(meter, counts_from_downbeat(n, meter, 0), 0.0, {})  # unmarked: the first beat is one
        phase, t = _phase(down, meter)
        return MeterResult(meter, counts_from_downbeat(n, meter, phase), _conf(t), {})
    scores = {m: float(sum(_periodicity(a, m) for a in acc)) for m in METERS}
    duple = max(scores[2], scores[4])
    if scores[3] > duple:
        m, margin = 3, scores[3] - duple
    else:
        m, margin = 4, duple - scores[3]
        p, _ = _phase(down, 4)
        k = np.arange(n)
        if _welch(down[k % 4 == p], down[k % 4 == (p + 2) % 4]) < MIN_T_BAR_OF_4:
            m = 2  # beat 3 as strong as beat 1: the bar is of 2
    phase, t = _phase(down, m)
    conf = _conf(margin) * _conf(t)
    if conf < MIN_CONFIDENCE:
        return MeterResult(None, np.zeros(n, dtype=int), conf, scores)
    return MeterResult(m, counts_from_downbeat(n, m, phase), conf, scores)


def _conf(stat: float) -> float:
    return float(1.0 - np.exp(-max(stat, 0.0) / T_SCALE))


def check_meter(meter) -> int:
    """``meter`` as an int in :data:`~.params.METER_LIMITS`, or :class:`InvalidInputError` naming it."""
    lo, hi = METER_LIMITS
    if isinstance(meter, (bool, np.bool_)) or not isinstance(meter, (int, np.integer)) or not lo <= meter <= hi:
        raise InvalidInputError(f"meter={meter!r} must be a whole number of beats per bar, {lo} to {hi}")
    return int(meter)


def renumber_from_downbeat(beat_times_s, *, meter: int, downbeat_s: float) -> np.ndarray:
    """``beat_in_bar`` with the beat nearest ``downbeat_s`` a downbeat (Adjust Beats: the user marks one).

    Parameters
    ----------
    beat_times_s : array_like [shape=(n_beats,)], seconds, increasing
    meter : int, beats per bar (2 .. 12)
    downbeat_s : float, seconds: a time on (or near) the beat the user heard as "one"

    Returns
    -------
    np.ndarray [shape=(n_beats,), dtype=int], 1 .. meter
    """
    meter = check_meter(meter)
    beats = np.asarray(beat_times_s, dtype=float).ravel()
    if not np.isfinite(downbeat_s):
        raise InvalidInputError(f"downbeat_s={downbeat_s!r} must be a finite time in seconds")
    if beats.size == 0:
        return np.zeros(0, dtype=int)
    return counts_from_downbeat(beats.size, meter, int(np.argmin(np.abs(beats - float(downbeat_s)))))


def parse_downbeat(text) -> tuple[str, float]:
    """A downbeat the user marks: ``"120"`` is scene frame 120, ``"4.5s"`` is 4.5 s of music time (the
    clock of the audio file, of a beats file and of ``beats --json``). Returns ``(unit, value)``, unit
    ``"frame"`` or ``"s"``; :class:`InvalidInputError` naming the text otherwise."""
    t = str(text).strip().lower()
    unit, number = ("s", t[:-1].strip()) if t.endswith("s") else ("frame", t)
    try:
        value = float(number)
    except ValueError:
        value = float("nan")
    if not np.isfinite(value) or (unit == "s" and value < 0):
        raise InvalidInputError(f"first downbeat {text!r} must be a scene frame (120) or a time of the music "
                                "in seconds (4.5s)")
    return unit, value


def bar_numbers(beat_in_bar) -> np.ndarray:
    """Bar of each beat, 1 for the bar of the first downbeat; beats before it (a pick-up) are in bar 0.
    All 0 when the counts are unknown (``beat_in_bar`` all 0)."""
    c = np.asarray(beat_in_bar, dtype=int).ravel()
    if c.size == 0 or not np.any(c == 1):
        return np.zeros(c.size, dtype=int)
    return np.cumsum(c == 1).astype(int)
