"""Scene frames <-> audio time through a sound strip, exactly as Blender plays it.

Audio time ``t`` (seconds from the first sample of the sound file) plays at scene frame::

    frame = content_start - content_trim_start + (t + sound_offset) * fps_eff

and is heard only for ``left_handle <= frame < right_handle`` (trim handles do not move the
content; a positive ``sound_offset`` delays it). Blender 5.3 renamed the strip attributes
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


def audible_frames(strip) -> tuple[int, int]:
    """Scene frames where the strip is heard: ``(first, end_exclusive)`` (the trim handles)."""
    return int(strip_value(strip, "frame_final_start")), int(strip_value(strip, "frame_final_end"))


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
