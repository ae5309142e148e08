"""Key-pose detection: candidates, refinement, modes, invariants and failure cases."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.signal import find_peaks

from dance_keypose.core.beats import track_beats
from dance_keypose.core.errors import InvalidInputError
from dance_keypose.core.evaluate import score_key_poses
from dance_keypose.core.keyposes import (
    BeatDecision,
    KeyPoseResult,
    detect_key_poses,
    foot_events,
    segments_from_keys,
    stop_candidates,
)
from dance_keypose.core.params import PARTS, STOP_MODES, KeyPoseParams
from dance_keypose_synth import make_scenario
from tests.core.real_takes import real_take

#: Frame rates of the invariance tests, friendly and not (NTSC, PAL, odd multiples of the grid).
FPS_LIST = (24.0, 25.0, 29.97, 30.0, 48.0, 50.0, 59.94, 60.0, 90.0, 100.0, 119.88, 200.0, 240.0)
#: No-music modes place a key pose at the median of candidate times on the analysis grid; across
#: frame rates a candidate may move by a grid sample or two (interpolation of the positions).
NO_MUSIC_TOLERANCE_S = 2.0 / 120.0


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
    cand = stop_candidates(speed, min_speed_mps=0.25, max_speed_mps=0.6)
    np.testing.assert_allclose(cand / fps, [1.0, 3.0], atol=0.02)
    # every candidate sits in a run below the threshold that holds a local minimum (find_peaks)
    minima, _ = find_peaks(-speed)
    for c in cand:
        lo = c - np.argmax(speed[c::-1] >= 0.25)
        hi = c + np.argmax(speed[c:] >= 0.25)
        assert np.any((minima > lo) & (minima < hi))
    # a larger max_speed merges the 1 s and 3 s stops into one
    merged = stop_candidates(speed, min_speed_mps=0.25, max_speed_mps=1.3)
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
    assert res.thresholds["min_speed_mps/cm"] < res.thresholds["max_speed_mps/cm"]
    assert res.thresholds["gap_frames"] == 0 and res.cleaning.gaps == ()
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


@pytest.mark.parametrize("name, seed", [("clean", 0), ("misstep", 0), ("fast", 0), ("fast", 1)])
@pytest.mark.parametrize("mode", ["paper", "no_cm"])
def test_fps_invariance_with_beats(scenarios, name, seed, mode):
    """The same beats are key poses at every frame rate (the analysis grid does not depend on fps)."""
    ref = set(np.round(_detect(scenarios(name, 120.0, seed), mode=mode).key_pose_times_s, 9))
    assert ref
    for fps in FPS_LIST:
        got = set(np.round(_detect(scenarios(name, fps, seed), mode=mode).key_pose_times_s, 9))
        assert got == ref, (fps, sorted(got ^ ref))


@pytest.mark.parametrize("mode", ["no_music", "speed_only"])
def test_no_music_modes_are_fps_invariant_within_two_grid_samples(scenarios, mode):
    ref = _detect(scenarios("fast", 120.0), mode=mode).key_pose_times_s
    assert ref.size
    for fps in FPS_LIST:
        got = _detect(scenarios("fast", fps), mode=mode).key_pose_times_s
        assert got.size == ref.size, (fps, got.size, ref.size)
        assert np.max(np.abs(got - ref)) <= NO_MUSIC_TOLERANCE_S + 1e-9, fps


def test_left_right_swap_gives_the_same_key_poses(scenarios):
    sc = scenarios("misstep")
    pos = sc.take.positions()
    swap = {(k[:-2] + ("_r" if k.endswith("_l") else "_l")) if k[-2:] in ("_l", "_r") else k: v
            for k, v in pos.items()}
    a = detect_key_poses(pos, fps=sc.take.fps, beat_times_s=sc.beat_times_s)
    b = detect_key_poses(swap, fps=sc.take.fps, beat_times_s=sc.beat_times_s)
    np.testing.assert_array_equal(a.key_pose_times_s, b.key_pose_times_s)


def test_take_thresholds_follow_the_scale_of_the_take(scenarios):
    """A dancer twice as large moves twice as fast: take thresholds double, the key poses stay."""
    sc = scenarios("clean")
    pos = sc.take.positions()
    big = {k: 2.0 * v for k, v in pos.items()}  # every speed doubles
    take = detect_key_poses(pos, fps=sc.take.fps, beat_times_s=sc.beat_times_s)
    take_big = detect_key_poses(big, fps=sc.take.fps, beat_times_s=sc.beat_times_s)
    for key in ("min_speed_mps/hand_l", "max_speed_mps/cm", "peak_mps/foot_r", "foot_length_m"):
        assert take_big.thresholds[key] == pytest.approx(2 * take.thresholds[key], rel=1e-6), key
    np.testing.assert_array_equal(take_big.key_pose_times_s, take.key_pose_times_s)
    absolute = detect_key_poses(big, fps=sc.take.fps, beat_times_s=sc.beat_times_s,
                                params=KeyPoseParams(thresholds="absolute"))
    assert absolute.thresholds["min_speed_mps/cm"] == KeyPoseParams().min_speed_mps
    assert absolute.thresholds["foot_length_m"] == KeyPoseParams().foot_length_m
    assert "peak_mps/cm" not in absolute.thresholds
    # the paper's thresholds on our dancer's median peaks (1.1-1.3 m/s): the take's are close to them
    assert 0.45 < take.thresholds["max_speed_mps"] < 0.75 and 0.18 < take.thresholds["min_speed_mps"] < 0.32


def test_tracked_beats_drive_the_full_method():
    sc = make_scenario("clean", seed=0, fps=60.0, sr=16000)
    tracked = track_beats(sc.samples, sr=sc.sr).beat_times_s
    res = detect_key_poses(sc.take.positions(), fps=sc.take.fps, beat_times_s=tracked)
    score = score_key_poses(sc.key_pose_times_s, res.key_pose_times_s, tolerance_s=_tolerance(sc))
    assert (score.correct, score.undetected, score.mis_detected) == (sc.key_pose_times_s.size, 0, 0), score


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


@pytest.mark.parametrize("mode", STOP_MODES)
def test_never_stopping_take_gives_an_empty_result_with_a_warning(mode):
    fps = 60.0
    res = detect_key_poses(_circling(fps=fps), fps=fps, beat_times_s=np.arange(0.5, 9.5, 0.7),
                           params=KeyPoseParams(mode=mode))
    assert res.key_pose_times_s.size == 0 and res.key_pose_indices.size == 0
    assert res.segments == ((0, 599),)
    assert any("never stops" in w for w in res.warnings)


def test_the_moves_mode_is_refused_by_the_stop_detector_and_runs_through_detect():
    """``detect_key_poses`` is the stop detector: ``moves`` there would silently run the stop rule."""
    from dance_keypose.core.detect import detect

    fps = 60.0
    beats = np.arange(0.5, 9.5, 0.7)
    with pytest.raises(InvalidInputError, match="core.detect.detect"):
        detect_key_poses(_circling(fps=fps), fps=fps, beat_times_s=beats, params=KeyPoseParams(mode="moves"))
    assert detect(_circling(fps=fps), fps=fps, beat_times_s=beats, params=KeyPoseParams(mode="moves")).mode == "moves"


def test_never_moving_take_gives_an_empty_result_with_a_warning():
    res = detect_key_poses(_still_pose(), fps=50.0, beat_times_s=[0.5, 1.2, 1.9, 2.6])
    assert res.key_pose_times_s.size == 0
    assert any("never moves" in w for w in res.warnings)
    assert not any(d.key_pose for d in res.beats)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(params=KeyPoseParams(mode="tango")), r"mode must be one of .*got 'tango'"),
        (
            dict(params=KeyPoseParams(min_speed_mps=0.7, max_speed_mps=0.6)),
            r"max_speed_mps \(0.6\) must exceed min_speed_mps \(0.7\)",
        ),
        (dict(params=KeyPoseParams(min_speed_mps=-1.0)), r"min_speed_mps is out of range: -1.0"),
        (dict(params=KeyPoseParams(window_fraction=0.0)), r"window_fraction is out of range: 0.0"),
        (
            dict(params=KeyPoseParams(min_components=4)),
            r"min_components is out of range: 4 \(moving components: hand_l, hand_r, feet\)",
        ),
        (dict(params=KeyPoseParams(min_components=0)), r"min_components is out of range: 0"),
        (dict(params=KeyPoseParams(min_components=2.5)), r"min_components must be a whole number .*got 2.5"),
        (
            dict(params=KeyPoseParams(thresholds="auto")),
            r"thresholds must be one of \('take', 'absolute'\), got 'auto'",
        ),
        (dict(params=KeyPoseParams(cm_frame="pelvis")), r"cm_frame must be one of \('path', 'world'\), got 'pelvis'"),
        (dict(params=KeyPoseParams(sigma_s="a")), r"KeyPoseParams.sigma_s must be a number, got 'a'"),
        (dict(params=KeyPoseParams(max_speed_mps=None)), r"KeyPoseParams.max_speed_mps must be a number, got None"),
        (dict(beat_times_s=np.ones((3, 2))), r"beat_times_s must be 1-D \(n_beats,\), got shape \(3, 2\)"),
        (dict(fps=1e-3), r"fps must be >= 1 frame per second"),
        (dict(params=KeyPoseParams(sigma_s=float("nan"))), r"sigma_s is out of range: nan"),
        (dict(beat_times_s=None), r"mode 'paper' refines with the music and needs beat_times_s"),
        (dict(beat_times_s=[1.0, 0.5]), r"beat_times_s must be strictly increasing"),
        (dict(beat_times_s=[0.5, np.nan]), r"beat_times_s contains NaN or inf"),
        (dict(fps=-30.0), r"fps must be a finite number > 0, got -30.0"),
    ],
)
def test_invalid_input_raises_naming_the_problem(kwargs, match):
    args = dict(fps=50.0, beat_times_s=[0.5, 1.0, 1.5], params=KeyPoseParams())
    args.update(kwargs)
    with pytest.raises(InvalidInputError, match=match):
        detect_key_poses(_still_pose(), **args)


def test_missing_role_untracked_and_inf_positions_raise():
    pos = _still_pose()
    del pos["foot_r"]
    with pytest.raises(InvalidInputError, match=r"required role\(s\) \['foot_r'\]"):
        detect_key_poses(pos, fps=50.0, beat_times_s=[0.5, 1.0])
    pos = _still_pose()
    pos["waist"][10] = np.inf
    with pytest.raises(InvalidInputError, match=r"positions\['waist'\] contains inf \(first at frame 10\)"):
        detect_key_poses(pos, fps=50.0, beat_times_s=[0.5, 1.0])
    pos = _still_pose()
    pos["waist"][1:] = np.nan  # one tracked frame: nothing to analyse
    with pytest.raises(InvalidInputError, match=r"the body is tracked in 1 of \d+ frames"):
        detect_key_poses(pos, fps=50.0, beat_times_s=[0.5, 1.0])
    pos = _still_pose()
    pos["foot_l"][:] = 0.0  # never tracked (a tracker's zeros)
    with pytest.raises(InvalidInputError, match=r"the body is tracked in 0 of"):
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
def test_real_takes_are_stiller_at_key_poses_than_at_random_times(take):
    """Real motion capture (no key-pose truth). The street-dance takes rarely stop as a whole on the
    beat, so the full method finds few key poses (a rate check only); the over-segmenting
    ``speed_only`` baseline finds many, and the body is stiller at them than at as many random
    times (seeded): its median whole-body speed lies below the 5th percentile of 500 draws."""
    tool, pos, n, beats = real_take(take)
    minutes = n / tool.MOTION_FPS / 60.0
    paper = detect_key_poses(pos, fps=tool.MOTION_FPS, beat_times_s=beats)
    assert "stand-ins" not in paper.cm_method
    assert paper.key_pose_times_s.size / minutes <= beats.size / minutes / 2  # at most every other beat
    res = detect_key_poses(pos, fps=tool.MOTION_FPS, params=KeyPoseParams(mode="speed_only"))
    assert res.key_pose_indices.size >= 5
    body_speed = np.mean([res.speeds[p] for p in PARTS], axis=0)
    at_keys = float(np.median(body_speed[res.key_pose_indices]))
    rng = np.random.default_rng(0)
    draws = [np.median(body_speed[rng.choice(n, res.key_pose_indices.size, replace=False)]) for _ in range(500)]
    assert at_keys < np.percentile(draws, 5), (at_keys, np.percentile(draws, [5, 50]))


# ------------------------------------------------------------ criterion 2 and the components
def _two_stop_speeds(fps, dip_s, bump_mps):
    """Hand/CM speed: a held stop at 1 s, a dip to 0.1 m/s at ``dip_s`` after a bump of only
    ``bump_mps`` (criterion 2 merges it when below max_speed), then fast motion and a stop at 3 s."""
    t = np.arange(0, 4, 1 / fps)
    speed = np.full(t.size, 1.2)
    speed -= 1.2 * np.exp(-0.5 * ((t - 1.0) / 0.12) ** 2)  # the real stop (0 m/s)
    speed -= 1.2 * np.exp(-0.5 * ((t - 3.0) / 0.12) ** 2)
    between = (t > 1.0) & (t < dip_s + 0.35)
    speed[between] = np.minimum(speed[between], bump_mps)  # no maximum above max_speed ...
    speed[between] -= (bump_mps - 0.1) * np.exp(-0.5 * ((t[between] - dip_s) / 0.05) ** 2)  # ... before the dip
    return t, np.clip(speed, 0, None)


def test_a_dip_merged_by_criterion_two_is_no_candidate():
    fps = 120.0
    t, speed = _two_stop_speeds(fps, dip_s=1.7, bump_mps=0.45)
    assert speed[int(1.7 * fps)] < 0.25  # the dip is below min_speed (criterion 1 alone would take it)
    cand = stop_candidates(speed, min_speed_mps=0.25, max_speed_mps=0.6) / fps
    np.testing.assert_allclose(cand, [1.0, 3.0], atol=0.02)
    _, fast_bump = _two_stop_speeds(fps, dip_s=1.7, bump_mps=0.9)  # a real maximum: the dip is a stop
    assert 3 == stop_candidates(fast_bump, min_speed_mps=0.25, max_speed_mps=0.6).size


def _plan_take(seed=0, **plan_kw):
    from dance_keypose_synth.dancer import DancePlan, dance
    from dance_keypose_synth.grid import beat_grid
    beats = beat_grid(tempo_bpm=85.0, n_beats=16, start_s=0.6)
    plan = DancePlan(beat_times_s=beats, key_beats=np.array([2, 5, 9, 12]), hold_s=0.42,
                     duration_s=float(beats[-1] + 0.7), **plan_kw)
    return beats, plan, dance(plan, fps=120.0, seed=seed)


def test_beat_on_a_merged_dip_is_not_a_key_pose():
    """The body stops at beat 5, creeps on slowly (peak 0.45 m/s: above min_speed, below
    max_speed) and holds again on beat 6. Criterion 2 merges the second hold into the stop at
    beat 5 (no maximum above max_speed since that candidate), so beat 6 is NOT a key pose."""
    beats, plan, take = _plan_take()
    fps = take.fps
    pos = take.positions()
    t = np.arange(take.n_frames) / fps
    b5, b6 = beats[5], beats[6]
    i5 = int(round((b5 + plan.hold_s / 2) * fps))  # end of the hold of beat 5
    span_t = b6 - t[i5]
    amp_m = 0.45 * 2 * span_t / np.pi  # peak speed 0.45 m/s
    creep = (t > t[i5]) & (t <= b6 + plan.hold_s / 2)
    r = np.clip((t[creep] - t[i5]) / span_t, 0, 1)
    prof = amp_m * 0.5 * (1 - np.cos(np.pi * r))[:, None]  # 0 -> amp, speed 0 at both ends
    out = {k: v.copy() for k, v in pos.items()}
    for k in out:
        extra = np.array([0.0, 0.0, 1.0]) if k.startswith("hand") else np.zeros(3)  # hands move in the body frame too
        out[k][creep] = pos[k][i5] + prof * (np.array([1.0, 0.0, 0.0]) + extra)
    res = detect_key_poses(out, fps=fps, beat_times_s=beats,
                           params=KeyPoseParams(thresholds="absolute", cm_frame="world"))
    i6 = int(round(b6 * fps))
    assert all(res.speeds[p][i6] < 0.25 for p in ("hand_l", "hand_r", "cm"))  # a dip rule would stop them
    peak = {p: res.speeds[p][i5 + 5:i6].max() for p in ("hand_l", "hand_r", "cm")}
    assert all(0.25 < v < 0.6 for v in peak.values()), peak
    assert res.beats[5].key_pose, res.beats[5]
    d6 = res.beats[6]
    assert not d6.key_pose and {"hand_l", "hand_r", "cm"} <= set(d6.not_stopped), d6


def test_only_feet_and_cm_stopping_is_not_a_key_pose():
    """Feet and CM still, both hands moving: one moving component (the feet), not two."""
    beats, plan, take = _plan_take(feet_stops={7: 0.42})
    res = detect_key_poses(take.positions(), fps=120.0, beat_times_s=beats)
    d = res.beats[7]
    assert {"foot_l", "foot_r", "cm"} <= set(d.stopped), d
    assert not ({"hand_l", "hand_r"} & set(d.stopped)), d
    assert d.components == ("feet",) and not d.key_pose
    assert d.reason == "1 moving component(s) stopped (feet), 2 needed"
    assert {round(float(x), 6) for x in res.key_pose_times_s} == {round(float(x), 6) for x in beats[plan.key_beats]}
    assert all(b.components for b in res.beats if b.key_pose)
    no_cm = detect_key_poses(take.positions(), fps=120.0, beat_times_s=beats, params=KeyPoseParams(mode="no_cm"))
    assert not no_cm.beats[7].key_pose


def test_speed_only_finds_a_stop_of_both_feet_with_one_hand():
    """Without music a stop of both feet can start a cluster: feet + one hand make two components."""
    from dance_keypose.core.candidates import coincidences

    grid_s = np.arange(0, 4, 1 / 120.0)
    planted = {p: (grid_s > 1.9) & (grid_s < 2.6) for p in ("foot_l", "foot_r")}
    cands = {"hand_l": np.array([2.05]), "hand_r": np.zeros(0), "cm": np.zeros(0),
             "foot_l": np.array([1.9, 2.6]), "foot_r": np.array([1.95, 2.6])}
    keys = coincidences(cands, planted, grid_s, False, 2, 0.15)
    assert keys.size == 1 and abs(keys[0] - 1.95) < 0.1
    assert coincidences(cands, planted, grid_s, False, 3, 0.15).size == 0


@pytest.mark.parametrize("n", [2, 3, 5])
def test_very_short_takes_keep_full_length_speeds(n):
    sc = make_scenario("clean", seed=0, fps=30.0, with_music=False, n_beats=8)
    pos = {k: v[:n] for k, v in sc.take.positions().items()}
    res = detect_key_poses(pos, fps=30.0, beat_times_s=[0.01, 0.05])
    assert all(s.shape == (n,) for s in res.speeds.values())
    assert res.thresholds["analysis_rate_hz"] == pytest.approx(120.0)
    for c in res.candidates.values():
        assert np.all((c >= 0) & (c <= (n - 1) / 30.0 + 1e-9))


def test_result_arrays_are_read_only(scenarios):
    res = _detect(scenarios("clean"))
    for arr in (res.key_pose_times_s, res.key_pose_indices, *res.speeds.values(), *res.candidates.values()):
        with pytest.raises(ValueError):
            arr[...] = 0
    with pytest.raises(TypeError):
        res.speeds["cm"] = np.zeros(3)
    with pytest.raises(TypeError):
        res.thresholds["min_speed_mps"] = 1.0


def test_take_rules_rise_stillness_centre_and_held_runs():
    """Criterion 2 by the rise, the stillness-centred candidate and a stop's whole run (take thresholds)."""
    from dance_keypose.core.candidates import held_runs

    fps = 100.0
    t = np.arange(0, 4, 1 / fps)
    # holds at 1 s and 2.5 s, a slow movement between (peak 0.4 m/s: below max_speed 0.6); the
    # first hold is approached slowly from 0.5 s (0.2 m/s, below min_speed 0.25)
    speed = np.where(t < 0.5, 1.0, 0.2)
    speed = np.where((t >= 0.8) & (t <= 1.2), 0.02, speed)
    speed = np.where((t > 1.2) & (t < 2.3), 0.4, speed)
    speed = np.where((t >= 2.3) & (t <= 2.7), 0.02, speed)
    speed = np.where(t > 2.7, 1.0, speed)
    paper = stop_candidates(speed, min_speed_mps=0.25, max_speed_mps=0.6) / fps
    np.testing.assert_allclose(paper, [0.85], atol=0.011)  # one stop, at the middle of the run 0.5-1.2 s
    take = stop_candidates(speed, min_speed_mps=0.25, max_speed_mps=0.6, min_rise_mps=0.25,
                           centre="stillness") / fps
    # two stops, each at the centre of its stillness: (30 * 0.05 * 0.645 + 41 * 0.23 * 1.0) / (30 * 0.05 + 41 * 0.23)
    np.testing.assert_allclose(take, [0.952, 2.5], atol=0.011)
    held = held_runs(speed, np.rint(take * fps).astype(int), min_speed_mps=0.25)
    assert held[int(0.6 * fps)] and held[int(2.6 * fps)] and not held[int(1.8 * fps)]
    assert not held_runs(speed, np.zeros(0, dtype=int), min_speed_mps=0.25).any()
