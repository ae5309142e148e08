"""The segments as clips: one NLA strip per segment on a new muted NLA track of the armature.

Each strip references the take's Action over its segment's frames (no keys are copied) and is
named with the segment's label and number (``dkp B 03``); the track, ``dkp_clips``, is muted so
the take plays as before, and the animator unmutes it or drags a strip to reuse a move. The
take's Action, its keys and the armature's active action and slot are left as they are; a strip
of a slotted action (4.4+) gets the armature's slot, else it would animate nothing. An NLA
track is not an ID and cannot carry our ownership mark: ours is the one named with
:data:`TRACK_PREFIX` whose object and name ``Scene.dance_keypose`` lists.
"""

from __future__ import annotations

from collections.abc import Sequence

#: Name (prefix) of our NLA track; Blender may add ``.001`` when the object already has one.
TRACK_PREFIX = "dkp_clips"
#: Name prefix of our strips: ``dkp <label> <segment number>``.
STRIP_PREFIX = "dkp "


def clip_name(label: str | None, number: int) -> str:
    """``"dkp B 03"``: the strip of segment ``number`` (1-based), labelled ``label`` (``?`` unknown)."""
    return f"{STRIP_PREFIX}{label or '?'} {number:02d}"


def write_clips(scene, armature, segments: Sequence[tuple[int, int]], labels: Sequence) -> tuple[str, str]:
    """Add a muted NLA track to ``armature`` with one strip per segment; return (object, track) names.

    Parameters
    ----------
    scene : bpy.types.Scene (unused; the signature of the other writers)
    armature : bpy.types.Object with an active Action (the take)
    segments : sequence of (start, end), inclusive scene frames, in order, not overlapping
    labels : sequence of str or None, one per segment

    Returns
    -------
    (object name, track name), or ``("", "")`` when the armature has no active Action.
    """
    ad = armature.animation_data
    action = ad.action if ad is not None else None
    if action is None or not segments:
        return ("", "")
    slot = getattr(ad, "action_slot", None)
    track = ad.nla_tracks.new()
    try:
        track.name = TRACK_PREFIX
        track.mute = True
        for number, ((start, end), label) in enumerate(zip(segments, labels), start=1):
            start, end = int(start), int(end)
            strip = track.strips.new(clip_name(label, number), start, action)
            if slot is not None and hasattr(strip, "action_slot"):
                strip.action_slot = slot
            # the segment's frames of the Action, played where they were (inclusive: start..end)
            strip.action_frame_start = start
            strip.action_frame_end = max(end, start + 0.5)  # a one-frame segment: half a frame, no overlap
            strip.frame_start = start
            strip.extrapolation = "NOTHING"
            strip.blend_type = "REPLACE"
    except BaseException:  # nothing half-written stays behind
        ad.nla_tracks.remove(track)
        raise
    return (armature.name, track.name)


def remove_clips(clips: tuple[str, str]) -> int:
    """Remove our clip track ``(object name, track name)``; return 1 when it was there, else 0.

    Only a track with our name prefix on the listed object is removed; the user's tracks stay.
    """
    import bpy

    obj_name, track_name = clips
    obj = bpy.data.objects.get(obj_name) if obj_name else None
    ad = obj.animation_data if obj is not None else None
    if ad is None or not track_name.startswith(TRACK_PREFIX):
        return 0
    track = ad.nla_tracks.get(track_name)
    if track is None:
        return 0
    ad.nla_tracks.remove(track)
    return 1
