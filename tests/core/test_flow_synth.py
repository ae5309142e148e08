"""The flowing synthetic dances (dance_keypose_synth/flow.py): known moves, no whole-body stops, seeded."""

from __future__ import annotations

import numpy as np
import pytest

from dance_keypose.core import body
from dance_keypose.core.errors import InvalidInputError
from dance_keypose.core.keyposes import detect_key_poses
from dance_keypose.core.params import KeyPoseParams
from dance_keypose_synth import SCENARIOS, make_scenario
from dance_keypose_synth.flow import FLOW_SCENARIOS, FLOW_STYLES, FlowScenario, flow_plan


@pytest.mark.parametrize("name", FLOW_SCENARIOS)
def test_truth_is_a_vocabulary_in_a_known_order(name):
    sc = make_scenario(name, seed=1, with_music=False)
    assert isinstance(sc, FlowScenario) and sc.name == name
    plan, style = sc.plan, FLOW_STYLES[name]
    labels = plan.labels
    assert len(labels) == style.n_instances
    assert set(labels) == {chr(ord("A") + k) for k in range(style.n_moves)}
    assert all(labels.count(lab) >= 2 for lab in set(labels))  # every move repeats
    assert all(a != b for a, b in zip(labels[:-1], labels[1:]))  # never twice in a row
    starts = plan.move_start_beats
    lengths = np.diff(starts)
    bar = style.beats_per_bar
    assert np.all(lengths % bar == 0)
    assert set((lengths // bar).tolist()) <= set(style.bars_per_move)
    # a move keeps its length every time it is danced
    for lab in set(labels):
        assert len({int(n) for n, other in zip(lengths, labels) if other == lab}) == 1
    assert np.all(plan.beat_in_bar[starts] == 1)  # moves start on downbeats
    np.testing.assert_allclose(sc.key_pose_times_s, plan.beat_times_s[starts])
    assert plan.beat_times_s[-1] < sc.take.duration_s


@pytest.mark.parametrize("name", FLOW_SCENARIOS)
def test_the_dancer_never_stops_as_a_whole(name):
    """The paper's rule with its absolute thresholds finds almost no key poses, and the parts are never all
    still together (thresholds from the take find the dance's slowest beats instead: a relative notion)."""
    sc = make_scenario(name, seed=0, with_music=False)
    pos = sc.take.positions()
    paper = KeyPoseParams(thresholds="absolute", cm_frame="world")
    res = detect_key_poses(pos, fps=sc.take.fps, beat_times_s=sc.beat_times_s, params=paper)
    assert len(res.key_pose_times_s) <= 0.05 * len(sc.beat_times_s)
    arrays, _ = body.validate_positions(pos, fps=sc.take.fps)
    speeds, _grid, _ = body.part_speeds(arrays, fps=sc.take.fps, sigma_s=0.05)
    all_still = np.all(np.stack([speeds[p] < 0.1 for p in speeds]), axis=0)
    assert all_still.mean() < 0.01


def test_seeded_and_the_same_motion_at_any_frame_rate():
    a = make_scenario("flow", seed=3, with_music=False).take
    b = make_scenario("flow", seed=3, with_music=False).take
    c = make_scenario("flow", seed=4, with_music=False).take
    np.testing.assert_array_equal(a.joint_positions(), b.joint_positions())
    assert not np.allclose(a.joint_positions()[:100], c.joint_positions()[:100])
    half = make_scenario("flow", seed=3, fps=60.0, with_music=False).take
    np.testing.assert_allclose(half.joint_positions(), a.joint_positions()[::2][:half.n_frames], atol=1e-9)


def test_repeated_moves_repeat_the_same_poses():
    """The same move danced twice passes the same poses (up to the variation); other moves do not."""
    sc = make_scenario("flow", seed=0, with_music=False)
    plan = sc.plan
    pos = sc.take.positions()
    rot = body.body_frame(pos["waist"], pos["hip_l"], pos["hip_r"])
    hands = np.concatenate([body.to_local(pos[r], pos["waist"], rot) for r in ("hand_l", "hand_r")], axis=1)
    fps = sc.take.fps
    at = {}
    for i, lab in enumerate(plan.labels):
        b0 = plan.move_start_beats[i]
        at.setdefault(lab, []).append(hands[np.rint(plan.beat_times_s[b0:b0 + 4] * fps).astype(int)])
    same = [np.linalg.norm(v[0] - v[1]) for v in at.values()]
    other = [np.linalg.norm(at[a][0] - at[b][0]) for a in at for b in at if a < b]
    assert max(same) < min(other)


def test_the_other_scenarios_are_unchanged_and_names_are_checked():
    assert not set(FLOW_SCENARIOS) & set(SCENARIOS)
    with pytest.raises(InvalidInputError, match="unknown"):
        make_scenario("flow_nope")
    with pytest.raises(InvalidInputError, match="drift"):
        make_scenario("flow", drift=0.9, with_music=False)
    with pytest.raises(ValueError, match="twice"):
        flow_plan(FLOW_STYLES["flow"].__class__(n_moves=4, n_instances=5))


def test_music_follows_the_beats():
    sc = make_scenario("flow_waltz", seed=0)
    assert sc.samples.size == pytest.approx(sc.plan.duration_s * sc.sr, abs=2)
    assert np.max(np.abs(sc.samples)) > 0
