"""Sections of music at different tempi, for the ``robust`` tracker (:mod:`.beats`).

The paper's tracking (§2.4) follows a slight drift of one tempo, and so does the dynamic programme
(:mod:`.beat_dp`): both are given one beat interval for the whole piece. Music whose tempo changes (a medley,
a class that speeds up from 100 to 130 BPM halfway) is then tracked at one of its tempi, and the other part's
beats fall between its onsets, kept on the predicted grid. Here the piece is cut where its tempo changes, and
each section is tracked at its own interval.

Evidence: the beat interval of eq. (4) in windows of :data:`WINDOW_S` s that do not overlap (each an
independent measure), as the octave-folded log ratio to the whole piece's interval (a window whose strongest
pulse is twice or half the piece's has the same tempo). The piece is cut at the window boundary that best
separates the windows into two groups, when the groups differ by more than the tracker follows on its own
(:data:`.beat_steps.INTERVAL_SWING`) and the two-sample Bayes factor (:func:`.log_evidence.evidence`) says
clearly so (:data:`MIN_EVIDENCE`); each side is cut again in the same way while it holds enough windows.
"""

from __future__ import annotations

import numpy as np

from .beat_steps import INTERVAL_SWING, interval_robust
from .log_evidence import evidence

#: Length (s) of the windows whose beat intervals are compared (4 bars of 4 at 120 BPM).
WINDOW_S = 8.0
#: Fewest windows on each side of a cut (a section of at least 16 s: enough beats for its own tempo).
MIN_WINDOWS = 2
#: Evidence (log10 Bayes factor) of a tempo change needed to cut: "clear" (10:1).
MIN_EVIDENCE = 1.0


def folded_ratio(interval: np.ndarray, reference: float) -> np.ndarray:
    """log2(interval / reference) folded into [-0.5, 0.5): twice or half the reference is the reference."""
    r = np.log2(np.asarray(interval, float) / reference)
    return r - np.round(r)


def window_intervals(d: np.ndarray, window: int, lag_lo: int, lag_hi: int, fps: float,
                     hint_bpm: float | None) -> np.ndarray:
    """Eq. (4)'s interval (frames) in each whole window of ``window`` frames of ``d`` (NaN where the window has no
    pulse: no onset, or too short for the longest lag)."""
    out = []
    hi = min(lag_hi, window // 2 - 1)
    for w0 in range(0, d.size - window + 1, window):
        seg = d[w0:w0 + window]
        out.append(interval_robust(seg, lag_lo, hi, fps, hint_bpm) if hi > lag_lo and np.any(seg > 0) else np.nan)
    return np.asarray(out, float)


def _best_cut(r: np.ndarray) -> tuple[int, float]:
    """The cut index c (windows :c against c:) of the largest evidence that the two groups' means differ, and
    that evidence (0 when no cut leaves :data:`MIN_WINDOWS` a side or the means differ by less than the
    tracker follows)."""
    best = (0, 0.0)
    for c in range(MIN_WINDOWS, r.size - MIN_WINDOWS + 1):
        a, b = r[:c], r[c:]
        a, b = a[np.isfinite(a)], b[np.isfinite(b)]
        if a.size < MIN_WINDOWS or b.size < MIN_WINDOWS:
            continue
        if abs(np.median(a) - np.median(b)) <= np.log2(1.0 + INTERVAL_SWING):
            continue  # a change the tracker follows on its own
        e = max(evidence(a, b), evidence(b, a))
        if e > best[1]:
            best = (c, e)
    return best


def tempo_sections(d: np.ndarray, interval: float, lag_lo: int, lag_hi: int, fps: float,
                   hint_bpm: float | None = None) -> list[tuple[int, int]]:
    """Frame ranges ``[(start, stop), ...]`` (covering ``0 .. d.size``) of the sections of one tempo each; one range
    when the tempo does not change (see the module docstring).

    Parameters
    ----------
    d : np.ndarray [shape=(n_frames,)], the onset component the interval was measured on (lightly smoothed)
    interval : float, the whole piece's beat interval (frames)
    lag_lo, lag_hi : int, the lag range of the tempo range (frames)
    fps : float, onset frames per second
    hint_bpm : float or None, the user's tempo hint (each window's octave then leans to it)
    """
    window = int(round(WINDOW_S * fps))
    r = folded_ratio(window_intervals(d, window, lag_lo, lag_hi, fps, hint_bpm), interval)
    cuts = []

    def split(w0: int, w1: int) -> None:
        c, e = _best_cut(r[w0:w1])
        if e >= MIN_EVIDENCE:
            split(w0, w0 + c)
            cuts.append((w0 + c) * window)
            split(w0 + c, w1)

    split(0, r.size)
    edges = [0, *sorted(cuts), d.size]
    return list(zip(edges[:-1], edges[1:]))


def join_sections(tracks, sections, d: np.ndarray, margin: int) -> tuple[np.ndarray, list[int]]:
    """One beat sequence from each section's beats ``tracks`` (frames, increasing), each tracked over its section
    widened by ``margin`` frames a side, and the seams. Around each cut the seam is the frame where the beats
    before it from the earlier section and after it from the later one stand the most above the mean of ``d``
    there (beats of the other tempo fall on onsets and between them alike: about 0 on average); a later
    section's first beat closer than half a beat to the seam's last one is dropped."""
    out, seams = np.asarray(tracks[0], int), []
    for (cut, _), nxt in zip(sections[1:], tracks[1:]):
        nxt = np.asarray(nxt, int)
        lo, hi = max(cut - margin, 0), min(cut + margin, d.size)
        level = float(d[lo:hi].mean())
        sa, sb = d[np.clip(out, 0, d.size - 1)] - level, d[np.clip(nxt, 0, d.size - 1)] - level
        cand = np.unique(np.concatenate([[lo, hi], out[(out > lo) & (out < hi)], nxt[(nxt > lo) & (nxt < hi)]]))
        gain = [sa[(out >= lo) & (out < s)].sum() + sb[(nxt >= s) & (nxt < hi)].sum() for s in cand]
        seam = int(cand[int(np.argmax(gain))])
        before, after = out[out < seam], nxt[nxt >= seam]
        if before.size > 1 and after.size > 1:
            gap = 0.5 * min(np.median(np.diff(before)), np.median(np.diff(after)))
            after = after[after - before[-1] >= gap]
        out = np.concatenate([before, after])
        seams.append(seam)
    return out, seams


__all__ = ["join_sections", "tempo_sections", "window_intervals", "folded_ratio", "WINDOW_S",
           "MIN_WINDOWS", "MIN_EVIDENCE"]
