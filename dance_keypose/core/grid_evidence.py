"""What the music says about a candidate beat grid (:mod:`.grid_choice`): the evidence per onset frame
(:class:`MusicEvidence`), the accents and the harmonic change at the beats, a grid's salience (its beats over
the points halfway between them) and a bar's evidence (its downbeats over the other beats). Scores are log10
Bayes factors (:mod:`.log_evidence`)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .harmony import chroma_cumsum, harmonic_change
from .log_evidence import evidence, paired_evidence
from .meter import beat_accents, without_frame_phase

#: Chroma shapes whose median change from beat to beat is below this fraction of their size carry no
#: harmony (measured: clicks 0-0.05, where the frames sample them; synthetic kick and noise hats 0.19;
#: the 9 annotated recordings 0.81-1.32, the synthetic folk and waltz 0.92-0.99).
HARMONY_FLOOR = 0.25


@dataclass(frozen=True)
class MusicEvidence:
    """What the music says, per onset frame (``fps`` frames a second; a beat at frame t is at ``(t + offset)
    / fps`` s): D(t) of the whole spectrum, of the low band (or None) and the chroma (12, n / chroma_step) of
    every ``chroma_step``-th frame, or None."""

    onset: np.ndarray
    fps: float
    low: np.ndarray | None = None
    chroma: np.ndarray | None = None
    offset_frames: float = 0.5
    chroma_step: int = 1

    @cached_property
    def chroma_sum(self) -> np.ndarray | None:
        """The chroma's running sum over frames (:func:`.harmony.chroma_cumsum`), computed once."""
        return None if self.chroma is None else chroma_cumsum(self.chroma)


def onset_frames(frames) -> np.ndarray:
    """Beat ``frames`` (fractional at a grid's midpoints) rounded to onset frames, halves up. Rounding halves to
    even would put a steady grid's midpoints a frame early and late in turn, a pattern of 4 beats the frame
    sampling correction (:func:`.meter.without_frame_phase`) does not see, read as a bar of 2 (kick and hat at
    120 BPM, 62.5 frames a beat: accents 0.98 / 1.02 on 8 beats, "in 2" at confidence 1)."""
    return np.floor(np.asarray(frames, float) + 0.5).astype(int)


def accents(ev: MusicEvidence, frames: np.ndarray) -> np.ndarray:
    """The onset accents (n_features, n) at beat ``frames`` (rounded to onset frames, :func:`onset_frames`)."""
    return beat_accents(onset_frames(frames), [ev.onset, ev.low])


def harmony_at(ev: MusicEvidence, frames: np.ndarray, width: int) -> np.ndarray | None:
    """The harmonic change (n,) at beat ``frames`` with windows of ``width`` beats, or None without harmony."""
    if ev.chroma is None or np.size(frames) < 2 * width + 2:
        return None
    f = onset_frames(frames)
    h = harmonic_change(None, np.round(f / ev.chroma_step).astype(int), width=width, csum=ev.chroma_sum)
    ok = np.isfinite(h)
    if ok.sum() < 2 or np.median(h[ok]) < HARMONY_FLOOR:
        return None
    h[ok] = without_frame_phase(h[ok][None, :], f[ok])[0]  # what where a steady grid falls between frames makes
    return h




def interleave(frames: np.ndarray) -> np.ndarray:
    """The beats and the points halfway between them (2 n - 1 values)."""
    f = np.asarray(frames, float)
    return np.insert(f, np.arange(1, f.size), 0.5 * (f[:-1] + f[1:]))


def salience(ev: MusicEvidence, frames: np.ndarray) -> tuple[float, float]:
    """(accent, harmonic) evidence that the beats at ``frames`` stand above the points halfway between them
    (accents of the low band, the whole spectrum's without one: kick and bass play on the beat, the
    louder hi-hat or snare often between or on the backbeat)."""
    both = interleave(frames)
    acc = accents(ev, both)
    e_acc = paired_evidence(acc[-1][0:-1:2], acc[-1][1::2]) if acc.shape[0] else 0.0
    h = harmony_at(ev, both, 1)
    e_h = paired_evidence(h[0:-1:2], h[1::2]) if h is not None else 0.0
    return e_acc, e_h


def bar_evidence(acc: np.ndarray, h: np.ndarray | None, meter: int, phase: int) -> tuple[float, float]:
    """(accent, harmonic) evidence for bars of ``meter`` beats opening on the beats ``phase, phase + meter, ...``.

    In each cue, the downbeats over the other beats, except, in an even bar of 4 or more, the beat half a
    bar on; plus, for such a bar, the downbeats over that beat (what tells a bar of 4 from two bars of 2:
    negative when beat 3 is beat 1's equal). Accents are the low band's (kick, bass; the whole spectrum's
    without one: a backbeat's snare is loud there and marks beats 2 and 4, not the bar); the harmonic
    change is read at each beat (chords change on downbeats)."""
    n = acc.shape[1] if acc.shape[0] else (h.size if h is not None else 0)
    k = np.arange(n)
    down = k % meter == phase
    mid = (k % meter == (phase + meter // 2) % meter) if meter >= 4 and meter % 2 == 0 else np.zeros(n, bool)
    cues = [acc[-1] if acc.shape[0] else None, h]
    out = []
    for c in cues:
        if c is None:
            out.append(0.0)
            continue
        e = evidence(c[down], c[~down & ~mid])
        out.append(e + evidence(c[down], c[mid]) if mid.any() else e)
    return out[0], out[1]


__all__ = ["HARMONY_FLOOR", "MusicEvidence", "accents", "bar_evidence", "harmony_at", "interleave", "salience"]
