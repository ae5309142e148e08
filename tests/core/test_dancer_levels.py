"""The level question of the dancer's support (core/dancer_levels.py, issue 19): stops all on one parity of a
grid's beats make its half only about (k + 1) / 2 times as likely, stops on both parities rule the half out."""

from __future__ import annotations

import numpy as np
import pytest

from dance_keypose.core.dancer_levels import PRICE_PER_EVENT, event_terms, nearest_parity, parity_family

#: A grid of 16 beats, one a second.
BEATS = np.arange(16.0)
SPAN = (-0.5, 15.5)


def _family(times, *, subdivided=False):
    t = np.asarray(times, dtype=float)
    inside, on, half, p, n_eff = event_terms(t, np.ones(t.size), BEATS, SPAN, subdivided=subdivided)
    even = nearest_parity(t[inside], BEATS, np.arange(BEATS.size) % 2 == 0)
    return parity_family(on, half, p, n_eff, even, 0.5, PRICE_PER_EVENT[subdivided])


@pytest.mark.parametrize("k", [4, 6, 8])
def test_stops_on_one_parity_are_weak_evidence_of_the_half(k):
    """k stops on even beats: the halved grid (either phase) is about (k + 1) / 2 times as likely as the grid with
    an unknown preference for its even beats, not 2 ** k times."""
    fam = _family(2.0 * np.arange(k))
    assert fam.speaks and fam.even_half
    assert fam.half_odds == pytest.approx(np.log10((k + 1) / 2), abs=0.1)
    assert fam.half_odds < 0.5 * k * np.log10(2.0)


def test_stops_on_both_parities_rule_the_half_out():
    fam = _family(np.arange(8.0))
    assert fam.speaks and fam.half_odds < -1.5


def test_steps_on_the_half_beats_keep_the_grid_for_the_feet():
    """The feet may land on the half-beats: the halved grid keeps its own half-beats (the grid's odd beats), so
    steps on every beat are as well explained by it; only steps on the grid's half-beats rule it out."""
    beats_only = _family(np.arange(8.0), subdivided=True)
    assert beats_only.speaks and abs(beats_only.half_odds) < 0.5
    with_halves = _family(np.sort(np.r_[np.arange(8.0), np.arange(8.0) + 0.5]), subdivided=True)
    assert with_halves.speaks and with_halves.half_odds < -1.5


def test_events_nowhere_near_the_beats_say_nothing():
    fam = _family(np.arange(8.0) + 0.3)
    assert not fam.speaks
