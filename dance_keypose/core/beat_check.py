"""The dancer checks the beat grid: the music's grid against its double, its half and their shifts.

A thin user of :mod:`.dancer_grid`, kept for the run's ``beat_check`` until the grid decision
(``core/grid_choice.choose``) is wired: the candidate grids are laid along the music's beats at the
ratios ``r`` of :data:`RATIOS` (motion tempo / audio tempo: fractional beat indices ``i0 + k / r``,
interpolated between the beats, so tempo drift is followed), for each offset ``i0`` in steps of half
the new interval below ``1 / r`` (0 and 0.5 at ``r = 1``, 0 and 0.25 at ``r = 2``, 0 and 1 at
``r = 1/2``). Each is scored by the dancer
(:func:`.dancer_grid.dancer_support`: how well it explains the body's stops or steps, with the
Occam price of a finer grid, in nats per event). The music decides where the dancer is silent: its
grid stays unless another explains the body better, and significantly so: with odds of at least those of
Vuong's z at the level :data:`ALPHA` over all the alternatives (:func:`significant_z`, 2.58 for the 5
alternatives). The odds of a grid that shares no beat with the music's (shifted by half a beat, the double
shifted) are Vuong's closeness test of the two on the same events (:func:`.dancer_grid.closeness`); those of
its double and its halves, the level's Bayes factor (:func:`.dancer_grid.level_evidence`, summed over the
channels: stops all on one parity of the beats are weak evidence of half the tempo, :mod:`.dancer_levels`):

- the music's grid wins: ``"agree"`` when the dancer supports it, else ``"unsure"`` (nothing to say);
- another grid wins significantly: its correction (double / halve the tempo, shift by half a beat,
  ...); not significantly: ``"unsure"``, nothing corrected.

``confidence`` is the probability of the winner against the music's grid from those odds (``Phi(z)`` for
Vuong's test; for ``"agree"``: of the music's grid against the best other). A step on every eighth note does
not double the grid: the feet may land on the half-beats (:data:`.dancer_grid.SUBDIVIDED`), so only the hands
and the centre of mass can ask for a finer grid. This is the stand-in of the grid decision until the run
wires ``core/grid_choice.choose`` with the music's scores.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np
import scipy.stats

from .dancer_grid import EVIDENCE, closeness, dancer_support, lay_grid, level_evidence, log_odds, motion_clock
from .errors import InvalidInputError

#: Ratios (motion tempo / audio tempo) tested, fastest motion first: the grid decision's x2 and x1/2.
RATIOS = (Fraction(2), Fraction(1), Fraction(1, 2))
#: Level of the test a grid other than the music's must pass to replace it (two-sided, Bonferroni over
#: the alternatives: the best of many is picked, so each is held to ``ALPHA / n_alternatives``).
ALPHA = 0.05
#: Fewest audio beats for a check.
MIN_BEATS = 8

__all__ = ["BeatCheck", "check_beats", "candidate_grids", "significant_z", "RATIOS", "EVIDENCE"]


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
        0..1: the probability of the chosen grid against the music's from their odds (``Phi(z)`` for a shift, the
        level's Bayes factor for a double or a half; module docstring).
    verdict : str
        ``"agree"``, ``"double"``, ``"halve"``, ``"half_beat_off"`` or ``"unsure"``.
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


def candidate_grids(beats_s: np.ndarray) -> list[tuple[Fraction, float, np.ndarray]]:
    """``(ratio, offset in beats, times s)`` of every candidate laid along ``beats_s`` (module docstring)."""
    out = []
    for r in RATIOS:
        step = 1.0 / float(r)
        for off in np.arange(0.0, step - 1e-9, min(1.0, step / 2)):
            out.append((r, float(off), lay_grid(beats_s, step, float(off))))
    return out


def significant_z(n_alternatives: int) -> float:
    """Vuong's z a correction needs: two-sided :data:`ALPHA`, Bonferroni over ``n_alternatives``."""
    return float(scipy.stats.norm.isf(ALPHA / 2 / max(n_alternatives, 1)))


def check_beats(beat_times_s, positions, *, fps: float, motion_start_s: float = 0.0,
                corrected: bool = False, evidence: str = "stillness") -> BeatCheck:
    """Check an audio beat grid against the dancer (see the module docstring).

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
        What the dancer does on the beat: stops and lands (the key-pose modes) or steps on without
        stopping (flowing dances, mode ``moves``).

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
    support = dancer_support(positions, fps, evidence=evidence, motion_start_s=motion_start_s)
    n_frames = len(next(iter(positions.values())))
    t1 = motion_start_s + (n_frames - 1) / float(fps)
    inside = beats[(beats >= motion_start_s) & (beats <= t1)]
    if inside.size < MIN_BEATS:
        return BeatCheck(None, None, 0.0, 0.0, "unsure",
                         f"beat check: only {inside.size} beats over the motion (need {MIN_BEATS})")
    audio_bpm = 60.0 / float(np.median(np.diff(inside)))
    cands = candidate_grids(beats)
    dancer = np.array([support(times).score for _, _, times in cands])
    music = next(i for i, (r, off, _) in enumerate(cands) if r == 1 and off == 0)
    win = int(np.argmax(dancer)) if dancer.max() > dancer[music] + 1e-9 else music  # a tie: the music's grid
    ratio, off, times = cands[win]
    motion_bpm = audio_bpm * float(ratio)
    music_s = motion_clock(beats, motion_start_s)
    if win == music:
        if dancer[music] <= 0:
            return BeatCheck(motion_bpm, ratio, 0.0, 0.0, "unsure")
        r, o, other = cands[int(np.argmax(np.where(np.arange(dancer.size) == music, -np.inf, dancer)))]
        odds = -_odds(support, music_s, r, o, motion_clock(other, motion_start_s))
        return BeatCheck(motion_bpm, ratio, 0.0, float(1.0 / (1.0 + 10.0 ** -odds)), "agree")
    odds = _odds(support, music_s, ratio, off, motion_clock(times, motion_start_s))
    confidence = float(1.0 / (1.0 + 10.0 ** -odds))  # how surely the dancer's grid explains the body better
    if odds < log_odds(significant_z(len(cands) - 1)):
        return BeatCheck(motion_bpm, ratio, off, confidence, "unsure")
    verdict, warning = _verdict(ratio, off, audio_bpm, motion_bpm)
    return BeatCheck(motion_bpm, ratio, off, confidence, verdict, warning, times if corrected else None)


def _odds(support, music_s: np.ndarray, ratio: Fraction, offset: float, other_s: np.ndarray) -> float:
    """log10 odds of the grid ``other_s`` (``ratio``, ``offset``) over the music's: for its double and its halves
    (nested grids) the level question (:func:`.dancer_grid.level_evidence`, summed over the channels), else
    Vuong's closeness test of the two (:func:`.dancer_grid.closeness`) as odds."""
    if ratio == 1 or (ratio == 2 and offset != 0):
        return log_odds(closeness(support.events, other_s, music_s, cache=support.cache))
    names = ("x2",) if ratio == 2 else ("x1/2", "x1/2 on the other beats")
    levels = level_evidence(support.events, music_s, cache=support.cache)
    return -sum(e for per in levels.values() for name, e in per.items() if name in names)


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
                                       f"{motion_bpm:.0f})")}
    verdict, fix = names[ratio]
    return verdict, f"{tempi}: ratio {ratio}; {fix}"
