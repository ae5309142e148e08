"""How candidate grids relate (core/grid_levels.py): the same beats from two trackers counted once, a half-tempo
grid inheriting its parent's phase, and a 3:2 rival's bars (issue 19)."""

from __future__ import annotations

import numpy as np
import pytest

from dance_keypose.core.grid_choice import MusicEvidence, choose, music_candidates
from dance_keypose.core.grid_levels import candidate_grids, level_terms, nested_in, same_beats

FPS = 100.0


def _onsets(n: int, hits, low_hits=()) -> MusicEvidence:
    """Evidence with unit onsets at frames ``hits`` (whole spectrum) and ``low_hits`` (the low band too)."""
    rng = np.random.default_rng(0)
    d = 0.02 * rng.random(n)
    low = 0.02 * rng.random(n)
    for f in hits:
        d[int(round(f))] += 1.0
    for f in low_hits:
        d[int(round(f))] += 1.0
        low[int(round(f))] += 1.0
    return MusicEvidence(onset=d, fps=FPS, low=low)


def test_same_beats_allows_timing_within_a_beat_not_other_beats():
    g = np.arange(10, 2000, 50.0)
    jitter = g + np.random.default_rng(1).uniform(-8, 8, g.size)  # within a quarter beat (12.5 frames)
    assert same_beats(g, jitter) and same_beats(jitter, g)
    double = np.sort(np.concatenate([g, g[:-1] + 25.0]))
    assert nested_in(g, double) and not nested_in(double, g) and not same_beats(g, double)
    assert not same_beats(g, g + 25.0)  # half a beat on: the other beats
    longer = np.arange(10, 2600, 50.0)  # 30 % more beats where the first grid has none: the same where both are
    assert nested_in(g, longer) and not nested_in(longer, g) and same_beats(g, longer)
    assert not same_beats(g[:20], g[25:])  # no time in common


def test_a_second_trackers_grids_are_named_and_its_duplicates_left_out():
    ev = _onsets(3000, np.arange(20, 2980, 40.0))
    beats = np.arange(20, 2980, 40.0)
    alone, none = candidate_grids((("", beats),), ev, (20.0, 400.0), True)
    same, hidden = candidate_grids((("", beats), ("mel", beats + 3.0)), ev, (20.0, 400.0), True)
    assert [lv for lv, _, _ in same] == [lv for lv, _, _ in alone] and not none and not hidden  # nothing added
    other = np.arange(20, 2980, 60.0)  # 100 BPM against 150 BPM: another grid
    both, hidden = candidate_grids((("", beats), ("mel", other)), ev, (20.0, 400.0), True)
    added = [lv for lv, _, _ in both[len(alone):]]
    assert added and all(lv.startswith("mel ") for lv in added) and "mel tracker" in added
    assert "mel x2" in added  # every 30 frames: not the first tracker's x2 (every 20)
    assert all(lv.startswith("mel ") for lv, _, _ in hidden)  # only the second tracker's grids are ever hidden


def test_a_hidden_duplicate_still_gives_its_tracker_its_slower_level():
    """Two trackers at the same tempo, half a beat apart over the second half of the piece: the second's
    half-tempo grid on the first half equals the first's, so it is hidden, and its tracker keeps it as its
    slower level (scored with its own neighbours, as the first tracker is)."""
    hits = np.arange(25, 3000, 50.0)
    ev = _onsets(3050, hits)
    second = np.where(hits < 1500, hits, hits + 25.0)[:-1]
    offered, hidden = candidate_grids((("", hits), ("mel", second)), ev, (20.0, 400.0), True)
    terms = level_terms(ev, offered, hidden)
    assert len(terms) == len(offered)
    i = [lv for lv, _, _ in offered].index("mel tracker")
    assert hidden and any(np.array_equal(g, s) for g, _ in terms[i].slower for _, s, _ in hidden)


def test_a_half_tempo_grid_inherits_its_parents_wrong_phase():
    """Onsets on every 50th frame: the grid half a beat off has the worse phase, and so has every other beat of
    it (the x1/2 levels of the shifted grid are every other beat of a wrong phase)."""
    hits = np.arange(25, 3000, 50.0)
    ev = _onsets(3050, hits, low_hits=hits)
    off = hits + 25.0
    half_off = off[:-1][0::2]
    grids = [("tracker", hits, 120.0), ("shifted", off[:-1], 120.0), ("x1/2", half_off, 60.0)]
    terms = level_terms(ev, grids)
    assert terms[0].phase == pytest.approx(0.0) and terms[1].phase < -3.0
    alone = level_terms(ev, [("x1/2", half_off, 60.0)])[0].phase  # the only grid of its tempo: no loss of its own
    assert terms[2].phase < alone - 3.0  # inherited from the shifted grid it is every other beat of


def test_a_3_2_rival_the_accents_favour_takes_away_the_bars_that_restate_it():
    """Kicks (low band) on every beat of 150 BPM (every 40 frames) and hats on every 60 frames (100 BPM, a
    3:2 rival): the 100 BPM grid's beats that are not kicks are hats, so the low band's accents favour the kick
    grid; the 100 BPM grid's even bars (downbeats on the kicks it shares) are no candidates, and its phase
    term carries the dispute. The decision is the kick grid."""
    n = 4800
    kicks, hats = np.arange(20, n - 40, 40.0), np.arange(20, n - 60, 60.0)
    ev = _onsets(n, [h for h in hats if h % 120 != 20], low_hits=kicks)
    terms = level_terms(ev, [("tracker", kicks, 150.0), ("mel tracker", hats, 100.0)])
    assert len(terms[1].rivals) == 1 and not terms[0].rivals
    assert terms[1].phase < -1.0
    cands = music_candidates(ev, kicks, levels=False, more=(("mel", hats),))
    rival_bars = [c for c in cands if c.level == "mel tracker" and c.meter in (2, 4)]
    assert all(c.beat_in_bar is not None and not np.isin(
        np.round(c.times_s[c.beat_in_bar == 1] * FPS - 0.5), kicks).all() for c in rival_bars)
    assert choose(cands).chosen.level in ("tracker", "shifted") and choose(cands).chosen.tempo_bpm == pytest.approx(
        150.0, rel=0.01)
