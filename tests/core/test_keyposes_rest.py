"""Issue 9, take thresholds: a key pose is the body at rest at one instant of the beat's window, and
criterion 2 splits a part's minima when the body moved between them (core/candidates.py)."""

from __future__ import annotations

import numpy as np
import pytest

from dance_keypose.core.candidates import body_stopped, held_within, stop_candidates, stops_reaching
from dance_keypose.core.keyposes import detect_key_poses
from dance_keypose.core.params import KeyPoseParams
from tests.core.real_takes import REAL_RATE_MIN, real_take

RATE = 120.0


def _masks(n, **runs):
    """part -> (n,) bool, True on the given inclusive (start, end) sample runs."""
    out = {}
    for part in ("hand_l", "hand_r", "cm", "foot_l", "foot_r"):
        m = np.zeros(n, dtype=bool)
        for a, b in runs.get(part, ()):
            m[a:b + 1] = True
        out[part] = m
    return out


def test_the_body_rests_only_where_the_cm_and_two_components_rest_together():
    # beat at sample 60, window +-15: the left hand rests at 46-52, the feet and the CM at 66-74,
    # the right hand at 68-80: each part in the window, but the CM with two components only at 68-74
    m = _masks(120, hand_l=[(46, 52)], hand_r=[(68, 80)], cm=[(66, 74)], foot_l=[(0, 119)], foot_r=[(66, 74)])
    held = {p: m[p] for p in ("hand_l", "hand_r", "cm")}
    planted = {p: m[p] for p in ("foot_l", "foot_r")}
    rest = body_stopped(held, planted, min_components=2, with_cm=True)
    assert np.flatnonzero(rest).tolist() == list(range(68, 75))
    grid_s = np.arange(120) / RATE
    beat = np.array([60 / RATE])
    assert held_within(rest, grid_s, beat, 15 / RATE).tolist() == [True]  # 68 is within 60 +- 15
    assert held_within(rest, grid_s, beat, 7 / RATE).tolist() == [False]  # the window ends at 67
    # the left hand's rest (46-52) never counts: the right foot is not planted then; without the CM
    # (no_cm) the CM is not needed, with it a CM that never rests leaves no instant
    held["cm"] = np.zeros(120, dtype=bool)
    assert np.flatnonzero(body_stopped(held, planted, min_components=2, with_cm=False)).tolist() == list(range(68, 75))
    assert not body_stopped(held, planted, min_components=2, with_cm=True).any()
    held["cm"] = m["cm"]
    assert body_stopped(held, planted, min_components=3, with_cm=True).sum() == 0  # hand_l never joins


def test_criterion_2_splits_two_minima_when_the_body_moved_between_them():
    t = np.arange(180) / RATE
    # one part's speed: dips to 0.02 m/s at 0 and 1 s, only 0.2 m/s between (below max_speed)
    speed = 0.02 + 0.18 * np.sin(np.pi * t) ** 2
    kw = dict(min_speed_mps=0.1, max_speed_mps=0.6)
    one = stop_candidates(speed, **kw)
    assert one.size == 1  # the paper's criterion 2: no maximum above max_speed between them, one stop
    assert stop_candidates(speed, moved=np.zeros(180, dtype=bool), **kw).tolist() == one.tolist()
    moved = np.zeros(180, dtype=bool)
    moved[55:65] = True  # another part above its own max speed between the two dips
    two = stop_candidates(speed, moved=moved, **kw)
    assert two.size == 2 and two[0] < 55 < 65 < two[1]
    moved[:] = False
    moved[150:160] = True  # a movement after the second dip separates nothing
    assert stop_candidates(speed, moved=moved, **kw).tolist() == one.tolist()


def test_a_lasting_stop_counts_on_the_beat_nearest_its_candidate_only():
    beats = np.array([1.0, 1.5, 2.0, 2.5])
    # a stop from 0.95 to 1.9 s whose candidate is at 1.3 s: nearest beat 1.5 s; it reaches 1.0 and
    # 2.0 s too (windows +-0.125 s), but serves only its own beat
    assert stops_reaching(beats, 0.125, np.array([1.3]), np.array([0.95]), np.array([1.9])).tolist() == [
        False, True, False, False]
    # a stop at 2.1-2.2 s with its candidate at 2.15 s: nearest beat 2.0 s, within reach of 2.0 +- 0.125
    assert stops_reaching(beats, 0.125, np.array([2.15]), np.array([2.1]), np.array([2.2])).tolist() == [
        False, False, True, False]
    # a stop at 2.2-2.3 s, candidate 2.24 s: nearest beat 2.0 s, out of its reach (2.125 s): none
    assert not stops_reaching(beats, 0.125, np.array([2.24]), np.array([2.2]), np.array([2.3])).any()
    assert not stops_reaching(beats, 0.125, np.zeros(0), np.zeros(0), np.zeros(0)).any()
    assert stops_reaching(np.array([3.0]), 0.1, np.array([3.5]), np.array([2.95]), np.array([3.6])).tolist() == [True]


