"""The ``moves`` mode (core/moves.py): boundaries of flowing dances at the true move starts."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from dance_keypose.core import moves as moves_module
from dance_keypose.core.errors import InvalidInputError
from dance_keypose.core.move_params import MoveParams
from dance_keypose.core.moves import analyse_moves, beat_ssm, detect_moves, foote_novelty, speed_dip
from dance_keypose_synth import make_scenario


def _hits(est, ref, tol):
    return sum(np.min(np.abs(np.asarray(est) - r)) <= tol for r in ref) if len(est) else 0


def test_foote_novelty_peaks_where_the_blocks_change():
    labels = np.repeat([0, 1, 0, 2], [6, 8, 5, 7])  # blocks start at 6, 14, 19
    ssm = (labels[:, None] == labels[None, :]).astype(float)
    for half in (2, 4):
        nov = foote_novelty(ssm, half)
        top = np.sort(np.argsort(nov)[-3:])
        np.testing.assert_array_equal(top, [6, 14, 19])
        assert nov[10] == pytest.approx(0.0) and nov[0] == 0.0
        assert nov[6] == pytest.approx(2.0)  # within past 1 + within future 1 - 2 * across 0


def test_speed_dip_is_relative_to_the_surrounding_beats():
    speed = np.array([1.0, 1.0, 0.25, 1.0, 1.0, 2.0, 1.0])
    dip = speed_dip(speed, 2)
    assert dip[2] == pytest.approx(0.75)
    assert dip[5] == pytest.approx(-1.0)
    assert dip[0] == pytest.approx(1 - 1 / 0.625)  # around: 1.0 and 0.25 (median 0.625)
    assert dip[1] == pytest.approx(0.0)


@pytest.mark.parametrize("name", ["flow", "flow_salsa", "flow_mixed"])
def test_boundaries_are_the_true_move_starts(name):
    sc = make_scenario(name, seed=0, with_music=False)
    plan = sc.plan
    res = detect_moves(sc.take.positions(), fps=sc.take.fps, beat_times_s=plan.beat_times_s,
                       beat_in_bar=plan.beat_in_bar)
    iv = float(np.median(np.diff(plan.beat_times_s)))
    ref = plan.boundary_times_s[1:-1]  # the move starts inside the take's moves
    est = res.key_pose_times_s
    inside = est[(est > plan.boundary_times_s[0] + iv / 2) & (est < plan.boundary_times_s[-1] - iv / 2)]
    hits = _hits(inside, ref, iv / 4)
    assert hits >= 0.9 * len(ref)
    assert len(inside) <= len(ref) + 1
    # boundaries are beats, and key poses are the boundaries' samples
    assert all(np.min(np.abs(plan.beat_times_s - t)) < 1e-9 for t in est)
    np.testing.assert_array_equal(res.key_pose_indices, np.rint(est * sc.take.fps).astype(int))


def test_result_has_a_reason_per_beat_and_segments_cover_the_take():
    sc = make_scenario("flow", seed=1, with_music=False)
    plan = sc.plan
    beats = np.concatenate([plan.beat_times_s, [sc.take.duration_s + 1.0]])  # one beat past the end
    bib = np.concatenate([plan.beat_in_bar, [1]])
    res = detect_moves(sc.take.positions(), fps=sc.take.fps, beat_times_s=beats, beat_in_bar=bib)
    assert res.mode == "moves"
    assert len(res.beats) == beats.size
    assert "outside the take" in res.beats[-1].reason and not res.beats[-1].key_pose
    for d in res.beats[:-1]:
        assert "novelty" in d.reason and "dip depth" in d.reason and "bar position" in d.reason
    assert [d.time_s for d in res.beats if d.key_pose] == pytest.approx(list(res.key_pose_times_s))
    assert res.segments[0][0] == 0 and res.segments[-1][1] == sc.take.n_frames - 1
    assert all(b[0] == a[1] + 1 for a, b in zip(res.segments[:-1], res.segments[1:]))
    assert set(res.speeds) == {"hand_l", "hand_r", "foot_l", "foot_r", "cm"}
    assert res.speeds["cm"].shape == (sc.take.n_frames,)


def test_bar_lines_add_their_weight_to_the_score():
    sc = make_scenario("flow_waltz", seed=0, with_music=False)
    plan = sc.plan
    pos = sc.take.positions()
    with_bar = analyse_moves(pos, fps=sc.take.fps, beat_times_s=plan.beat_times_s, beat_in_bar=plan.beat_in_bar)
    without = analyse_moves(pos, fps=sc.take.fps, beat_times_s=plan.beat_times_s,
                            params=replace(MoveParams(), motion_bars=False))
    assert with_bar.bar_source == "music" and with_bar.bar_confidence == 1.0
    assert without.bar_source == "none"
    np.testing.assert_allclose(with_bar.score - with_bar.novelty, MoveParams().bar_weight * (plan.beat_in_bar == 1))
    np.testing.assert_allclose(without.score, without.novelty)
    res = detect_moves(
        pos, fps=sc.take.fps, beat_times_s=plan.beat_times_s, params=replace(MoveParams(), motion_bars=False)
    )
    assert "meter unknown" in res.beats[3].reason


def test_without_the_meter_the_bars_come_from_the_motion():
    """The waltz's moves start on its bar lines (3 beats): the novelty's peaks find them."""
    sc = make_scenario("flow_waltz", seed=0, with_music=False)
    plan = sc.plan
    pos = sc.take.positions()
    an = analyse_moves(pos, fps=sc.take.fps, beat_times_s=plan.beat_times_s)
    assert an.bar_source == "motion" and an.bar_confidence > 0.5
    np.testing.assert_array_equal(an.bar_position, plan.beat_in_bar)  # meter 3, the true downbeats
    np.testing.assert_allclose(
        an.score - an.novelty, MoveParams().bar_weight * an.bar_confidence * (plan.beat_in_bar == 1)
    )
    # a music meter less sure than the motion gives way to it; a sure one is kept
    wrong = (plan.beat_in_bar % 3) + 1  # downbeats one beat early
    unsure = analyse_moves(
        pos, fps=sc.take.fps, beat_times_s=plan.beat_times_s, beat_in_bar=wrong, meter_confidence=0.2
    )
    assert unsure.bar_source == "motion"
    np.testing.assert_array_equal(unsure.bar_position, plan.beat_in_bar)
    sure = analyse_moves(pos, fps=sc.take.fps, beat_times_s=plan.beat_times_s, beat_in_bar=wrong)
    assert sure.bar_source == "music"
    np.testing.assert_array_equal(sure.bar_position, wrong)
    res = detect_moves(pos, fps=sc.take.fps, beat_times_s=plan.beat_times_s)
    assert "bars from the motion" in [d for d in res.beats if d.key_pose][0].reason


def test_the_same_moves_at_another_frame_rate():
    a = make_scenario("flow", seed=2, with_music=False)
    b = make_scenario("flow", seed=2, fps=50.0, with_music=False)
    ra = detect_moves(a.take.positions(), fps=120.0, beat_times_s=a.plan.beat_times_s, beat_in_bar=a.plan.beat_in_bar)
    rb = detect_moves(b.take.positions(), fps=50.0, beat_times_s=b.plan.beat_times_s, beat_in_bar=b.plan.beat_in_bar)
    np.testing.assert_allclose(ra.key_pose_times_s, rb.key_pose_times_s)


def test_bad_input_is_refused():
    sc = make_scenario("flow", seed=0, with_music=False)
    pos, fps = sc.take.positions(), sc.take.fps
    beats = sc.plan.beat_times_s
    with pytest.raises(InvalidInputError, match="needs beat_times_s"):
        detect_moves(pos, fps=fps, beat_times_s=None)
    with pytest.raises(InvalidInputError, match="increasing"):
        detect_moves(pos, fps=fps, beat_times_s=beats[::-1])
    with pytest.raises(InvalidInputError, match="one entry per beat"):
        detect_moves(pos, fps=fps, beat_times_s=beats, beat_in_bar=[1, 2])
    with pytest.raises(InvalidInputError, match=">= 1"):
        detect_moves(pos, fps=fps, beat_times_s=beats, params=replace(MoveParams(), kernel_beats=(0,)))
    with pytest.raises(InvalidInputError, match="meter_confidence"):
        detect_moves(pos, fps=fps, beat_times_s=beats, beat_in_bar=sc.plan.beat_in_bar, meter_confidence=float("nan"))
    few = detect_moves(pos, fps=fps, beat_times_s=beats[:3])
    assert few.key_pose_times_s.size == 0 and "only 3 beat" in few.warnings[0]


def test_a_move_longer_than_four_bars_is_cut_at_its_best_beat():
    from dance_keypose.core.moves import split_long_moves

    score = np.zeros(40)
    score[[13, 22]] = (2.0, 1.5)
    # boundaries at 2 and 38: 36 beats apart; at most 16 -> cut at 13 (best), then 13..38 (25) at 22
    assert split_long_moves(score, np.array([2, 38]), longest=16, shortest=2).tolist() == [2, 13, 22, 38]
    assert split_long_moves(score, np.array([2, 10]), longest=16, shortest=2).tolist() == [2, 10]


def test_with_the_meter_the_kernels_are_a_bar_and_two():
    from dance_keypose.core.novelty import robust_z

    sc = make_scenario("flow_waltz", seed=0, with_music=False)
    plan = sc.plan
    an = analyse_moves(sc.take.positions(), fps=sc.take.fps, beat_times_s=plan.beat_times_s,
                       beat_in_bar=plan.beat_in_bar)
    want = np.mean([robust_z(foote_novelty(an.ssm, k)) for k in (3, 6)], axis=0)  # 3/4: one bar, two bars
    want[0] = min(want[0], 0.0)
    np.testing.assert_allclose(an.novelty, want)


@pytest.mark.parametrize("n", [4, 37, 301])
def test_beat_ssm_is_the_whole_matrix_formula_whatever_the_blocks(n, monkeypatch):
    from scipy.spatial.distance import cdist

    f = np.random.default_rng(n).normal(size=(n, 23))
    d = cdist(f, f)
    whole = np.exp(-0.5 * (d / np.median(d[np.triu_indices(n, 1)])) ** 2)
    for cells in (1, 100, 1 << 22):  # one row, a few rows, all at once
        monkeypatch.setattr(moves_module, "SSM_BLOCK_CELLS", cells)
        assert np.array_equal(beat_ssm(f), whole)
