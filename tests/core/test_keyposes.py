"""Key-pose detection: candidates, refinement, modes, invariants and failure cases."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.signal import find_peaks

from dance_keypose.core.errors import InvalidInputError
from dance_keypose.core.evaluate import score_key_poses
from dance_keypose.core.keyposes import (BeatDecision, KeyPoseResult, detect_key_poses, foot_events,
                                         segments_from_keys, stop_candidates)
from dance_keypose.core.params import MODES, PARTS, KeyPoseParams
from dance_keypose.core.synth import make_scenario

FPS_LIST = (24.0, 30.0, 60.0, 120.0, 240.0)


@pytest.fixture(scope="module")
def scenarios():
    cache = {}

    def get(name, fps=120.0, seed=0):
        key = (name, fps, seed)
        if key not in cache:
            cache[key] = make_scenario(name, seed=seed, fps=fps, with_music=False)
        return cache[key]
    return get


def _detect(sc, **params):
    return detect_key_poses(sc.take.positions(), fps=sc.take.fps, beat_times_s=sc.beat_times_s,
                            params=KeyPoseParams(**params))


def _tolerance(sc):
    return 0.25 * float(np.median(np.diff(sc.beat_times_s)))


# ------------------------------------------------------------------------------ candidates
def test_stop_candidates_criteria_one_and_two():
    fps = 100.0
    t = np.arange(0, 6, 1 / fps)
    # dips at 1 s (deep) and 1.6 s (shallow, bump between only 0.4 m/s: same stop), 3 s (separate,
    # 1.2 m/s between), 4.5 s (minimum 0.3 m/s: above the threshold, no candidate)
    speed = np.full(t.size, 1.2)
    for c, depth, width in ((1.0, 1.2, 0.15), (1.6, 1.1, 0.15), (3.0, 1.19, 0.1), (4.5, 0.9, 0.1)):
        speed -= depth * np.exp(-0.5 * ((t - c) / width) ** 2)
    speed[(t > 1.0) & (t < 1.6)] = np.minimum(speed[(t > 1.0) & (t < 1.6)], 0.4)
    cand = stop_candidates(speed, fps=fps, min_speed_mps=0.25, max_speed_mps=0.6)
    np.testing.assert_allclose(cand / fps, [1.0, 3.0], atol=0.02)
    # every candidate sits in a run below the threshold that holds a local minimum (find_peaks)
    minima, _ = find_peaks(-speed)
    for c in cand:
        lo = c - np.argmax(speed[c::-1] >= 0.25)
        hi = c + np.argmax(speed[c:] >= 0.25)
        assert np.any((minima > lo) & (minima < hi))
    # a larger max_speed merges the 1 s and 3 s stops into one
    merged = stop_candidates(speed, fps=fps, min_speed_mps=0.25, max_speed_mps=1.3)
    assert merged.size == 1


def test_foot_events_area_threshold_and_planted():
    fps = 100.0
    t = np.arange(0, 4, 1 / fps)
    speed = 0.8 * np.exp(-0.5 * ((t - 1.0) / 0.1) ** 2) + 0.35 * np.exp(-0.5 * ((t - 3.0) / 0.05) ** 2)
    rises, decays, planted = foot_events(speed, fps=fps, min_speed_mps=0.25, foot_length_m=0.08)
    assert rises.size == 1 and decays.size == 1  # the second bump moves ~4 cm < foot_length
    assert 0.8 < rises[0] / fps < 1.0 < decays[0] / fps < 1.2
    assert planted[int(0.5 * fps)] and not planted[int(1.0 * fps)] and planted[int(3.0 * fps)]
    still = foot_events(np.zeros(50), fps=fps, min_speed_mps=0.25, foot_length_m=0.08)
    assert still[0].size == 0 and still[2].all()  # planted for the whole take


def test_segments_cover_the_take_and_end_at_key_poses():
    assert segments_from_keys(np.array([3, 7]), 10) == ((0, 3), (4, 7), (8, 9))
    assert segments_from_keys(np.array([9]), 10) == ((0, 9),)
    assert segments_from_keys(np.array([], dtype=int), 5) == ((0, 4),)


# ------------------------------------------------------------------------- the full method
@pytest.mark.parametrize("name", ["clean", "misstep", "fast", "drift"])
def test_paper_finds_the_true_key_poses(scenarios, name):
    sc = scenarios(name)
    res = _detect(sc)
    score = score_key_poses(sc.key_pose_times_s, res.key_pose_times_s, tolerance_s=_tolerance(sc))
    assert score.f_measure >= (0.9 if name == "fast" else 1.0), score
    assert isinstance(res, KeyPoseResult) and res.mode == "paper"
    assert set(res.speeds) == set(PARTS) and set(res.candidates) == set(PARTS)
    assert all(s.shape == (sc.take.n_frames,) for s in res.speeds.values())
    n = sc.take.n_frames
    assert res.segments[0][0] == 0 and res.segments[-1][1] == n - 1
    assert all(b[0] == a[1] + 1 for a, b in zip(res.segments, res.segments[1:]))
    assert [s[1] for s in res.segments[:-1]] == list(res.key_pose_indices)
    np.testing.assert_array_equal(res.key_pose_indices, np.rint(res.key_pose_times_s * sc.take.fps))
    assert len(res.beats) == sc.beat_times_s.size and all(isinstance(b, BeatDecision) for b in res.beats)
    assert res.cm_method.startswith("de Leva 1996") and "stand-ins" not in res.cm_method
    assert res.thresholds["min_speed_mps"] == KeyPoseParams().min_speed_mps
    assert res.warnings == ()


def test_beat_decisions_explain_the_misstep_false_stops(scenarios):
    sc = scenarios("misstep")
    paper = _detect(sc)
    no_cm = _detect(sc, mode="no_cm")
    truth = set(np.round(sc.key_pose_times_s, 6))
    rejected = [d for d, e in zip(paper.beats, no_cm.beats)
                if e.key_pose and not d.key_pose and round(d.time_s, 6) not in truth]
    assert len(rejected) >= 3  # no_cm takes them, the CM rule rejects them
    for d in rejected:
        assert d.reason == "the centre of mass did not stop" and "cm" in d.not_stopped
    # the planted false stops: both hands still in the body frame while the body travels on
    assert sum({"hand_l", "hand_r"} <= set(d.stopped) for d in rejected) >= 3
    keys = [d for d in paper.beats if d.key_pose]
    assert all("cm" in d.stopped and d.reason.startswith("CM and ") for d in keys)


@pytest.mark.parametrize("name", ["clean", "misstep", "fast"])
@pytest.mark.parametrize("mode", ["paper", "no_cm"])
def test_fps_invariance(scenarios, name, mode):
    ref = _detect(scenarios(name, 120.0), mode=mode).key_pose_times_s
    for fps in FPS_LIST:
        got = _detect(scenarios(name, fps), mode=mode).key_pose_times_s
        assert got.size == ref.size, (fps, got.size, ref.size)
        assert np.max(np.abs(got - ref)) <= 1.0 / min(fps, 120.0) + 1e-9, fps


def test_no_music_modes_are_nearly_fps_invariant(scenarios):
    sc_ref = scenarios("clean", 120.0)
    ref = _detect(sc_ref, mode="no_music").key_pose_times_s
    for fps in (30.0, 60.0):
        got = _detect(scenarios("clean", fps), mode="no_music").key_pose_times_s
        score = score_key_poses(ref, got, tolerance_s=2.0 / fps)
        assert score.f_measure >= 0.9, (fps, score)


def test_left_right_swap_gives_the_same_key_poses(scenarios):
    sc = scenarios("misstep")
    pos = sc.take.positions()
    swap = {(k[:-2] + ("_r" if k.endswith("_l") else "_l")) if k[-2:] in ("_l", "_r") else k: v
            for k, v in pos.items()}
    a = detect_key_poses(pos, fps=sc.take.fps, beat_times_s=sc.beat_times_s)
    b = detect_key_poses(swap, fps=sc.take.fps, beat_times_s=sc.beat_times_s)
    np.testing.assert_array_equal(a.key_pose_times_s, b.key_pose_times_s)


def test_auto_thresholds_follow_the_scale_of_the_take(scenarios):
    sc = scenarios("clean")
    pos = sc.take.positions()
    big = {k: 2.0 * v for k, v in pos.items()}  # a dancer twice as large: every speed doubles
    fixed = detect_key_poses(pos, fps=sc.take.fps, beat_times_s=sc.beat_times_s)
    auto = detect_key_poses(pos, fps=sc.take.fps, beat_times_s=sc.beat_times_s,
                            params=KeyPoseParams(auto_thresholds=True))
    auto_big = detect_key_poses(big, fps=sc.take.fps, beat_times_s=sc.beat_times_s,
                                params=KeyPoseParams(auto_thresholds=True))
    assert auto_big.thresholds["scale"] == pytest.approx(2 * auto.thresholds["scale"], rel=1e-9)
    assert auto_big.thresholds["foot_length_m"] == pytest.approx(2 * auto.thresholds["foot_length_m"])
    np.testing.assert_array_equal(auto_big.key_pose_times_s, auto.key_pose_times_s)
    score = score_key_poses(sc.key_pose_times_s, auto.key_pose_times_s, tolerance_s=_tolerance(sc))
    assert score.f_measure >= 0.9 and 0.7 < auto.thresholds["scale"] < 1.4
    assert fixed.thresholds["scale"] == 1.0
    assert fixed.thresholds["min_speed_mps/cm"] == KeyPoseParams().min_speed_mps


def test_tracked_beats_drive_the_full_method():
    beats_mod = pytest.importorskip("dance_keypose.core.beats", reason="beat tracker not written yet")
    pytest.importorskip("dance_keypose.core.synth.music", reason="synthetic music not written yet")
    sc = make_scenario("clean", seed=0, fps=60.0, sr=16000)
    tracked = beats_mod.track_beats(sc.samples, sr=sc.sr).beat_times_s
    res = detect_key_poses(sc.take.positions(), fps=sc.take.fps, beat_times_s=tracked)
    score = score_key_poses(sc.key_pose_times_s, res.key_pose_times_s, tolerance_s=_tolerance(sc))
    assert score.f_measure >= 0.9, score


# ---------------------------------------------------------------------------- failure cases
def _still_pose(n=200):
    sc = make_scenario("clean", seed=0, fps=50.0, with_music=False, n_beats=8)
    return {k: np.repeat(v[:1], n, axis=0) for k, v in sc.take.positions().items()}


def _circling(n=600, fps=60.0):
    """Every part circles at constant speed: the body never stops."""
    pos = _still_pose(n)
    t = np.arange(n) / fps
    ring = np.stack([np.cos(2 * t), np.sin(2 * t), 0 * t], axis=1) * 0.6  # 1.2 m/s
    hand_ring = np.stack([0 * t, np.cos(3 * t), np.sin(3 * t)], axis=1) * 0.3  # 0.9 m/s in the body frame
    out = {k: v + ring for k, v in pos.items()}
    out["hand_l"] = out["hand_l"] + hand_ring
    out["hand_r"] = out["hand_r"] - hand_ring
    return out


@pytest.mark.parametrize("mode", MODES)
def test_never_stopping_take_gives_an_empty_result_with_a_warning(mode):
    fps = 60.0
    res = detect_key_poses(_circling(fps=fps), fps=fps, beat_times_s=np.arange(0.5, 9.5, 0.7),
                           params=KeyPoseParams(mode=mode))
    assert res.key_pose_times_s.size == 0 and res.key_pose_indices.size == 0
    assert res.segments == ((0, 599),)
    assert any("never stops" in w for w in res.warnings)


def test_never_moving_take_gives_an_empty_result_with_a_warning():
    res = detect_key_poses(_still_pose(), fps=50.0, beat_times_s=[0.5, 1.2, 1.9, 2.6])
    assert res.key_pose_times_s.size == 0
    assert any("never moves" in w for w in res.warnings)
    assert not any(d.key_pose for d in res.beats)


@pytest.mark.parametrize("kwargs, match", [
    (dict(params=KeyPoseParams(mode="tango")), r"mode must be one of .*got 'tango'"),
    (dict(params=KeyPoseParams(min_speed_mps=0.7, max_speed_mps=0.6)), r"max_speed_mps \(0.6\) must exceed min_speed_mps \(0.7\)"),
    (dict(params=KeyPoseParams(min_speed_mps=-1.0)), r"min_speed_mps is out of range: -1.0"),
    (dict(params=KeyPoseParams(window_fraction=0.0)), r"window_fraction is out of range: 0.0"),
    (dict(params=KeyPoseParams(min_parts=5)), r"min_parts is out of range: 5"),
    (dict(params=KeyPoseParams(sigma_s=float("nan"))), r"sigma_s is out of range: nan"),
    (dict(beat_times_s=None), r"mode 'paper' refines with the music and needs beat_times_s"),
    (dict(beat_times_s=[1.0, 0.5]), r"beat_times_s must be strictly increasing"),
    (dict(beat_times_s=[0.5, np.nan]), r"beat_times_s contains NaN or inf"),
    (dict(fps=-30.0), r"fps must be a finite number > 0, got -30.0"),
])
def test_invalid_input_raises_naming_the_problem(kwargs, match):
    args = dict(fps=50.0, beat_times_s=[0.5, 1.0, 1.5], params=KeyPoseParams())
    args.update(kwargs)
    with pytest.raises(InvalidInputError, match=match):
        detect_key_poses(_still_pose(), **args)


def test_missing_role_and_nan_positions_raise():
    pos = _still_pose()
    del pos["foot_r"]
    with pytest.raises(InvalidInputError, match=r"required role\(s\) \['foot_r'\]"):
        detect_key_poses(pos, fps=50.0, beat_times_s=[0.5, 1.0])
    pos = _still_pose()
    pos["waist"][10] = np.nan
    with pytest.raises(InvalidInputError, match=r"positions\['waist'\] contains NaN"):
        detect_key_poses(pos, fps=50.0, beat_times_s=[0.5, 1.0])


def test_no_music_modes_need_no_beats_and_report_beats_when_given(scenarios):
    sc = scenarios("clean")
    res = detect_key_poses(sc.take.positions(), fps=sc.take.fps, params=KeyPoseParams(mode="no_music"))
    assert res.beats == () and res.key_pose_times_s.size > 0
    with_beats = _detect(sc, mode="no_music")
    np.testing.assert_array_equal(with_beats.key_pose_times_s, res.key_pose_times_s)
    assert all("ignores the music" in d.reason for d in with_beats.beats)


def test_result_is_frozen_and_progress_is_reported(scenarios):
    sc = scenarios("fast")
    seen = []
    res = detect_key_poses(sc.take.positions(), fps=sc.take.fps, beat_times_s=sc.beat_times_s,
                           progress=seen.append)
    assert seen == sorted(seen) and seen[-1] == 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.mode = "no_cm"


def test_beats_outside_the_take_are_never_key_poses(scenarios):
    sc = scenarios("clean")
    beats = np.concatenate([[-1.0], sc.beat_times_s, [sc.take.duration_s + 1.0]])
    res = detect_key_poses(sc.take.positions(), fps=sc.take.fps, beat_times_s=beats)
    assert not res.beats[0].key_pose and "outside the take" in res.beats[0].reason
    assert not res.beats[-1].key_pose and "outside the take" in res.beats[-1].reason
    np.testing.assert_array_equal(res.key_pose_times_s, _detect(sc).key_pose_times_s)


@pytest.mark.parametrize("take", ["DANCE_C_8", "DANCE_W_14"])
def test_real_takes_give_plausible_key_poses(take):
    """Real motion capture (no key-pose truth): a plausible rate, and stiller than usual at key poses."""
    import importlib.util

    from tests.conftest import ROOT, shared_data

    folder = shared_data("dance", take)
    pytest.importorskip("dance_keypose.core.beats", reason="beat tracker not written yet")
    spec = importlib.util.spec_from_file_location("eval_dance", ROOT / "tools" / "eval_dance.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    pos, offset_s, n = tool.load_take(folder)
    beats, _ = tool.beats_for(folder, offset_s, n / tool.MOTION_FPS)
    res = detect_key_poses(pos, fps=tool.MOTION_FPS, beat_times_s=beats)
    per_minute = res.key_pose_times_s.size / (n / tool.MOTION_FPS / 60.0)
    assert 5.0 <= per_minute <= 90.0, per_minute
    still = tool.stillness(res, beats)
    assert still["key_ratio_median"] < 0.8 < still["other_beats_ratio_median"], still
    assert "stand-ins" not in res.cm_method
