"""The grid decision: candidate beat grids scored on the music's evidence, and the choice among them
(with a dancer's support when a take is there).

Candidates (:func:`music_candidates`, :mod:`.grid_levels`) are the tracker's grid and its neighbours in the
metrical hierarchy: twice the tempo (the beats and their midpoints), half the tempo (every other beat, each
of the two phases) and the grid shifted by half a beat (the midpoints); the same for a second tracker's
beats (the one on the mel-dB onsets, :mod:`.mel`: soft music) where they are other beats; each with no
meter and with bars of 2, 3 and 4 at every phase (not an even bar at twice the tempo: it restates the
tracker's beats and their "and"s). Every candidate is scored on the same evidence (the linear onsets, the
low band, the harmony), whichever tracker gave it. Scores are log10 Bayes factors (:mod:`.log_evidence`:
0 = no evidence either way, about +-1 = clear, +-3 = overwhelming), summing:

* the **tempo prior**, log-normal around 109 BPM (:func:`.log_evidence.tempo_prior`, Klapuri et al. 2006);
* the **slower levels**: a faster grid claims that the "and"s of a slower one are beats too. Unless its
  bars open on the slower grid's beats (a bar of 2 or 4 explains a strong-weak alternation), it pays
  what the slower grid's beats stand above their "and"s, and gains where they are alike (a click track, a
  kick on every beat). Accents are those of the low band (kick and bass play on the beat; a louder hi-hat
  or a backbeat's snare does not mark it), the whole spectrum's when there is no low band;
* the **phase**: what a grid's salience (its beats over their "and"s, in the accents and in the harmonic
  change, :mod:`.harmony`) loses to the best grid of its tempo; a slower grid inherits the loss of the
  faster grid it is every other beat of; less the evidence that a 3:2 rival's own beats are more accented
  than this grid's own (:func:`.grid_levels.level_terms`);
* the **bar**: the downbeats over the other beats (except, in an even bar of 4 or more, the beat half a
  bar on), plus, for such a bar, the downbeats over that beat (what tells 4 from 2), in the accents and
  in the harmonic change (chords change on downbeats: the cue that marks the bar on piano or strings);
  against "no bar", with a meter's prior shared by its phases (``-log10 m``). "No meter" scores what
  makes the best bar wrong (no bar, or any bar that puts downbeats elsewhere, together) plus the cost of a
  wrong bar (:data:`WRONG_BAR_COST`): a meter is named only when it is 10 times as likely as all of them,
  so "unknown" is an outcome, not a confident wrong meter.

:func:`choose` adds the dancer's support (``dancer(times_s, beat_in_bar) -> .score, .why``, same units;
:mod:`.dancer_grid`), picks the grid of least expected loss (minimum Bayes risk) and its best meter, and
returns the runner-ups and a one-line why.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .grid_evidence import HARMONY_FLOOR, MusicEvidence, accents, bar_evidence, harmony_at, interleave, salience
from .grid_levels import candidate_grids, level_terms, nested_in
from .meter import counts_from_downbeat

#: Tolerance (s) of the F-measure between candidate grids in the minimum-Bayes-risk choice (the +-70 ms of
#: the beat-tracking evaluations).
MATCH_TOLERANCE_S = 0.07
#: Meters of the candidates (beats per bar).
METERS = (2, 3, 4)
#: Fewest full bars for a meter candidate: the Bayes factor's approximation (:mod:`.log_evidence`) overstates
#: the evidence of three downbeats (a folk drum's accent on every other bar of 24 beats read as a bar of 8).
MIN_BARS = 4
#: log10 of what a wrong bar costs against no bar (plain counts): a wrong downbeat misplaces every bar, label
#: and move after it, an unknown meter asks the user for it. At a cost ratio of 10, a meter is named when it
#: is at least 10 times as likely as all the alternatives together (posterior above 10/11).
WRONG_BAR_COST = 1.0
#: Most alternatives kept (the best of each tempo level and meter).
MAX_ALTERNATIVES = 8


@dataclass(frozen=True)
class GridCandidate:
    """One beat grid with its meter.

    Attributes
    ----------
    times_s : np.ndarray [shape=(n_beats,)], seconds, increasing
    beat_in_bar : np.ndarray [shape=(n_beats,), dtype=int] or None; None when ``meter`` is None
    tempo_bpm : float, 60 / the median interval
    meter : int or None, beats per bar (None: unknown, plain counts)
    phase : int, index of the first downbeat among the first ``meter`` beats (0 without a meter)
    music_score : float, log-evidence from the music (see the module docstring)
    why : str, one line: the terms of the score
    level : str, ``"tracker"``, ``"x2"``, ``"x1/2"`` or ``"shifted"`` (relative to the tracker's grid); another
        tracker's grids prefix its name (``"mel tracker"``, ``"mel x2"``, :func:`music_candidates`)
    """

    times_s: np.ndarray
    beat_in_bar: np.ndarray | None
    tempo_bpm: float
    meter: int | None
    phase: int
    music_score: float
    why: str
    level: str = "tracker"


@dataclass(frozen=True)
class GridChoice:
    """The chosen grid, the runner-ups (best first) and the totals: ``scores[0]`` is the chosen grid's,
    ``scores[1:]`` the alternatives' (music plus dancer)."""

    chosen: GridCandidate
    alternatives: tuple[GridCandidate, ...]
    scores: tuple[float, ...]
    why: str


def _slower_penalty(g: np.ndarray, down: np.ndarray | None, slower) -> float:
    """The slower levels' accent salience that bars with downbeats ``g[down]`` (None: no bar) do not explain."""
    return float(sum(s for grid, s in slower if down is None or not np.isin(g[down], grid).all()))


def _rivals(bars, pen: float) -> list[float]:
    """Scores (plus ``pen``) of the bars that put downbeats where the best bar does not and drop some of its
    own (its nested bars, 2 inside 4 on the same downbeat, are not rivals: either puts the downbeats right)."""
    if not bars:
        return []
    best = max(bars, key=lambda b: b[0])
    out = []
    for b in bars:
        if b is best:
            continue
        lo, hi = sorted(((best[1], best[2]), (b[1], b[2])))
        if not (hi[0] % lo[0] == 0 and hi[1] % lo[0] == lo[1]):  # not nested: other downbeats
            out.append(b[0] + pen)
    return out


def music_candidates(ev: MusicEvidence, frames, *, tempo_range_bpm=(20.0, 400.0), levels: bool = True,
                     meters=METERS, allow_unknown: bool = True, more=()) -> list[GridCandidate]:
    """Candidate grids around the tracker's beats, scored on the music (see the module docstring).

    Parameters
    ----------
    ev : MusicEvidence
    frames : array_like [shape=(n_beats,)], the tracker's beat frames (onset frames), increasing
    tempo_range_bpm : (float, float), tempo levels outside it are not candidates
    levels : bool, also the grids at twice and half the tempo (False: a tempo hint chose the level)
    meters : sequence of int, bar lengths considered (a forced meter: one)
    allow_unknown : bool, include the candidates without a meter
    more : sequence of (name, frames), other trackers' beat frames (the mel-dB onsets', :mod:`.mel`): their
        grids too, scored on the same evidence, their levels named ``"<name> tracker"``, ``"<name> x2"``, ...

    Returns
    -------
    list of GridCandidate, best first
    """
    grids, hidden = candidate_grids((("", frames), *more), ev, tempo_range_bpm, levels)
    out = []
    for (level, g, bpm), (prior, slower, phase, rivals) in zip(grids, level_terms(ev, grids, hidden)):
        times = (g + ev.offset_frames) / ev.fps
        base = prior + phase
        head = f"{bpm:.1f} BPM ({level}): tempo prior {prior:+.1f}, phase {phase:+.1f}"
        acc, h = accents(ev, g), harmony_at(ev, g, 1)
        k = np.arange(g.size)
        bars = []
        for m in meters:
            if g.size < MIN_BARS * m or (level.endswith("x2") and m % 2 == 0):
                continue  # an even bar at twice the tempo restates the tracker's beats and their "and"s
            occam = -np.log10(m)  # the meter's prior shared by its m phases
            for p in range(m):
                if any(nested_in(g[k % m == p], r) for r in rivals):
                    continue  # downbeats where a 3:2 rival the accents favour has beats: they restate its beats
                b_acc, b_h = bar_evidence(acc, h, m, p)
                pen = _slower_penalty(g, k % m == p, slower)
                note = (f", slower levels {-pen:+.1f}; bars of {m} from beat {p + 1}: accents {b_acc:+.1f}, "
                        f"harmony {b_h:+.1f}, phases {occam:+.1f}")
                bars.append((b_acc + b_h + occam - pen, m, p, note))
        for score, m, p, note in bars:
            out.append(GridCandidate(times, counts_from_downbeat(g.size, m, p), bpm, m, p, base + score, head + note,
                                     level))
        if allow_unknown:  # abstain: as likely as the best bar being wrong (no bar, or every other bar)
            pen = _slower_penalty(g, None, slower)
            unknown = float(np.log10(1.0 + np.sum(10.0 ** np.asarray(_rivals(bars, pen))))) + WRONG_BAR_COST
            out.append(GridCandidate(times, None, bpm, None, 0, base + unknown - pen,
                                     head + f", slower levels {-pen:+.1f}; no meter (no bar or the other bars, and "
                                     f"the cost of a wrong one: {unknown:+.1f})", level))
    return sorted(out, key=lambda c: -c.music_score)


def _f_measure(a: np.ndarray, b: np.ndarray, tol: float = MATCH_TOLERANCE_S) -> float:
    """F-measure of beats ``b`` against ``a`` (each beat of ``a`` matched by the nearest of ``b`` within ``tol``
    s, each at most once: a greedy match, exact for grids whose beats are further apart than 2 ``tol``)."""
    if a.size == 0 or b.size == 0:
        return 0.0
    j = np.clip(np.searchsorted(b, a), 1, b.size - 1) if b.size > 1 else np.zeros(a.size, int)
    near = np.where(np.abs(b[j - 1] - a) <= np.abs(b[j] - a), j - 1, j) if b.size > 1 else j
    hit = np.abs(b[near] - a) <= tol
    matched = np.unique(near[hit]).size
    return 2.0 * matched / (a.size + b.size)


def choose(candidates, dancer=None) -> GridChoice:
    """The grid of least expected loss and its best meter; the best runner-up of every other (tempo level,
    meter); a one-line why.

    Each candidate's total is its ``music_score`` plus ``dancer(times_s, beat_in_bar).score`` (when given).
    The totals are log10 posteriors up to a constant: the grid chosen is the one whose beats have the
    highest expected F-measure against the others weighted by their posteriors (minimum Bayes risk, Goel &
    Byrne 2000: with two equally likely phases at half the tempo, the tracker's grid, which half-matches
    both, is the safer answer); then its candidate of highest total (its meter and phase, or none).

    Raises
    ------
    ValueError
        No candidate.
    """
    cands = list(candidates)
    if not cands:
        raise ValueError("choose() needs at least one candidate grid")
    totals, notes = [], []
    for c in cands:
        support = dancer(c.times_s, c.beat_in_bar) if dancer is not None else None
        totals.append(c.music_score + (float(support.score) if support is not None else 0.0))
        notes.append(support.why if support is not None else "")
    tot = np.asarray(totals)
    keys = [(c.level, round(float(c.times_s[0]), 6), c.times_s.size) for c in cands]
    grids = list(dict.fromkeys(keys))
    # each grid's weight is its best candidate's (the "no meter" candidate is a decision, not a hypothesis to add)
    post = np.array([10.0 ** (np.max(tot[[k == g for k in keys]]) - tot.max()) for g in grids])
    post /= post.sum()
    first = {g: cands[keys.index(g)].times_s for g in grids}
    gain = [sum(post[j] * _f_measure(first[h], first[g]) for j, h in enumerate(grids)) for g in grids]
    best_grid = grids[int(np.argmax(gain))]
    order = sorted(range(len(cands)), key=lambda i: (keys[i] != best_grid, -tot[i]))
    best = order[0]
    chosen = cands[best]
    seen, alts, alt_scores = {(chosen.level, round(chosen.tempo_bpm, 1), chosen.meter)}, [], []
    for i in sorted(order[1:], key=lambda i: -tot[i]):
        c = cands[i]
        key = (c.level, round(c.tempo_bpm, 1), c.meter)
        if key in seen or len(alts) >= MAX_ALTERNATIVES:
            continue
        seen.add(key)
        alts.append(c)
        alt_scores.append(float(tot[i]))
    meter = f"in {chosen.meter}" if chosen.meter else "meter unknown"
    why = f"{chosen.tempo_bpm:.0f} BPM {meter}"
    if notes[best]:
        why += f", {notes[best]}"
    if alts:
        nxt = alts[0]
        why += (f" (next: {nxt.tempo_bpm:.0f} BPM {f'in {nxt.meter}' if nxt.meter else 'no meter'}, "
                f"{alt_scores[0] - tot[best]:+.1f})")
    return GridChoice(chosen, tuple(alts), (float(tot[best]), *alt_scores), why)


def meter_confidence(choice: GridChoice, candidates) -> float:
    """0..1: the chosen meter and phase's posterior on the chosen grid against no bar and the other bars (its
    candidates' music scores as log10 posteriors, the cost of a wrong bar left out; 0 without a meter)."""
    c = choice.chosen
    if c.meter is None:
        return 0.0
    same = [a for a in candidates if a.times_s.size == c.times_s.size and a.times_s[0] == c.times_s[0]]
    none = [a.music_score - WRONG_BAR_COST for a in same if a.meter is None]
    if not none:  # a forced meter: its phases only
        none = [np.log10(np.sum(10.0 ** (np.asarray([a.music_score for a in same]) - c.music_score)) - 1.0 + 1e-300)
                + c.music_score]
    return float(1.0 / (1.0 + 10.0 ** (none[0] - c.music_score)))


__all__ = ["GridCandidate", "GridChoice", "MusicEvidence", "METERS", "HARMONY_FLOOR", "WRONG_BAR_COST", "bar_evidence",
           "choose", "interleave", "meter_confidence", "music_candidates", "salience"]
