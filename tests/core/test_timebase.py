"""The one rounding rule (core/timebase.py): halves up, a millionth of slack, the core and the clock alike."""

from __future__ import annotations

import numpy as np
import pytest

from dance_keypose.core.timebase import HALF_FRAME_SLACK, frame_index, nearest_frame
from dance_keypose.run_result import TakeClock


@pytest.mark.parametrize("frame, want", [(120.5, 121), (121.5, 122), (120.49, 120), (-0.5, 0), (-1.5, -1),
                                         (120.5 - HALF_FRAME_SLACK / 2, 121), (120.5 - 2 * HALF_FRAME_SLACK, 120)])
def test_halves_round_up_with_the_slack(frame, want):
    assert nearest_frame([frame]).tolist() == [want]


@pytest.mark.parametrize("fps", [24.0, 29.97002997, 30.0, 60.0, 120.0])
def test_a_half_frame_beat_round_trips_as_its_marker(fps):
    frame0 = 7
    clock = TakeClock(fps=fps, frame0=frame0, n_frames=10_000)
    marker = frame0 + np.arange(0, 5000) + 0.5  # every half frame
    seconds = clock.seconds(marker)  # what the core is given
    np.testing.assert_array_equal(frame_index(seconds, fps=fps) + frame0, TakeClock.nearest(marker))


def test_indices_are_clipped_to_the_take():
    assert frame_index([-1.0, 0.0, 10.0], fps=10.0, n_frames=50).tolist() == [0, 0, 49]


def test_the_core_rounds_its_key_poses_by_the_rule(monkeypatch):
    """Both detectors (stop modes and moves) give the index the clock gives their key-pose times."""
    from dance_keypose.core.detect import detect
    from dance_keypose.core.params import KeyPoseParams
    from dance_keypose_synth import make_scenario

    sc = make_scenario("clean", seed=0, with_music=False)
    fps = sc.take.fps
    for mode in ("paper", "moves"):
        kp = detect(sc.positions(), fps=fps, beat_times_s=sc.beat_times_s, params=KeyPoseParams(mode=mode))
        assert kp.key_pose_indices.size > 3
        np.testing.assert_array_equal(kp.key_pose_indices, frame_index(kp.key_pose_times_s, fps=fps))
