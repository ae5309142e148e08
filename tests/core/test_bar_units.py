"""Segments read as sequences of bars (core/bar_units.py): words, runs and compounds."""

from __future__ import annotations

import numpy as np

from dance_keypose.core.bar_units import bar_spans, read_segments, segment_runs


def test_bar_spans_cover_the_take_with_lead_in_and_rest():
    assert bar_spans(np.array([0.5, 1.5, 2.5]), fps=10.0, n_frames=30) == [(0, 4), (5, 14), (15, 24), (25, 29)]
    assert bar_spans(np.array([0.0, 1.0]), fps=10.0, n_frames=20) == [(0, 9), (10, 19)]  # no empty lead-in


def test_runs_count_a_repeated_bar_once_and_a_short_segment_takes_its_bar():
    bars = [(0, 9), (10, 19), (20, 29), (30, 39)]
    segs = [(0, 29), (30, 33), (34, 39)]
    runs = segment_runs(segs, bars, [0, 0, 1, 2])
    assert runs[0] == [(0, [0, 1]), (1, [2])]
    assert runs[1] == [(2, [3])]  # holds no bar's middle (34.5): the bar it overlaps most
    assert runs[2] == [(2, [3])]


def test_a_segment_made_of_two_other_moves_is_a_compound():
    # bars of 10 samples; moves: a = class 0 for 2 bars, b = class 1 for 1 bar, c = class 2
    bars = [(10 * i, 10 * i + 9) for i in range(9)]
    cls = [0, 0, 1, 0, 0, 1, 2, 0, 0]
    segs = [(0, 19), (20, 29), (30, 49), (50, 59), (60, 69), (70, 89)]
    r = read_segments(segs, bars, cls)
    assert [x.pieces for x in r] == [((0,),), ((1,),), ((0,),), ((1,),), ((2,),), ((0,),)]
    # a with b at the start merged: a is another segment's word, b a run no word covers -> a + b
    segs2 = [(0, 29), (30, 49), (50, 69), (70, 89)]
    r2 = read_segments(segs2, bars, cls)
    assert r2[0].compound and r2[0].pieces == ((0,), (1,)) and r2[0].spans == ((0, 19), (20, 29))
    assert r2[1].pieces == ((0,),) and not r2[1].compound
    # neither run of (1, 2) is another segment's word (only whole segments' words count): a move of its own
    assert r2[2].pieces == ((1, 2),) and r2[2].spans == ((50, 69),)
    assert r2[3].pieces == ((0,),)


def test_a_word_seen_twice_is_a_move_not_a_compound():
    bars = [(10 * i, 10 * i + 9) for i in range(6)]
    cls = [0, 1, 0, 1, 0, 1]
    segs = [(0, 19), (20, 39), (40, 49), (50, 59)]
    r = read_segments(segs, bars, cls)
    assert [x.pieces for x in r[:2]] == [((0, 1),), ((0, 1),)]
    assert not r[0].compound and r[0].spans == ((0, 19),)


def test_two_halves_of_a_move_danced_whole_elsewhere_take_its_word():
    # move (0, 1) three times; its third instance cut in two at its inner bar line
    bars = [(10 * i, 10 * i + 9) for i in range(8)]
    cls = [0, 1, 2, 0, 1, 2, 0, 1]
    segs = [(0, 19), (20, 29), (30, 49), (50, 59), (60, 69), (70, 79)]
    r = read_segments(segs, bars, cls)
    assert [x.pieces for x in r] == [((0, 1),), ((2,),), ((0, 1),), ((2,),), ((0, 1),), ((0, 1),)]
    assert r[4].spans == ((60, 69),) and not r[4].compound
    # seen whole only once elsewhere: the halves stay moves of their own (and the whole one reads as them)
    r2 = read_segments(segs[2:], bars, cls)
    assert [x.pieces for x in r2] == [((0,), (1,)), ((2,),), ((0,),), ((1,),)]


def test_the_edge_of_a_bar_owned_by_the_segment_before_is_named_as_its_move():
    # bars of 8 samples: classes a b a b a b; the second boundary falls 3 samples into bar 2
    # (whose middle, 19.5, lies in segment 1): samples 16..18 are bar 2's move, not segment 2's
    bars = [(8 * i, 8 * i + 7) for i in range(6)]
    cls = [0, 1, 0, 1, 0, 1]
    segs = [(0, 7), (8, 20), (21, 31), (32, 39), (40, 47)]
    r = read_segments(segs, bars, cls)
    # segment 1 holds bar 1 and bar 2's middle: the compound b + a; segment 2 starts inside bar 2
    assert r[1].pieces == ((1,), (0,)) and r[1].spans == ((8, 15), (16, 20))
    assert r[2].pieces == ((0,), (1,)) and r[2].spans == ((21, 23), (24, 31))
    # an edge shorter than MIN_EDGE_BAR of the bar (1 sample of 8) stays the segment's own move
    r2 = read_segments([(0, 15), (16, 24), (25, 47)], bars, cls)
    assert r2[1].pieces == ((0,),) and r2[1].spans == ((16, 24),)
    # the edge of a bar of the same move as the segment's end is no piece of its own
    r3 = read_segments([(0, 12), (13, 23), (24, 47)], bars, [0, 0, 0, 1, 1, 1])
    assert r3[1].pieces == ((0,),) and r3[1].spans == ((13, 23),)


def test_a_segment_of_mostly_unseen_bars_is_a_move_of_its_own_not_a_compound():
    # class 0 is a move seen twice; one long segment holds it and three bars seen nowhere else
    bars = [(10 * i, 10 * i + 9) for i in range(8)]
    cls = [0, 1, 2, 3, 0, 4, 0, 5]
    segs = [(0, 9), (10, 49), (50, 59), (60, 69), (70, 79)]  # words (0,), (1, 2, 3, 0), (4,), (0,), (5,)
    r = read_segments(segs, bars, cls)
    assert not r[1].compound and r[1].pieces == ((1, 2, 3, 0),)  # not 1+2+3+0: one known piece of four
    # one unseen bar beside a known move is still that move and a bar of its own
    r2 = read_segments([(0, 9), (10, 29), (30, 39), (40, 59), (60, 79)], bars, [0, 1, 0, 6, 6, 0, 7, 8])
    assert r2[1].compound and r2[1].pieces == ((1,), (0,))
