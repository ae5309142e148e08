"""The candidate grids of the grid decision (:mod:`.grid_choice`) and how they relate: each tracker's beats
with their neighbours in the metrical hierarchy (twice and half the tempo, half a beat on), the same beats
from two trackers counted once, and per grid its tempo prior, its slower levels and its phase term
(:func:`level_terms`), from the tempo ratios and the beats the grids share.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .beat_dp import TRIM_FRACTION, local_score
from .grid_evidence import MusicEvidence, accents, interleave, salience
from .log_evidence import evidence, tempo_prior


def _ends(f: np.ndarray, onset: np.ndarray) -> np.ndarray:
    """The half-beats before the first and after the last of the beats ``f`` (frames) that carry an onset as
    strong as the tracker's trimming keeps (:data:`.beat_dp.TRIM_FRACTION` of the RMS of L at the beats)."""
    half = 0.5 * float(np.median(np.diff(f)))
    score = local_score(onset, 2.0 * half)
    keep = TRIM_FRACTION * np.sqrt(np.mean(score[np.round(f).astype(int)] ** 2))
    ends = [e for e in (f[0] - half, f[-1] + half) if 0 <= round(e) < onset.size and score[round(e)] > keep]
    return np.asarray(ends, float)


def _grids(frames: np.ndarray, ev: MusicEvidence, tempo_range, levels: bool, prefix: str = ""):
    """(level, frames, bpm) of the tracker's grid and its neighbours whose tempo is inside ``tempo_range``; the
    grids of midpoints reach half a beat past the tracker's ends where the music has an onset there."""
    f = np.asarray(frames, float)
    out = [("tracker", f)]
    if f.size >= 3:
        ends = _ends(f, np.asarray(ev.onset, float))
        out.append(("shifted", np.sort(np.concatenate([0.5 * (f[:-1] + f[1:]), ends]))))
        if levels:
            out += [("x2", np.sort(np.concatenate([interleave(f), ends]))), ("x1/2", f[0::2]), ("x1/2", f[1::2])]
    lo, hi = tempo_range
    keep = []
    for level, g in out:
        bpm = 60.0 * ev.fps / float(np.median(np.diff(g))) if g.size >= 2 else 0.0
        if g.size >= 2 and (level in ("tracker", "shifted") or lo <= bpm <= hi):
            keep.append((prefix + level, g, bpm))
    return keep


def candidate_grids(roots, ev: MusicEvidence, tempo_range, levels: bool) -> tuple[list, list]:
    """``(offered, hidden)``, each a list of ``(level, frames, bpm)``: every tracker's grid and its neighbours
    (:func:`_grids`). ``roots`` is a sequence of ``(name, beat frames)``, the first tracker's (name ``""``)
    first; another tracker's grids are named ``"<name> <level>"``. A grid whose beats are a grid's already
    offered (:func:`same_beats`: what differs is timing within a beat, which the scores cannot tell apart) is
    hidden: not a candidate, but still in its tracker's hierarchy (a slower level, a parent whose phase its
    half-tempo grids inherit), so that each tracker's grid is scored with its own neighbours; all of a
    tracker's grids are left out when its own beats are offered already."""
    offered: list = []
    hidden: list = []
    for name, r in roots:
        r = np.asarray(r, float)
        if r.size < 2 or any(same_beats(g, r) for _, g, _ in offered):
            continue
        for level, g, bpm in _grids(r, ev, tempo_range, levels, prefix=f"{name} " if name else ""):
            (hidden if any(same_beats(h, g) for _, h, _ in offered) else offered).append((level, g, bpm))
    return offered, hidden


#: Tempo ratio (slower / faster) below which a grid is a slower level of another (half the tempo, +-4 %).
SLOWER_RATIO = 0.52
#: Tempo ratios of a 3:2 rival (its beats and the grid's share every third and every second beat), +-4 %.
RIVAL_RATIOS = (2.0 / 3.0, 1.5)
#: Relative tempo within which two grids are one tempo level (each other's phase).
TEMPO_TOL = 0.04
#: A grid is nested in another when at most this share of its beats is not among the other's.
NESTED_SHARE = 0.1


