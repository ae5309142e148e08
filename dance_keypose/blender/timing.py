"""Scene frames <-> audio time through a sound strip, exactly as Blender plays it.

Audio time ``t`` (seconds from the first sample of the sound file) plays at scene frame::

    frame = content_start - content_trim_start + (t + sound_offset) * fps_eff

and is heard only for ``left_handle <= frame < right_handle`` (trim handles do not move the
content; a positive ``sound_offset`` delays it), further clipped by the handles of the meta strips
holding it. Pieces of one strip cut with Split (same sound, same zero frame and ``sound_offset``)
play as one music: :func:`audible_frames` spans all the unmuted pieces. Blender 5.3 renamed the strip attributes
(``frame_start`` -> ``content_start``, ``frame_final_start`` -> ``left_handle``,
``animation_offset_start`` -> ``content_trim_start``, ...) and warns on the old names;
:func:`strip_value` is the one place that knows both.
"""

from __future__ import annotations

import numpy as np

#: Blender <= 5.2 attribute name -> Blender 5.3 name.
STRIP_NAMES_53 = {
    "frame_start": "content_start",
    "frame_final_start": "left_handle",
    "frame_final_end": "right_handle",
    "frame_offset_start": "left_handle_offset",
    "frame_offset_end": "right_handle_offset",
    "animation_offset_start": "content_trim_start",
    "animation_offset_end": "content_trim_end",
    "frame_duration": "content_duration",
    "frame_final_duration": "duration",
}


def strip_value(strip, name: str):
    """Read a strip attribute by its Blender 4.5 name on any version.

    Parameters
    ----------
    strip : bpy.types.Strip
    name : str
        A key of :data:`STRIP_NAMES_53` (the 4.5 name) or any other attribute.
    """
    new = STRIP_NAMES_53.get(name)
    if new is not None and new in strip.bl_rna.properties:
        return getattr(strip, new)
    return getattr(strip, name)


def set_strip_value(strip, name: str, value) -> None:
    """Write a strip attribute by its Blender 4.5 name on any version (see :func:`strip_value`)."""
    new = STRIP_NAMES_53.get(name)
    if new is not None and new in strip.bl_rna.properties:
        setattr(strip, new, value)
    else:
        setattr(strip, name, value)


def fps_eff(scene) -> float:
    """Effective frame rate (frames per second) = ``render.fps / render.fps_base``."""
    return scene.render.fps / scene.render.fps_base


def strip_content_start(strip) -> float:
    """Scene frame where the strip's untrimmed content would start (``frame_start``)."""
    return float(strip_value(strip, "frame_start"))


def strip_trim_start(strip) -> float:
    """Frames of content trimmed away at the start (``animation_offset_start``)."""
    return float(strip_value(strip, "animation_offset_start"))


def all_strips_attr(se) -> str:
    """Name of the collection of every strip, inside metas too: ``strips_all`` (Blender 5.x) or
    ``sequences_all`` (4.5): the one place that knows both."""
    return "strips_all" if hasattr(se, "strips_all") else "sequences_all"


def top_strips(se):
    """The sequencer's top-level strips (``strips``, 4.5: ``sequences``), where new ones are added."""
    return se.strips if hasattr(se, "strips") else se.sequences


def all_strips(scene) -> list:
    """Every strip of the scene, inside meta strips too (none without a sequence editor)."""
    se = scene.sequence_editor
    return [] if se is None else list(getattr(se, all_strips_attr(se)))


def sound_strips(scene) -> list:
    """Every sound strip of the scene, inside meta strips too."""
    return [s for s in all_strips(scene) if s.type == "SOUND"]


def parent_metas(strip) -> list:
    """The meta strips holding ``strip``, innermost first (empty at the top level)."""
    out = []
    meta = strip.parent_meta()
    while meta is not None:
        out.append(meta)
        meta = meta.parent_meta()
    return out


