"""The held pose's frame of each key pose: RunResult through the one TakeClock, and the report's
``pose_frame`` / ``pose_s`` (no Blender)."""

from __future__ import annotations

import numpy as np

from dance_keypose.core.keyposes import KeyPoseResult
from dance_keypose.report import report_dict
from dance_keypose.run_options import RunOptions
from dance_keypose.run_result import RunResult, TakeClock, Written

FPS = 50.0


def _run(key_s, pose_s, *, n_frames=100, frame0=11, written=None) -> RunResult:
    kp = KeyPoseResult(key_pose_times_s=key_s, key_pose_indices=np.floor(np.asarray(key_s) * FPS + 0.5),
                       segments=(), beats=(), speeds={}, candidates={}, thresholds={}, fps=FPS, mode="paper",
                       cm_method="", pose_times_s=pose_s)
    return RunResult(scene="S", options=RunOptions(), clock=TakeClock(fps=FPS, frame0=frame0, n_frames=n_frames),
                     keyposes=kp, written=written)


def test_pose_frames_follow_the_key_poses_through_the_one_clock():
    # key poses at take frames 10, 20 (20.4 rounds down) and 98; their poses 2 frames after, 1.5
    # frames before (18.5 -> 19, halves up) and past the take's end (clipped to its last frame)
    key_s = np.array([10, 20, 20.4, 98]) / FPS
    pose_s = np.array([12, 18.5, 19, 101]) / FPS
    result = _run(key_s, pose_s)
    assert result.key_pose_frames().tolist() == [21, 31, 109]  # two key times on one frame: one key pose
    assert result.key_pose_pose_frames().tolist() == [23, 30, 110]  # the first one's pose; frame0 + 99 at most
    np.testing.assert_allclose(result.key_pose_pose_times_s(), pose_s[[0, 1, 3]])
    keys = report_dict(_run(key_s, pose_s, written=Written(assets=("a", "b", "c"))))["key_poses"]
    assert [(k["frame"], k["pose_frame"]) for k in keys] == [(21, 23), (31, 30), (109, 110)]
    np.testing.assert_allclose([k["pose_s"] for k in keys], pose_s[[0, 1, 3]])


def test_without_held_poses_the_pose_frames_are_the_key_frames():
    result = _run(np.array([0.2, 0.9]), None)
    assert result.key_pose_pose_frames().tolist() == result.key_pose_frames().tolist() == [21, 56]
    empty = RunResult(scene="S", options=RunOptions(), clock=TakeClock(fps=FPS, frame0=1, n_frames=10))
    assert empty.key_pose_pose_frames().size == 0 and empty.key_pose_pose_times_s().size == 0
