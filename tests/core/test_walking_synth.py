"""The dancer who walks between whole-body holds (``travel_holds``, dance_keypose_synth/walking.py)."""

from __future__ import annotations

import numpy as np
import pytest

from dance_keypose.core.body import body_frame, to_local
from dance_keypose_synth import make_scenario
from dance_keypose_synth.walking import ANKLE_Z_M, N_HOLDS, TRAVEL_M

FPS = 120.0


def _speed(track, fps=FPS):
    return np.linalg.norm(np.gradient(track, axis=0), axis=1) * fps


@pytest.fixture(scope="module")
def walker():
    return make_scenario("travel_holds", seed=3, fps=FPS, with_music=False)


def test_eight_holds_on_beats_and_metres_of_travel(walker):
    sc = walker
    assert sc.key_pose_times_s.size == N_HOLDS and np.all(np.isin(sc.key_pose_times_s, sc.beat_times_s))
    waist = sc.positions()["waist"][::12, :2]  # 10 Hz: the path, not the sway
    travelled = np.sum(np.linalg.norm(np.diff(waist, axis=0), axis=1))
    assert TRAVEL_M[0] - 0.3 <= travelled <= TRAVEL_M[1] + 0.5, travelled


def _moved(track, i, half=12):
    """Displacement (m) over the 0.2 s around sample ``i``."""
    return float(np.linalg.norm(track[i + half] - track[i - half]))


def test_the_whole_body_holds_still_at_the_holds(walker):
    pos = walker.positions()
    rot = body_frame(pos["waist"], pos["hip_l"], pos["hip_r"])
    local = {r: to_local(pos[r], pos["waist"], rot) for r in ("hand_l", "hand_r")}
    for t in walker.key_pose_times_s:
        i = int(round(t * FPS))
        assert _moved(pos["waist"], i) < 0.006 and max(_moved(h, i) for h in local.values()) < 0.01, t
        assert max(_moved(pos[f], i) for f in ("foot_l", "foot_r")) < 0.004, t
        assert abs(pos["foot_l"][i, 2] - ANKLE_Z_M) < 0.01 and abs(pos["foot_r"][i, 2] - ANKLE_Z_M) < 0.01


def test_between_holds_the_feet_plant_in_turn_while_the_body_moves_on(walker):
    pos = walker.positions()
    moving = {f: _speed(pos[f]) > 0.2 for f in ("foot_l", "foot_r")}
    waist = _speed(pos["waist"])
    keys = walker.key_pose_times_s
    for a, b in zip(keys[:-1], keys[1:]):
        span = slice(int(round(a * FPS)) + 60, int(round(b * FPS)) - 60)
        assert moving["foot_l"][span].any() and moving["foot_r"][span].any()  # both feet step
        assert not np.any(moving["foot_l"][span] & moving["foot_r"][span])  # never both at once
        assert np.median(waist[span]) > 0.1  # the body travels on between the steps


def test_the_same_seed_gives_the_same_walk_and_seeds_vary():
    a = make_scenario("travel_holds", seed=1, fps=60.0, with_music=False)
    b = make_scenario("travel_holds", seed=1, fps=60.0, with_music=False)
    np.testing.assert_array_equal(a.take.root_positions_m, b.take.root_positions_m)
    np.testing.assert_array_equal(a.take.rotations_euler_deg, b.take.rotations_euler_deg)
    c = make_scenario("travel_holds", seed=2, fps=60.0, with_music=False)
    assert a.tempo_bpm != c.tempo_bpm and not np.array_equal(a.key_pose_times_s, c.key_pose_times_s)


def test_the_legs_reach_the_floor_knees_forward(walker):
    index = {n: i for i, n in enumerate(walker.take.joint_names)}
    knees = walker.take.rotations_euler_deg[:, [index["LeftLeg"], index["RightLeg"]], 1]  # X, the flexion
    assert np.all(knees >= 0.0) and np.all(knees < 90.0)
    pos = walker.positions()
    for f in ("foot_l", "foot_r"):
        assert pos[f][:, 2].min() > ANKLE_Z_M - 0.01  # never through the floor