def test_stops_sharing_one_run_each_take_their_share():
    # a part below min speed (0.1 m/s) from 0 to 2 s, with dips at 0.5 and 1.5 s; another part moves
    # at 0.9-1.1 s: two stops, each placed in its share of the run, not both at the run's centre
    t = np.arange(240) / RATE
    speed = 0.05 - 0.04 * (np.exp(-0.5 * ((t - 0.5) / 0.1) ** 2) + np.exp(-0.5 * ((t - 1.5) / 0.1) ** 2))
    moved = (t >= 0.9) & (t <= 1.1)
    idx, a, b = stop_candidates(speed, min_speed_mps=0.1, max_speed_mps=0.6, min_rise_mps=0.1,
                                centre="stillness", moved=moved, extents=True)
    assert idx.size == 2 and abs(idx[0] / RATE - 0.5) < 0.05 and abs(idx[1] / RATE - 1.5) < 0.05
    assert (a.tolist(), b.tolist()) == ([0, int(np.flatnonzero(moved)[-1]) + 1], [int(np.flatnonzero(moved)[0]), 240])
    one = stop_candidates(speed, min_speed_mps=0.1, max_speed_mps=0.6, min_rise_mps=0.1, centre="stillness")
    assert one.size == 1 and abs(one[0] / RATE - 1.0) < 0.05  # without the movement: one stop, at the centre


def _take(n, fps, shift_s):
    """A dancer travelling with stops every 0.5 s, the hands swinging with stops ``shift_s`` earlier."""
    t = np.arange(n) / fps
    def x_of(tt):  # speed 1.2 sin^2(2 pi t): stops at 0, 0.5, 1.0 ... s
        return 1.2 * (tt / 2 - np.sin(4 * np.pi * tt) / (8 * np.pi))
    body = x_of(t)
    swing = 0.15 * (1 - np.cos(2 * np.pi * (t + shift_s)))  # the hands' own swing, stops shift_s early
    base = {"waist": (0, 0, 1.0), "hip_l": (-0.1, 0, 1.0), "hip_r": (0.1, 0, 1.0), "foot_l": (-0.1, 0, 0.05),
            "foot_r": (0.1, 0, 0.05), "hand_l": (-0.3, 0.2, 1.2), "hand_r": (0.3, 0.2, 1.2)}
    pos = {}
    for role, (x, y, z) in base.items():
        ys = y + (swing if role.startswith("hand") else 0.0)
        pos[role] = np.stack([body + x, np.broadcast_to(ys, (n,)), np.full(n, z)], axis=1)
    return pos


def test_parts_resting_at_different_moments_of_the_window_are_no_key_pose():
    fps, n = 120.0, 1200
    beats = np.arange(1, 19) * 0.5
    params = KeyPoseParams(cm_frame="world")  # take thresholds: the rest at one instant applies
    still = detect_key_poses(_take(n, fps, 0.0), fps=fps, beat_times_s=beats, params=params)
    assert np.allclose(still.key_pose_times_s, beats)  # every part rests on every beat
    apart = detect_key_poses(_take(n, fps, 0.1), fps=fps, beat_times_s=beats, params=params)
    # the hands rest 0.1 s before each beat, the body on it: within the 0.125 s window, never together
    assert apart.key_pose_times_s.size == 0
    assert all("never at one instant" in d.reason for d in apart.beats), {d.reason for d in apart.beats}
    paper = detect_key_poses(_take(n, fps, 0.1), fps=fps, beat_times_s=beats,
                             params=KeyPoseParams(cm_frame="world", thresholds="absolute"))
    assert np.allclose(paper.key_pose_times_s, beats)  # the paper's rule: each part within the window


#: Dance-with-Melody ``paper`` rows with the defaults (``tools/eval_real.py``): key poses per minute
#: and stillness (median whole-body speed at the key poses over the take's median), measured: the
#: waltz 8.6/min at 0.38 meets issue 9's target (6-90 per minute, <= 0.6); the cha-cha 8.3/min at
#: 0.64 misses it (README "Key poses on real takes"); before the body-at-rest rules 11.8/min at 0.67
#: and 8.6/min at 0.74. Each is kept from getting worse. Since a dip of the CM at a walking step is
#: no stop (issue 20: one foot lands while the other is down and the CM travels on over the window),
#: the cha-cha 7.1/min at 0.62 and the waltz 4.9/min at 0.29 (8.3/min at 0.64 and 7.3/min at 0.37
#: just before): the waltz's steps are no longer key poses, below issue 9's 6/min (``REAL_RATE_MIN``).
REAL_STILLNESS_MAX = {"DANCE_C_8": 0.65, "DANCE_W_14": 0.6}


@pytest.mark.parametrize("take", sorted(REAL_STILLNESS_MAX))
def test_dance_with_melody_key_poses_come_at_a_rate_and_stillness(take):
    tool, pos, n, beats = real_take(take)
    res = detect_key_poses(pos, fps=tool.MOTION_FPS, beat_times_s=beats)
    per_minute = res.key_pose_times_s.size / (n / tool.MOTION_FPS / 60.0)
    ratio, _median = tool.stillness(res)
    assert REAL_RATE_MIN[take] <= per_minute <= 90.0 and ratio <= REAL_STILLNESS_MAX[take], (per_minute, ratio)
    assert all(d.key_pose == (d.time_s in set(res.key_pose_times_s)) for d in res.beats)
