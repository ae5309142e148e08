"""The dancer checks the beat grid: the motion's own tempo and phase against the music's beats.

From the motion alone, a "stillness" signal says where the dancer lands: the whole-body speed
(hands in the body frame, both feet -- a foot contact is a foot speed near zero -- and the centre
of mass, whose speed holds its vertical bounce), each part's speed divided by its median and
averaged, z-scored and negated (:func:`stillness`). Dancers land, stop or bounce on the beat. A flowing dance never stops: its beats are steps and
changes of direction, so ``evidence="steps"`` (mode ``moves``) reads them from the acceleration
instead (:func:`steps`: each part's acceleration magnitude divided by its median and averaged,
z-scored; high = a step). The stillness of a stopping dancer peaks once a beat where the steps
signal peaks twice (braking into the hold, leaving it), so each kind of dance keeps its own.

1. **Tempo.** The autocorrelation of the stillness is read at the motion periods the audio grid
   allows: ``P / r`` for ratios ``r`` (motion tempo / audio tempo) in :data:`RATIOS` (2, 3/2, 1,
   2/3, 1/2), P the audio beat interval. A motion periodic at p is also periodic at 2p, so the
   ratio kept is the fastest whose correlation reaches :data:`PERIOD_KEEP` of the best.
2. **Phase.** The grid at that ratio is laid along the audio beats (fractional beat indices
   ``i0 + k / r``, interpolated between the beats, so tempo drift is followed) for each offset
   ``i0`` in half-beat steps below ``1 / r``; the offset whose grid points fall on the most
   stillness (mean, maximum within +-10 % of the motion period of each point) wins; its margin
   over the grid half a motion period away (the antiphase) makes the confidence.
3. **Verdict.** Ratio 1 and offset 0: the grid agrees. Otherwise a warning names the fix
   (double / halve the tempo, shift by half a beat, ...) and ``corrected_beats_s`` is the grid
   the dancer follows. When the motion has no clear period (correlation below
   :data:`MIN_PERIODICITY`) the check says nothing (``ratio`` None); with a confidence below
   :data:`MIN_CONFIDENCE` it reports its guess as ``"unsure"`` and corrects nothing.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np
import scipy.ndimage

from .body import body_frame, centre_of_mass, part_speeds, to_local, validate_positions
from .errors import InvalidInputError
from .params import PARTS

#: Ratios (motion tempo / audio tempo) tested, fastest motion first.
RATIOS = (Fraction(2), Fraction(3, 2), Fraction(1), Fraction(2, 3), Fraction(1, 2))
#: A slower period is kept only when its correlation beats the faster one's by this factor.
PERIOD_KEEP = 0.8
#: Normalised autocorrelation below which the motion has no period to speak of.
MIN_PERIODICITY = 0.15
#: Smoothing of the speeds (s) before the check.
SIGMA_S = 0.05
#: Half-width of the window around each grid point, as a fraction of the motion period.
PHASE_WINDOW = 0.1
#: Confidence below which the check corrects nothing (verdict "unsure", no warning).
MIN_CONFIDENCE = 0.3
#: Fewest audio beats for a check.
MIN_BEATS = 8
#: Smoothing (s) of the positions before the accelerations of :func:`steps` (measured on the flowing
#: styles of core/synth/flow.py: 0.05 s leaves depth-camera-like noise in, 0.08-0.15 s confirm every style).
STEPS_SIGMA_S = 0.1
#: The motion evidence of :func:`check_beats`: whole-body stillness (stops) or steps (flowing dances).
EVIDENCE = ("stillness", "steps")


@dataclass(frozen=True)
class BeatCheck:
    """What the dancer says about an audio beat grid.

    Attributes
    ----------
    motion_tempo_bpm : float or None
        The dancer's tempo (BPM), None when the motion has no clear period.
    ratio : fractions.Fraction or None
        Motion tempo / audio tempo (1 when they agree; 2: the grid is at half the dance's tempo).
    phase_offset_beats : float
        Offset of the dancer's grid from the audio grid, in audio beats (0.5: half a beat off).
    confidence : float
        0..1: the periodicity of the motion times the margin of the chosen phase.
    verdict : str
        ``"agree"``, ``"double"``, ``"halve"``, ``"three_halves"``, ``"two_thirds"``,
        ``"half_beat_off"`` or ``"unsure"``.
    warning : str
        Empty when the grid agrees or the check is unsure (unless it could not run: then why);
        else what is wrong and the likely fix.
    corrected_beats_s : np.ndarray or None
        The grid the dancer follows (s), when asked for and the verdict is a correction.
    """

    motion_tempo_bpm: float | None
    ratio: Fraction | None
    phase_offset_beats: float
    confidence: float
    verdict: str
    warning: str = ""
    corrected_beats_s: np.ndarray | None = field(default=None, repr=False)

    @property
    def corrects(self) -> bool:
        """True when the grid should be corrected (a verdict other than agree/unsure)."""
        return self.verdict not in ("agree", "unsure")


def stillness(positions, *, fps: float) -> tuple[np.ndarray, float]:
    """Stillness of the whole body on the analysis grid: ``(signal (n,), rate Hz)``, z-scored, high = still.

    Parameters
    ----------
    positions : mapping role -> np.ndarray [shape=(n_frames, 3)], metres, z up
    fps : float, frames per second (keyword-only)
    """
    arrays, _ = validate_positions(positions, fps=fps)
    speeds, grid_s, _ = part_speeds(arrays, fps=float(fps), sigma_s=SIGMA_S)
    norm = [v / max(float(np.median(v)), 1e-6) for v in (speeds[p] for p in PARTS)]
    s = np.mean(norm, axis=0)
    s = (s - s.mean()) / max(float(s.std()), 1e-9)
    return -s, 1.0 / float(grid_s[1] - grid_s[0])


def steps(positions, *, fps: float) -> tuple[np.ndarray, float]:
    """Steps of a flowing dance on the frames: ``(signal (n,), rate Hz)``, z-scored, high = a step.

    Each part's acceleration magnitude (hands in the body frame, feet and the centre of mass in the
    world; positions Gaussian-smoothed by :data:`STEPS_SIGMA_S`), divided by its median and averaged:
    the body changes direction on the beat (a step, a turn, the next pose of a move).

    Parameters
    ----------
    positions : mapping role -> np.ndarray [shape=(n_frames, 3)], metres, z up
    fps : float, frames per second (keyword-only)
    """
    arrays, _ = validate_positions(positions, fps=fps)
    rot = body_frame(arrays["waist"], arrays["hip_l"], arrays["hip_r"])
    cm, _ = centre_of_mass(arrays)
    parts = [to_local(arrays[h], arrays["waist"], rot) for h in ("hand_l", "hand_r")]
    parts += [arrays["foot_l"], arrays["foot_r"], cm]
    norm = []
    for p in parts:
        x = scipy.ndimage.gaussian_filter1d(p, STEPS_SIGMA_S * float(fps), axis=0, mode="nearest")
        acc = np.linalg.norm(np.gradient(np.gradient(x, axis=0), axis=0), axis=1) * float(fps) ** 2  # m/s^2
        norm.append(acc / max(float(np.median(acc)), 1e-9))
    s = np.mean(norm, axis=0)
    return (s - s.mean()) / max(float(s.std()), 1e-9), float(fps)


def _autocorr(x: np.ndarray, lag: float) -> float:
    """Normalised autocorrelation of ``x`` at a fractional ``lag`` (samples), linear between lags."""
    lo = int(np.floor(lag))
    if lo + 2 >= x.size:
        return 0.0
    def at(k):
        return float(np.dot(x[:-k], x[k:]) / (x.size - k)) if k > 0 else float(np.dot(x, x) / x.size)
    w = lag - lo
    return (1 - w) * at(lo) + w * at(lo + 1)


def _grid(beats_s: np.ndarray, step: float, offset: float) -> np.ndarray:
    """Times at fractional beat indices ``offset + k * step`` inside the beats (linear between beats)."""
    idx = np.arange(offset, beats_s.size - 1 + 1e-9, step)
    return np.interp(idx, np.arange(beats_s.size), beats_s)


def _phase_score(signal: np.ndarray, rate: float, times_s: np.ndarray, half_s: float, t0_s: float) -> np.ndarray:
    """Stillness at each grid time: maximum within +-half_s (NaN outside the motion)."""
    out = np.full(times_s.size, np.nan)
    h = max(int(round(half_s * rate)), 0)
    for i, t in enumerate(times_s):
        c = int(round((t - t0_s) * rate))
        if 0 <= c < signal.size:
            out[i] = signal[max(c - h, 0):c + h + 1].max()
    return out


def check_beats(beat_times_s, positions, *, fps: float, motion_start_s: float = 0.0,
                corrected: bool = False, evidence: str = "stillness") -> BeatCheck:
    """Check an audio beat grid against the dancer's own periodicity (see the module docstring).

    Parameters
    ----------
    beat_times_s : array_like [shape=(n_beats,)], seconds on the music's clock, increasing
    positions : mapping role -> np.ndarray [shape=(n_frames, 3)], metres, z up
        As :func:`dance_keypose.core.body.validate_positions` takes them.
    fps : float, frames per second of the motion (keyword-only)
    motion_start_s : float
        Music time (s) of motion frame 0.
    corrected : bool
        Also return the corrected beat times (``corrected_beats_s``) when the verdict corrects.
    evidence : {"stillness", "steps"}
        What the dancer does on the beat: stops and lands (:func:`stillness`, the key-pose modes) or
        steps on without stopping (:func:`steps`, flowing dances, mode ``moves``).

    Returns
    -------
    BeatCheck
    """
    beats = np.asarray(beat_times_s, dtype=float).ravel()
    if not np.all(np.isfinite(beats)) or np.any(np.diff(beats) <= 0):
        raise InvalidInputError("beat_times_s must be finite and increasing")
    if not np.isfinite(motion_start_s):
        raise InvalidInputError(f"motion_start_s={motion_start_s!r} must be a finite time in seconds")
    if evidence not in EVIDENCE:
        raise InvalidInputError(f"evidence must be one of {EVIDENCE}, got {evidence!r}")
    signal, rate = (steps if evidence == "steps" else stillness)(positions, fps=fps)
    t1 = motion_start_s + (signal.size - 1) / rate
    inside = beats[(beats >= motion_start_s) & (beats <= t1)]
    if inside.size < MIN_BEATS:
        return BeatCheck(None, None, 0.0, 0.0, "unsure",
                         f"beat check: only {inside.size} beats over the motion (need {MIN_BEATS})")
    period_s = float(np.median(np.diff(inside)))
    audio_bpm = 60.0 / period_s
    corr = {r: _autocorr(signal, period_s / float(r) * rate) for r in RATIOS}
    best = max(corr.values())
    if best < MIN_PERIODICITY:
        return BeatCheck(None, None, 0.0, float(max(best, 0.0)), "unsure")
    ratio = next(r for r in RATIOS if corr[r] >= PERIOD_KEEP * best)
    step = 1.0 / float(ratio)
    offsets = np.arange(0.0, step - 1e-9, min(0.5, step / 2))
    half_s = PHASE_WINDOW * period_s * step
    scores = []
    for off in offsets:
        vals = _phase_score(signal, rate, _grid(beats, step, off), half_s, motion_start_s)
        scores.append(float(np.nanmean(vals)) if np.any(np.isfinite(vals)) else -np.inf)
    i_best = int(np.argmax(scores))
    off = float(offsets[i_best])
    anti = np.flatnonzero(np.isclose(offsets, (off + step / 2) % step))  # the grid half a motion period away
    margin = scores[i_best] - (scores[int(anti[0])] if anti.size else min(scores))
    confidence = float(np.clip(best, 0, 1) * (1.0 - np.exp(-max(margin, 0.0) / 0.5)))
    motion_bpm = audio_bpm * float(ratio)
    if confidence < MIN_CONFIDENCE:
        return BeatCheck(motion_bpm, ratio, off, confidence, "unsure")
    verdict, warning = _verdict(ratio, off, audio_bpm, motion_bpm)
    fixed = _grid(beats, step, off) if corrected and verdict != "agree" else None
    return BeatCheck(motion_bpm, ratio, off, confidence, verdict, warning, fixed)


def _verdict(ratio: Fraction, offset: float, audio_bpm: float, motion_bpm: float) -> tuple[str, str]:
    tempi = f"the music's beats ({audio_bpm:.1f} BPM) against the dancer's ({motion_bpm:.1f} BPM)"
    if ratio == 1:
        if offset == 0:
            return "agree", ""
        return "half_beat_off", (f"the dancer lands half a beat off the music's beats ({audio_bpm:.1f} BPM): "
                                 "shift the beats by half a beat (Adjust Beats: shift by half the interval)")
    names = {Fraction(2): ("double", "double the tempo (Adjust Beats: Double, or --tempo-hint "
                                     f"{motion_bpm:.0f})"),
             Fraction(1, 2): ("halve", "halve the tempo (Adjust Beats: Halve"
                                       + (", on the other beats" if offset else "") + f", or --tempo-hint "
                                       f"{motion_bpm:.0f})"),
             Fraction(3, 2): ("three_halves", f"track at {motion_bpm:.0f} BPM (--tempo-hint {motion_bpm:.0f})"),
             Fraction(2, 3): ("two_thirds", f"track at {motion_bpm:.0f} BPM (--tempo-hint {motion_bpm:.0f})")}
    verdict, fix = names[ratio]
    return verdict, f"{tempi}: ratio {ratio}; {fix}"
