"""Two performances compared bar by bar (core/compare.py) on two synthetic dancers of one choreography."""

import numpy as np
import pytest

from dance_keypose.core.compare import Performance, compare
from dance_keypose.core.errors import InvalidInputError
from dance_keypose_synth.ballroom import make_ballroom_pair


def _perf(sc):
    return Performance(sc.take.positions(), sc.take.fps, sc.plan.beat_times_s, sc.plan.beat_in_bar)


def _flags_over(c, plan, note):
    beats, starts = plan.beat_times_s, plan.move_start_beats
    i = plan.dancer_notes.index(note)
    t0, t1 = beats[starts[i]], beats[starts[i + 1]]
    return [f for (_, j), f in zip(c.pairs, c.flags) if min(t1, c.bars_b[j][1]) - max(t0, c.bars_b[j][0]) > 0]


def test_a_take_against_itself_is_aligned_bar_for_bar_with_nothing_flagged():
    a, _ = make_ballroom_pair("ballroom_tango", seed=0)
    c = compare(_perf(a), _perf(a))
    n = len(c.bars_a)
    np.testing.assert_array_equal(c.pairs, np.column_stack([np.arange(n), np.arange(n)]))
    np.testing.assert_allclose(c.distance, 0.0, atol=1e-9)
    np.testing.assert_allclose(c.lag_beats, 0.0)
    np.testing.assert_allclose(c.amplitude, 1.0)
    assert c.flags == ("",) * n


def test_the_second_dancer_is_found_late_and_different_where_the_choreography_says():
    a, b = make_ballroom_pair("ballroom_tango", seed=0)
    c = compare(_perf(a), _perf(b))
    assert len(c.pairs) == len(c.bars_a) == len(c.bars_b)  # one choreography: bar for bar
    assert any("late" in f.split() for f in _flags_over(c, b.plan, "late"))
    assert any("different" in f.split() for f in _flags_over(c, b.plan, "different"))
    assert any("larger" in f.split() for f in _flags_over(c, b.plan, "larger"))
    assert c.as_dict()["bars"][0]["a"] == 0


def test_too_few_bars_are_refused():
    a, _ = make_ballroom_pair("ballroom_tango", seed=0)
    p = _perf(a)
    short = Performance(p.positions, p.fps, p.beat_times_s[:5], p.beat_in_bar[:5])
    with pytest.raises(InvalidInputError, match="two whole bars"):
        compare(short, p)
