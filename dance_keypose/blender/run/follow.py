"""Beat markers that follow the music: after the sound strip was moved, move our beats by as much.

A run records where its music played (:func:`music_position`: the strip and the scene frame of the sound's
first sample) on ``Scene.dance_keypose.music_at``. :func:`follow_music` moves our beat markers, the kept
beats and the report's beats by the strip's offset since then, and records the new position.

The key poses do **not** move: they are frames of the take's motion, and the take did not move. They were
found on the old beats, though, so after the music moved they may no longer sit on a beat: the message says
to run Detect Key Poses again (it finds the beats again where the music now plays). Nothing of the user's
moves: only markers listed as ours at their listed frame (one of ours the user moved is theirs now).
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass

from ...core.errors import SceneError
from .state import music_position, settings

#: An offset below this many frames is no move (float noise of the strip's timing).
STILL_FRAMES = 1e-6


def music_offset(scene) -> tuple[float | None, str]:
    """Frames the last run's music moved since the run (None when it cannot be said) and why not."""
    s = settings(scene)
    if not s.music_at:
        return None, "No beats from the music to move: run Detect Beats or Detect Key Poses on the music first"
    at = json.loads(s.music_at)
    try:
        now = json.loads(music_position(scene, at["strip"]))
    except SceneError:
        return None, f"The sound strip {at['strip']!r} of the last run is gone"
    return now["zero_frame"] - at["zero_frame"], ""


def cannot_follow(scene) -> str | None:
    """Why Follow Music has nothing to do (in the panel's words), or None."""
    offset, why = music_offset(scene)
    if offset is None:
        return why
    return "The music has not moved since the last run" if abs(offset) < STILL_FRAMES else None


@dataclass(frozen=True)
class Followed:
    """What :func:`follow_music` did: the offset (frames), the beat markers moved and left (the user moved
    them: theirs now), and whether the run had key poses (which stay)."""

    offset: float
    moved: int
    left: int
    key_poses: int


def follow_music(scene) -> Followed:
    """Move our beat markers, the kept beats and the report's beats with the music (nothing else).

    Raises
    ------
    SceneError
        No music recorded, its strip gone, or it has not moved.
    """
    from ...core.timebase import nearest_frame

    why = cannot_follow(scene)
    if why:
        raise SceneError(why)
    offset = music_offset(scene)[0]
    s = settings(scene)
    beats = json.loads(s.beats_json)
    new_frames = [float(f) + offset for f in beats["frames"]]
    entries = list(s.owned_markers)[:len(new_frames)]  # the beat markers are listed first (state.store)
    wanted = Counter((item.name, int(item.frame)) for item in entries)
    markers: dict[tuple[str, int], list] = {}
    for m in scene.timeline_markers:
        key = (m.name, int(m.frame))
        if wanted[key] > len(markers.get(key, [])):
            markers.setdefault(key, []).append(m)
    moved = 0
    for item, frame in zip(entries, nearest_frame(new_frames)):
        found = markers.get((item.name, int(item.frame)))
        if found:
            found.pop(0).frame = int(frame)
            item.frame = int(frame)
            moved += 1
    beats["frames"] = new_frames
    s.beats_json = json.dumps(beats)
    if s.report_json:
        report = json.loads(s.report_json)
        for beat in report.get("beats") or ():
            beat["frame"] = float(beat["frame"]) + offset
        s.report_json = json.dumps(report)
    s.music_at = music_position(scene, json.loads(s.music_at)["strip"])
    return Followed(offset=offset, moved=moved, left=len(entries) - moved, key_poses=len(s.key_poses))


def followed_message(done: Followed) -> tuple[str, str]:
    """The operator's report (level, text) of :func:`follow_music`."""
    n = done.moved
    text = f"Dance: moved {n} beat marker{'' if n == 1 else 's'} by {done.offset:+g} frames with the music"
    if done.left:
        text += f"; {done.left} you moved by hand stay where you put them"
    if not done.key_poses:
        return ("WARNING" if done.left else "INFO"), f"{text} (Detect Beats again redraws the onset curve)"
    return "WARNING", (f"{text}. The key poses stay on the take's motion, which did not move, but they were found "
                       "on the old beats: run Detect Key Poses again to place them (and the onset curve) on the "
                       "music where it now plays")
