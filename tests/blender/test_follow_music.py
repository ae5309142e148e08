"""Follow Music: after the sound strip moved, our beat markers move with it (where a new run puts them); the
key poses stay on the take, the user's markers and a beat marker the user moved stay where they are."""

from __future__ import annotations

import json

import bpy
import pytest

from dance_keypose.run_options import RunOptions

from .test_operators import registered, run_op  # noqa: F401  (fixture)

#: Frames the music is moved by.
MOVE = 12


def _move(strip, frames: int) -> None:
    """Move the sound strip in the timeline (``content_start`` on Blender 5.x, ``frame_start`` before)."""
    name = "content_start" if hasattr(strip, "content_start") else "frame_start"
    setattr(strip, name, getattr(strip, name) + frames)


def _ours(scene, prefixes=("dkp_beat_", "dkp ")) -> list[tuple[str, int]]:
    return sorted((m.name, m.frame) for m in scene.timeline_markers if m.name.startswith(prefixes))


def test_the_beat_markers_follow_the_music_where_a_new_run_puts_them(registered, synth_dancer_scene, capfd):
    from dance_keypose.blender import run

    ss = synth_dancer_scene
    scene, options = ss.scene, RunOptions(armature=ss.armature.name)
    run.detect_beats_in_scene(scene, options)
    assert run_op(bpy.ops.dance_keypose.follow_music.poll, ss.armature) is False  # the music has not moved
    before = _ours(scene)
    _move(ss.strip, MOVE)
    assert run_op(bpy.ops.dance_keypose.follow_music.poll, ss.armature) is True
    capfd.readouterr()
    assert run_op(bpy.ops.dance_keypose.follow_music, ss.armature) == {"FINISHED"}
    n = len(before)
    assert f"Info: Dance: moved {n} beat markers by +{MOVE} frames with the music" in capfd.readouterr().out
    followed = _ours(scene)
    assert followed == [(name, frame + MOVE) for name, frame in before]
    kept = json.loads(scene.dance_keypose.beats_json)["frames"]
    report = json.loads(scene.dance_keypose.report_json)
    assert [b["frame"] for b in report["beats"]] == kept
    assert run_op(bpy.ops.dance_keypose.follow_music.poll, ss.armature) is False  # followed: nothing to do
    again = run.detect_beats_in_scene(scene, options)  # the music found again where it now plays
    assert _ours(scene) == followed
    assert again.beats.frames.tolist() == pytest.approx(kept, abs=1e-9)


def test_key_poses_stay_and_nothing_of_the_users_moves(registered, synth_dancer_scene, capfd):
    ss = synth_dancer_scene
    scene = ss.scene
    assert run_op(bpy.ops.dance_keypose.detect_key_poses, ss.armature) == {"FINISHED"}
    s = scene.dance_keypose
    keys = _ours(scene, ("dkp_key_",))
    key_list = [(k.frame, k.marker) for k in s.key_poses]
    user = scene.timeline_markers.new("chorus", frame=33)
    beats = _ours(scene)
    by_hand = next(m for m in scene.timeline_markers if (m.name, m.frame) == beats[3])
    by_hand.frame += 2  # one of ours the user moved: theirs now
    _move(ss.strip, -MOVE)
    capfd.readouterr()
    assert run_op(bpy.ops.dance_keypose.follow_music, ss.armature) == {"FINISHED"}
    out = capfd.readouterr().out
    assert f"Warning: Dance: moved {len(beats) - 1} beat markers by -{MOVE} frames with the music; 1 you moved " \
           "by hand stay where you put them. The key poses stay on the take's motion" in out
    assert "run Detect Key Poses again" in out
    assert _ours(scene, ("dkp_key_",)) == keys and [(k.frame, k.marker) for k in s.key_poses] == key_list
    assert (user.name, user.frame) == ("chorus", 33)
    assert (by_hand.name, by_hand.frame) == (beats[3][0], beats[3][1] + 2)
    moved = sorted(_ours(scene))
    want = sorted([(n, f - MOVE) for i, (n, f) in enumerate(beats) if i != 3] + [(beats[3][0], beats[3][1] + 2)])
    assert moved == want


def test_follow_music_needs_beats_from_the_music(registered, synth_dancer_scene):
    from dance_keypose.blender.run.follow import music_offset

    ss = synth_dancer_scene
    scene = ss.scene
    assert music_offset(scene)[1].startswith("No beats from the music")  # nothing run yet
    for frame in (1, 31, 61, 91, 121):
        scene.timeline_markers.new(f"beat{frame}", frame=frame)
    scene.dance_keypose.beat_source = "markers"
    assert run_op(bpy.ops.dance_keypose.detect_beats, ss.armature) == {"FINISHED"}
    assert scene.dance_keypose.music_at == ""  # beats of the user's markers do not follow a strip
    _move(ss.strip, MOVE)
    assert run_op(bpy.ops.dance_keypose.follow_music.poll, ss.armature) is False
    assert music_offset(scene)[1].startswith("No beats from the music")
