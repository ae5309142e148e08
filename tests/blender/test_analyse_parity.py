"""The operator is read -> core.analyse.analyse -> write: analyse on the arrays the read side gives (the take's
joint tracks, the strip's samples and where the strip plays them) gets the operator's answer, in every kind of mode."""

from __future__ import annotations

import json

import bpy
import numpy as np
import pytest

from dance_keypose.core.params import KeyPoseParams
from dance_keypose.run_options import RunOptions

from .test_operators import registered, ui_context  # noqa: F401  (fixture)


def _analysed_from_arrays(scene, arm, mode: str):
    """The whole analysis from arrays: the read side gives them, the core does the rest."""
    from dance_keypose.blender import bones, read, timing
    from dance_keypose.core.analyse import AnalysisOptions, Music, analyse

    take = read.read_take(scene, arm, bones.map_bones(arm))
    strip = read.find_sound_strip(scene)
    audio = read.read_strip_audio(scene, strip)
    fps, frame0 = take.fps, take.frames[0]
    first, end = timing.audible_frames(strip)
    music = Music(audio.samples, audio.sr, offset_s=(timing.audio_time_to_frame(scene, strip, 0.0) - frame0) / fps,
                  audible_s=((first - frame0) / fps, (end - frame0) / fps))
    return analyse(take.positions, fps=fps, music=music, options=AnalysisOptions(keypose=KeyPoseParams(mode=mode))), \
        int(frame0)


@pytest.mark.parametrize("mode", ["paper", "moves"])
def test_analyse_on_arrays_gets_the_operators_answer(registered, synth_dancer_scene, mode):
    ss = synth_dancer_scene
    scene, arm = ss.scene, ss.armature
    an, frame0 = _analysed_from_arrays(scene, arm, mode)
    scene.dance_keypose.mode = mode
    with ui_context(arm):
        assert bpy.ops.dance_keypose.detect_key_poses() == {"FINISHED"}
    s = scene.dance_keypose
    report = json.loads(s.report_json)
    assert [k.frame for k in s.key_poses] == (frame0 + an.keyposes.key_pose_indices).tolist()
    assert len(an.keyposes.key_pose_indices) >= 3
    np.testing.assert_allclose([b["frame"] for b in report["beats"]], frame0 + an.grid.times * an.keyposes.fps,
                               rtol=0, atol=1e-9)
    assert [b["beat_in_bar"] for b in report["beats"]] == an.grid.counts().tolist()
    assert [seg["label"] for seg in report["segments"]] == [seg.label for seg in an.labels.segments]
    assert report["beat_check"]["verdict"] == an.check["verdict"]
    assert report["warnings"] == list(an.warnings)


def test_the_api_run_is_the_operators(registered, synth_dancer_scene):
    from dance_keypose.blender import run
    from dance_keypose.report import report_dict

    ss = synth_dancer_scene
    result = run.detect_key_poses_in_scene(ss.scene, RunOptions(armature=ss.armature.name, keypose=KeyPoseParams(
        mode="moves")))
    an, frame0 = _analysed_from_arrays(ss.scene, ss.armature, "moves")
    assert report_dict(result)["key_poses"] and result.key_pose_frames().tolist() == \
        (frame0 + an.keyposes.key_pose_indices).tolist()
    assert result.segment_labels() == [seg.label for seg in an.labels.segments]