def _only(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The beats of ``a`` (frames) with no beat of ``b`` within a quarter of the shorter interval."""
    j = np.clip(np.searchsorted(b, a), 1, b.size - 1)
    d = np.minimum(np.abs(a - b[j - 1]), np.abs(a - b[j]))
    return a[d > 0.25 * min(float(np.median(np.diff(a))), float(np.median(np.diff(b))))]


def _disputed(ev: MusicEvidence, g: np.ndarray, h: np.ndarray) -> float:
    """Evidence that the beats only ``h`` has are more accented than those only ``g`` has (the low band's
    accents, read on both sets in time order at once)."""
    a, b = _only(h, g), _only(g, h)
    if a.size < 2 or b.size < 2:
        return 0.0
    both = np.concatenate([a, b])
    order = np.argsort(both, kind="stable")
    acc = accents(ev, both[order])
    if not acc.shape[0]:
        return 0.0
    low = np.empty(both.size)
    low[order] = acc[-1]
    return evidence(low[:a.size], low[a.size:])


def nested_in(small: np.ndarray, big: np.ndarray) -> bool:
    """Whether (nearly) every beat of ``small`` is a beat of ``big``: all but :data:`NESTED_SHARE` of them within a
    quarter of the shorter interval."""
    return _only(small, big).size <= NESTED_SHARE * small.size


def same_beats(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether the grids ``a`` and ``b`` (frames) are (nearly) the same beats where both have beats: each
    nested in the other over the time they share (trackers differ in where they start and stop)."""
    q = 0.25 * min(float(np.median(np.diff(a))), float(np.median(np.diff(b))))
    lo, hi = max(a[0], b[0]) - q, min(a[-1], b[-1]) + q
    a, b = a[(a >= lo) & (a <= hi)], b[(b >= lo) & (b <= hi)]
    return a.size >= 2 and b.size >= 2 and nested_in(a, b) and nested_in(b, a)


class LevelTerms(NamedTuple):
    """A grid's terms from its relations to the other grids (:func:`level_terms`)."""

    prior: float  #: the tempo prior
    slower: list  #: the slower levels, ``[(grid frames, accent salience)]``
    phase: float  #: the phase term
    rivals: list  #: the frames of the 3:2 rivals whose own beats are the more accented (the music's tatum)


def level_terms(ev: MusicEvidence, grids, hidden=()) -> list[LevelTerms]:
    """Per grid of ``grids`` (:func:`candidate_grids`' offered ones): its tempo prior, slower levels, phase term
    and favoured rivals, related to ``grids`` and ``hidden`` (the hidden grids get no terms of their own).

    Grids are related by their tempo ratios and by which beats they share, whichever tracker gave them. The
    *phase term* is what a grid's salience (accents and harmony) loses to the best grid of its tempo (within
    :data:`TEMPO_TOL`), plus its accent salience where that is negative (its "and"s as accented as its beats),
    plus the worst such loss of a faster grid it is nested in (a half-tempo grid inherits its parent's phase:
    every other beat of a wrong phase is a wrong phase), less the evidence that a 3:2 rival's own beats are
    more accented than this grid's own (:func:`_disputed`: kicks on every second eighth, not every third).
    A grid's *slower levels* are, per slower tempo, the best grid nested in it whose beats and "and"s are
    all its beats."""
    n_terms, grids = len(grids), [*grids, *hidden]
    sal = [salience(ev, g) for _, g, _ in grids]
    bpms = np.array([bpm for _, _, bpm in grids])
    tot = np.array([a + h for a, h in sal])
    n = len(grids)
    nested = np.array([[i != j and nested_in(grids[i][1], grids[j][1]) for j in range(n)] for i in range(n)])
    rel = np.array([tot[i] - tot[np.abs(bpms / bpms[i] - 1.0) <= TEMPO_TOL].max() for i in range(n)])
    out = []
    for i, ((_, g, bpm), (s_acc, _)) in enumerate(zip(grids[:n_terms], sal)):
        cand = [j for j in range(n) if bpms[j] / bpm <= SLOWER_RATIO and nested[j, i]
                and nested_in(interleave(grids[j][1]), g)]  # its beats and their "and"s are beats here
        groups: dict = {}
        for j in cand:  # each slower tempo's best nested phase
            key = next((k for k in groups if abs(bpms[j] / bpms[k] - 1.0) <= TEMPO_TOL), j)
            if key not in groups or tot[j] > tot[groups[key]]:
                groups[key] = j
        slower = [(grids[j][1], sal[j][0]) for j in groups.values()]
        faster = [j for j in range(n) if bpms[j] / bpm >= 1.0 / SLOWER_RATIO and nested[i, j]]
        inherited = min([0.0] + [float(rel[j]) for j in faster])
        disputed = {j: _disputed(ev, g, grids[j][1]) for j in range(n)
                    if any(abs(bpms[j] / bpm / q - 1.0) <= TEMPO_TOL for q in RIVAL_RATIOS)}
        rival = max([0.0, *disputed.values()])
        prior = tempo_prior(60.0 * ev.fps / np.diff(g))  # beat by beat: music whose tempo changes
        out.append(LevelTerms(prior, slower, float(rel[i]) + min(s_acc, 0.0) + inherited - rival,
                              [grids[j][1] for j, e in disputed.items() if e > 0.0]))
    return out


__all__ = ["LevelTerms", "candidate_grids", "level_terms", "nested_in", "same_beats"]
