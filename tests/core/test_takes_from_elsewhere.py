"""Issue 9: takes unlike our own -- travel, gentle movement, a standing start, Kinect-like capture,
other speed levels, another dancer, (issue 20) a dancer walking between holds -- and the cleaning
of noisy, gappy capture.

Run with ``-s`` to see the F per seed (``| scenario | speed | fps | F seeds 0/1/2 | mean |``).

Targets (defaults): key-pose F >= 0.95 on clean/misstep-like dances and >= 0.9 on fast ones, at
every speed level 0.5x-2x (F averaged over the seeds, and no seed below 0.85). ``other`` (a
deliberately different dancer, misstep-like, travelling) meets it at every level; ``minjerk``
(another generator) at 1x and 2x, short of it at 0.5x (0.915): see :data:`MINJERK_MEAN_F_MIN`.
"""

from __future__ import annotations

import numpy as np
import pytest

from dance_keypose.core import cleaning
from dance_keypose.core.evaluate import score_key_poses
from dance_keypose.core.keyposes import detect_key_poses
from dance_keypose.core.params import KeyPoseParams
from dance_keypose_synth import make_scenario
from dance_keypose_synth.variants import kinect_capture

SEEDS = (0, 1, 2)
SPEEDS = (0.5, 1.0, 2.0)
#: scenario -> (fps, least mean F over the seeds)
#: ``travel_holds`` (issue 20: walking between whole-body holds; its target F >= 0.9) 0.5x/1x/2x
#: 0.980/1.0/0.980 since a dip of the CM at a walking step is no stop; 0.817/0.943/0.943 before.
TARGETS = {"travel": (120.0, 0.95), "gentle": (120.0, 0.95), "standing": (120.0, 0.95),
           "kinect": (24.0, 0.95), "fast": (120.0, 0.9), "travel_holds": (120.0, 0.9)}
WORST_SEED_F_MIN = 0.85
#: Deliberately different dancers per speed level: least mean F over the seeds, the level measured
#: (``-s`` prints it), kept from getting worse; short of the 0.95 target where below it.
#: ``other`` (misstep-like, Mixamo names, travel, tremor), with the take-threshold rules (feet
#: relative to the dancer's path; criterion 2 also by the rise between stops and by a movement of
#: the body between them; a lasting stop (a hand's or the CM's) on its own beat only; the
#: body at rest as a whole at one instant of the beat's window, core/candidates.py): 0.5x 0.973
#: (0.96, 1.0, 0.96), 1x 0.987 (1.0, 1.0, 0.96), 2x 1.0; before the last three rules 0.915, 0.973,
#: 0.96; before any, 0.76, 0.85, 0.85.
OTHER_MEAN_F_MIN = {0.5: 0.97, 1.0: 0.98, 2.0: 0.99}
#: ``minjerk`` (another generator: one minimum-jerk movement between holds of 0.25-0.8 s, key
#: beats every 1-4 beats): 0.5x 0.964 (0.97, 0.92, 1.0), 1x 0.978 (1.0, 1.0, 0.93), 2x 0.968
#: (1.0, 1.0, 0.90), since the CM's lasting stop counts only on the beat nearest its candidate, as a
#: hand's (0.915, 0.989, 0.966 before: a minimum-jerk movement starts slowly, and the beat after a
#: hold found the CM still in the hold's stop, one barely moving joint group and the feet at rest);
#: before the last four rules 0.896, 0.907, 0.921; before any, 0.85, 0.76, 0.67.
MINJERK_MEAN_F_MIN = {0.5: 0.96, 1.0: 0.97, 2.0: 0.96}

def _f(sc, **params):
    res = detect_key_poses(sc.positions(), fps=sc.take.fps, beat_times_s=sc.beat_times_s,
                           params=KeyPoseParams(**params))
    tol = 0.25 * float(np.median(np.diff(sc.beat_times_s)))
    return score_key_poses(sc.key_pose_times_s, res.key_pose_times_s, tolerance_s=tol).f_measure, res


@pytest.mark.parametrize("speed", SPEEDS)
@pytest.mark.parametrize("name", list(TARGETS))
def test_takes_from_elsewhere_meet_the_targets(name, speed):
    fps, target = TARGETS[name]
    scores = [_f(make_scenario(name, seed=s, fps=fps, with_music=False, speed=speed))[0] for s in SEEDS]
    print(f"\n| {name} | {speed:g}x | {fps:g} fps | " + " / ".join(f"{f:.2f}" for f in scores)
          + f" | {np.mean(scores):.3f} |")
    assert np.mean(scores) >= target and min(scores) >= WORST_SEED_F_MIN, scores


def test_the_paper_settings_lose_the_travelling_and_gentle_dancers():
    """The known answers the defaults fix: world CM and 0.25/0.6 m/s find few of these holds."""
    for name in ("travel", "gentle"):
        sc = make_scenario(name, seed=0, with_music=False)
        paper, _ = _f(sc, cm_frame="world", thresholds="absolute")
        default, _ = _f(sc)
        assert paper <= 0.6 and default >= 0.9, (name, paper, default)


