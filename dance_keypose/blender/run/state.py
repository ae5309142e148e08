"""What a run keeps on ``Scene.dance_keypose``: storing a result (and where its music played), rolling back,
clearing ours.

Everything written is listed here (markers, pose assets, the analysis object and action, the
clips' NLA track), so
Clear Results and re-runs remove exactly what we wrote and nothing of the user's.
"""

from __future__ import annotations

import json

import bpy

from ...core.errors import SceneError
from ...report import report_dict
from ...run_result import RunResult
from .. import read, timing, write


def settings(scene):
    """``scene.dance_keypose``.

    Raises
    ------
    SceneError
        The add-on's properties are not registered (a script or test that calls the run
        directly registers them with ``dance_keypose.registration.properties_registered()``).
    """
    if not hasattr(bpy.types.Scene, "dance_keypose"):
        raise SceneError("Scene.dance_keypose is not registered: enable the add-on, or run inside "
                         "`with dance_keypose.registration.properties_registered():`")
    return scene.dance_keypose


class Rollback:
    """What a run has written so far; removed again when a later step fails, so nothing of ours is
    ever left unlisted (Clear Results and re-runs find only what ``Scene.dance_keypose`` lists)."""

    def __init__(self, scene):
        self.scene, self.markers, self.assets, self.analysis, self.clips = scene, [], [], ("", ""), ("", "")

    def __enter__(self) -> Rollback:
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is not None:
            obj, action = self.analysis
            write.remove_clips(self.clips)
            write.remove_markers(self.scene, self.markers)
            write.remove_owned(self.scene, action_names=[*self.assets, action] if action else self.assets,
                               object_names=[obj] if obj else [])
        return False


def clear_results(scene) -> int:
    """Remove everything our runs wrote into ``scene`` (only that); return how many items."""
    s = settings(scene)
    n = write.remove_clips((s.clips_object, s.clips_track))
    n += write.remove_markers(scene, [(i.name, i.frame) for i in s.owned_markers])
    n += write.remove_owned(scene, action_names=[i.name for i in s.owned_assets] + [s.analysis_action],
                            object_names=[s.analysis_object] if s.analysis_object else [])
    s.owned_markers.clear()
    s.owned_assets.clear()
    s.key_poses.clear()
    s.analysis_object = ""
    s.analysis_action = ""
    s.clips_object = s.clips_track = ""
    s.label_counts = ""
    s.music_at = ""
    s.beats_json = ""
    s.report_json = ""
    s.tempo_bpm = 0.0
    s.n_beats = 0
    s.grids.clear()
    s.grid_index = 0
    return n


def store(scene, result: RunResult) -> None:
    """List what ``result`` wrote on ``Scene.dance_keypose`` with its beats and its JSON report."""
    s, beats, written = settings(scene), result.beats, result.written
    for name, frame in (*written.beat_markers, *written.key_markers):
        item = s.owned_markers.add()
        item.name, item.frame = name, frame
    for name in written.assets:
        s.owned_assets.add().name = name
    s.analysis_object, s.analysis_action = written.analysis
    s.clips_object, s.clips_track = written.clips
    rows = zip(result.key_pose_frames(), result.key_pose_segments(), written.assets, written.key_markers,
               result.key_pose_labels())
    for frame, segment, asset, marker, label in rows:
        item = s.key_poses.add()
        item.name = asset or f"f{int(frame)}"
        item.frame, item.marker, item.asset, item.label = int(frame), marker[0], asset or "", label or ""
        item.segment_start, item.segment_end = segment
    s.label_counts = json.dumps(dict(result.labels.counts)) if result.labels is not None else ""
    s.beats_json = beats.to_json() if beats is not None else ""
    s.tempo_bpm = float(beats.tempo_bpm) if beats is not None and beats.tempo_bpm else 0.0
    s.n_beats = int(beats.frames.size) if beats is not None else 0
    s.report_json = json.dumps(report_dict(result))
    try:
        s.music_at = music_position(scene, beats.strip if beats is not None and beats.frames.size else None)
    except SceneError:  # the strip that mapped the beats is gone: they cannot follow it
        s.music_at = ""


def music_position(scene, strip_name: str | None) -> str:
    """The JSON ``{"strip", "zero_frame"}`` of where ``strip_name`` plays its sound's first sample now (scene
    frame); empty without a strip (beats from markers, or a file on a scene without music).

    Raises
    ------
    SceneError
        No such strip.
    """
    if not strip_name:
        return ""
    strip = read.find_sound_strip(scene, strip_name)
    return json.dumps({"strip": strip.name, "zero_frame": float(timing.audio_time_to_frame(scene, strip, 0.0))})