def strip_muted(strip) -> bool:
    """True when Blender does not play ``strip``: it, its channel or a meta holding it is muted.

    A strip's channel is looked up in the list of the meta holding it (``meta.channels``), or
    the sequence editor's for top-level strips.
    """
    scene = strip.id_data
    chain = [strip, *parent_metas(strip)]
    for inner, outer in zip(chain, [*chain[1:], None]):
        if inner.mute:
            return True
        channels = getattr(outer if outer is not None else scene.sequence_editor, "channels", None)
        if channels is not None and 0 <= inner.channel < len(channels) and channels[inner.channel].mute:
            return True  # channels[i] is channel i
    return False


def _own_audible_frames(strip) -> tuple[int, int]:
    first = int(strip_value(strip, "frame_final_start"))
    end = int(strip_value(strip, "frame_final_end"))
    for meta in parent_metas(strip):  # a meta's trim handles cut what its strips play
        first = max(first, int(strip_value(meta, "frame_final_start")))
        end = min(end, int(strip_value(meta, "frame_final_end")))
    return first, max(first, end)


def same_music(a, b) -> bool:
    """True when strips ``a`` and ``b`` play the same sound on the same timing (Split pieces)."""
    sound = getattr(a, "sound", None)
    return (sound is not None and sound == getattr(b, "sound", None) and abs(_zero_frame(a) - _zero_frame(b)) < 1e-6
            and abs(float(a.sound_offset) - float(b.sound_offset)) < 1e-9)


def music_pieces(strip) -> list:
    """``strip`` and the other unmuted sound strips playing the same music (see :func:`same_music`)."""
    others = [s for s in sound_strips(strip.id_data)
              if s != strip and not strip_muted(s) and same_music(s, strip)]
    return [strip, *others]


def audible_frames(strip) -> tuple[int, int]:
    """Scene frames where the strip's music is heard: ``(first, end_exclusive)``.

    The strip's trim handles, clipped by the meta strips holding it; when the strip is one of
    several unmuted Split pieces of the same music, the span from the first piece's start to the
    last one's end.
    """
    first, end = _own_audible_frames(strip)
    if strip.type != "SOUND" or strip_muted(strip):
        return first, end
    for piece in music_pieces(strip)[1:]:
        p_first, p_end = _own_audible_frames(piece)
        if p_end > p_first:
            first, end = min(first, p_first), max(end, p_end)
    return first, end


def _zero_frame(strip) -> float:
    # Scene frame at which audio time 0 would play, before sound_offset.
    return strip_content_start(strip) - strip_trim_start(strip)


def audio_time_to_frame(scene, strip, t_s):
    """Scene frame (float) at which audio time ``t_s`` plays.

    Parameters
    ----------
    scene : bpy.types.Scene
    strip : bpy.types.SoundStrip
    t_s : float or np.ndarray
        Seconds from the first sample of the strip's sound.

    Returns
    -------
    float or np.ndarray (same shape as ``t_s``)
        Scene frames, fractional.
    """
    t = np.asarray(t_s, dtype=float)
    # s * (frames / s) = frames
    frames = _zero_frame(strip) + (t + float(strip.sound_offset)) * fps_eff(scene)
    return float(frames) if frames.ndim == 0 else frames


def frame_to_audio_time(scene, strip, frame):
    """Audio time (seconds from the first sample) playing at scene ``frame``.

    Inverse of :func:`audio_time_to_frame`; ``frame`` may be a float or an array.
    """
    f = np.asarray(frame, dtype=float)
    t = (f - _zero_frame(strip)) / fps_eff(scene) - float(strip.sound_offset)
    return float(t) if t.ndim == 0 else t


def audible_time_range_s(scene, strip, *, duration_s: float | None = None) -> tuple[float, float]:
    """Audio times ``(t0, t1)`` in seconds that are heard, clipped to ``[0, duration_s]``."""
    first, end = audible_frames(strip)
    t0 = frame_to_audio_time(scene, strip, first)
    t1 = frame_to_audio_time(scene, strip, end)
    t0 = max(t0, 0.0)
    if duration_s is not None:
        t1 = min(t1, float(duration_s))
    return t0, max(t0, t1)