@pytest.mark.parametrize("speed", SPEEDS)
def test_another_dancer_with_mixamo_names_and_other_proportions(speed):
    sc = make_scenario("other", seed=0, with_music=False)
    assert sc.take.role_joints["hand_l"] == "mixamorig:LeftHand"
    assert "mixamorig:Hips" in sc.take.joint_names
    scores = [_f(make_scenario("other", seed=s, with_music=False, speed=speed))[0] for s in SEEDS]
    print(f"\n| other | {speed:g}x | 120 fps | " + " / ".join(f"{f:.2f}" for f in scores)
          + f" | {np.mean(scores):.3f} |")
    assert np.mean(scores) >= OTHER_MEAN_F_MIN[speed], scores


@pytest.mark.parametrize("speed", SPEEDS)
def test_a_minimum_jerk_dancer_from_another_generator(speed):
    sc = make_scenario("minjerk", seed=0, with_music=False, speed=speed)
    assert np.all(np.isin(sc.key_pose_times_s, sc.beat_times_s)) and 1 in np.diff(
        np.searchsorted(sc.beat_times_s, sc.key_pose_times_s))  # key beats 1-4 beats apart
    scores = [_f(make_scenario("minjerk", seed=s, with_music=False, speed=speed))[0] for s in SEEDS]
    print(f"\n| minjerk | {speed:g}x | 120 fps | " + " / ".join(f"{f:.2f}" for f in scores)
          + f" | {np.mean(scores):.3f} |")
    assert np.mean(scores) >= MINJERK_MEAN_F_MIN[speed], scores


def test_gentle_movement_peaks_below_the_papers_max_speed():
    sc = make_scenario("gentle", seed=0, with_music=False)
    _, res = _f(sc, cm_frame="world")
    assert res.thresholds["peak_mps/cm"] < 0.6  # criterion 2 with 0.6 m/s would merge the holds


def test_kinect_capture_is_reported_and_gaps_are_never_key_poses():
    sc = make_scenario("kinect", seed=1, fps=24.0, with_music=False)
    f, res = _f(sc)
    assert f >= 0.95
    gap = res.cleaning.gap_frames
    assert res.cleaning.gaps[0][0] == 0 and gap[:80].all()  # the untracked start
    assert not np.any(gap[res.key_pose_indices])
    assert res.cleaning.outliers and sum(res.cleaning.outliers.values()) > 0
    assert max(res.cleaning.sigma_s.values()) > KeyPoseParams().sigma_s  # jitter raised the smoothing
    assert any("untracked" in w for w in res.warnings) and any("outlier" in w for w in res.warnings)
    named = [w for w in res.warnings if "outlier" in w][0]
    assert all(f"{r} x{n}" in named for r, n in res.cleaning.outliers.items() if n), named  # which parts
    in_gap = [d for d in res.beats if gap[min(int(round(d.time_s * 24.0)), gap.size - 1)]]
    assert all(not d.key_pose for d in in_gap)
    assert res.thresholds["gap_frames"] == float(gap.sum())


def test_hampel_removes_jumps_and_keeps_the_motion():
    fps = 30.0
    t = np.arange(300) / fps
    clean_m = np.stack([np.sin(t), np.cos(1.3 * t), 0.1 * t], axis=1)
    noisy = clean_m.copy()
    noisy[[40, 41, 150, 220]] += [0.5, 0.0, 0.0]
    out, n = cleaning.hampel(noisy, fps=fps)
    assert n == 4 and np.max(np.abs(out - clean_m)) < 0.03  # the running median of a curve
    same, n0 = cleaning.hampel(clean_m, fps=fps)
    assert n0 == 0 and same is clean_m


def test_jitter_sets_the_smoothing():
    rng = np.random.default_rng(0)
    still = np.zeros((2000, 3)) + rng.normal(0, 0.02, (2000, 3))
    noise = cleaning.jitter_m(still)
    assert noise == pytest.approx(0.02, rel=0.1)
    sigma = cleaning.sigma_for_noise(noise, fps=24.0, base_sigma_s=0.05)
    assert 0.08 < sigma <= cleaning.MAX_SIGMA_S
    assert cleaning.sigma_for_noise(0.0005, fps=120.0, base_sigma_s=0.05) == 0.05


def test_short_dropouts_are_filled_and_long_ones_are_gaps():
    sc = make_scenario("clean", seed=0, fps=60.0, with_music=False, n_beats=16)
    pos = sc.take.positions()
    pos["hand_l"][100] = np.nan  # one dropped frame: filled
    pos["waist"][300:330] = 0.0  # half a second untracked: a gap
    res = detect_key_poses(pos, fps=60.0, beat_times_s=sc.beat_times_s)
    assert res.cleaning.gaps == ((300, 329),) and res.cleaning.filled == 1
    assert np.all(np.isfinite(np.concatenate(list(res.speeds.values()))))


def test_heavy_jitter_does_not_make_the_take_never_still():
    sc = make_scenario("clean", seed=2, fps=30.0, with_music=False)
    pos = kinect_capture(sc.take.positions(), fps=30.0, seed=2, jitter_m=(0.03, 0.03), gaps_s=())
    res = detect_key_poses(pos, fps=30.0, beat_times_s=sc.beat_times_s)
    tol = 0.25 * float(np.median(np.diff(sc.beat_times_s)))
    assert score_key_poses(sc.key_pose_times_s, res.key_pose_times_s, tolerance_s=tol).f_measure >= 0.9
