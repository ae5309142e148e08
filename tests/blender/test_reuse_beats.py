"""Reuse Beats (issue 21 item 1): the kept beats are reused only when they are the beats this run would use."""

from __future__ import annotations

import dataclasses

import numpy as np

from dance_keypose.report import report_dict
from dance_keypose.run_options import RunOptions

from .test_operators import registered  # noqa: F401  (fixture)


def _counts(result):
    return result.beats.frames.size, result.key_pose_frames().size


def test_beats_cut_to_a_frame_range_are_not_reused_without_it(registered, synth_dancer_scene):
    """Frame range on, then off, with Reuse Beats: the whole take's beats and key poses, as a fresh run."""
    from dance_keypose.blender import run

    ss = synth_dancer_scene
    scene = ss.scene
    base = RunOptions(armature=ss.armature.name)
    fresh = run.detect_key_poses_in_scene(scene, base)
    assert not fresh.beats_reused and _counts(fresh)[1] >= 3
    half = (scene.frame_start, (scene.frame_start + scene.frame_end) // 2)
    ranged = run.detect_key_poses_in_scene(scene, dataclasses.replace(base, frame_range=half), reuse_beats=True)
    assert not ranged.beats_reused and _counts(ranged) < _counts(fresh)
    assert "the kept beats were found with another frame range: found again" in ranged.warnings
    off = run.detect_key_poses_in_scene(scene, base, reuse_beats=True)
    assert not off.beats_reused and _counts(off) == _counts(fresh)
    np.testing.assert_array_equal(off.beats.frames, fresh.beats.frames)
    np.testing.assert_array_equal(off.key_pose_frames(), fresh.key_pose_frames())
    again = run.detect_key_poses_in_scene(scene, base, reuse_beats=True)
    assert again.beats_reused and again.beat_result is None  # not tracked again
    assert report_dict(again)["key_poses"] == report_dict(fresh)["key_poses"]
    assert report_dict(again)["beats"] == report_dict(fresh)["beats"]
    assert report_dict(again)["beat_check"] == report_dict(fresh)["beat_check"]
    assert report_dict(again)["beats_reused"] is True and report_dict(fresh)["beats_reused"] is False
    assert not [w for w in again.warnings if "kept beats" in w]
    other = run.detect_key_poses_in_scene(scene, dataclasses.replace(base, beat_check="none"), reuse_beats=True)
    assert not other.beats_reused and "the kept beats were found with another beat check: found again" \
        in other.warnings


def test_beats_adjusted_by_hand_are_reused_unless_cut_to_other_frames(registered, synth_dancer_scene):
    from dance_keypose.blender import run

    ss = synth_dancer_scene
    scene = ss.scene
    base = RunOptions(armature=ss.armature.name)
    run.detect_key_poses_in_scene(scene, base)
    doubled = run.adjust_beats_in_scene(scene, base, tempo="double")
    assert doubled.beats.adjusted == "doubled" and not doubled.beats_reused
    kept = run.detect_key_poses_in_scene(scene, base, reuse_beats=True)  # the user's grid, even for another take
    assert kept.beats_reused and kept.beats.adjusted == "doubled"
    np.testing.assert_array_equal(kept.beats.frames, doubled.beats.frames)
    half = (scene.frame_start, (scene.frame_start + scene.frame_end) // 2)
    cut = run.detect_key_poses_in_scene(scene, dataclasses.replace(base, frame_range=half), reuse_beats=True)
    assert cut.beats_reused and cut.beats.frames.size < doubled.beats.frames.size  # uncut beats serve a range
    whole = run.detect_key_poses_in_scene(scene, base, reuse_beats=True)
    assert not whole.beats_reused and whole.beats.adjusted == ""
    assert f"the kept beats were cut to frames {half[0]}..{half[1]}: found again" in whole.warnings
    assert whole.beats.frames.size == run.detect_key_poses_in_scene(scene, base).beats.frames.size


def test_a_beats_only_run_is_not_reused_as_a_decided_grid(registered, synth_dancer_scene):
    from dance_keypose.blender import run

    ss = synth_dancer_scene
    base = RunOptions(armature=ss.armature.name)
    run.detect_beats_in_scene(ss.scene, base)
    result = run.detect_key_poses_in_scene(ss.scene, base, reuse_beats=True)
    assert not result.beats_reused and result.beat_result is not None  # tracked, and the dancer checked it
    assert result.beats.check["method"] == "motion" and not [w for w in result.warnings if "kept beats" in w]
