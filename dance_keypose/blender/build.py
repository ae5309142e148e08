"""Build scenes: BVH import with unit detection (:mod:`dance_keypose.core.bvh`), a music strip, the scene rate.

Used by the command line's ``--bvh/--audio`` path, the tests and the synthetic scenes (``dance_keypose_synth.scene``).
"""

from __future__ import annotations

import contextlib
import math
import re
from pathlib import Path

import bpy

from ..core.bvh import bvh_motion_header, detect_bvh_scale
from ..core.errors import InvalidInputError, SceneError
from . import timing


@contextlib.contextmanager
def _scene_in_window(scene):
    """Make ``scene`` the window's scene while operators run (the importer needs edit mode there)."""
    window = bpy.context.window or next(iter(bpy.context.window_manager.windows), None)
    if bpy.context.scene == scene or window is None:
        yield
        return
    previous = window.scene
    window.scene = scene
    try:
        with bpy.context.temp_override(window=window, scene=scene):
            yield
    finally:
        window.scene = previous


def _move_to_scene(obj, scene, *, from_scene) -> None:
    """Link ``obj`` into ``scene`` and out of every collection of ``from_scene``."""
    scene.collection.objects.link(obj)
    for coll in [from_scene.collection, *from_scene.collection.children_recursive]:
        if coll.objects.get(obj.name) == obj:
            coll.objects.unlink(obj)


def import_bvh(path, *, scene=None, scale: float | None = None):
    """Import a BVH file with Blender's own importer.

    Parameters
    ----------
    path : str or Path
    scene : bpy.types.Scene, optional
        Default: the context scene. Its fps and frame range follow the file; no other scene is
        changed (without a window, e.g. ``blender -b``, the importer works in the context scene:
        the armature is moved to ``scene`` and the context scene's settings are put back).
    scale : float > 0, optional
        Metres per BVH unit. None = detect from the skeleton's size (m, cm, mm, inches, ...).

    Returns
    -------
    bpy.types.Object
        The new armature object (also the active object of ``scene``'s view layer).

    Raises
    ------
    InvalidInputError
        Missing or malformed file (the importer's message is included), bad ``scale``.
    """
    path = Path(path)
    if not path.is_file():
        raise InvalidInputError(f"BVH file not found: {str(path)!r}")
    text = path.read_text(errors="replace")
    if scale is None:
        scale = detect_bvh_scale(text)
    elif not scale > 0:
        raise InvalidInputError(f"scale must be > 0 metres per unit, got {scale!r}")
    scene = scene or bpy.context.scene
    before = set(bpy.data.objects)
    with _scene_in_window(scene):
        used = bpy.context.scene  # where the operator really imports (the window's scene, if any)
        saved = (used.render.fps, used.render.fps_base, used.frame_end, used.view_layers[0].objects.active)
        try:
            bpy.ops.import_anim.bvh(filepath=str(path), global_scale=float(scale) / scene.unit_settings.scale_length,
                                    update_scene_fps=True, update_scene_duration=True)
        except RuntimeError as err:
            for obj in set(bpy.data.objects) - before:  # nothing half-imported stays behind
                bpy.data.objects.remove(obj)
            lines = [ln.strip() for ln in str(err).splitlines()]
            causes = [ln for ln in lines if re.match(r"^\w+(Error|Exception):", ln)]
            detail = causes[-1] if causes else (lines[0] if lines else repr(err))
            raise InvalidInputError(f"cannot import {str(path)!r}: Blender's BVH importer failed ({detail}); "
                                    f"check that the file is a complete BVH (HIERARCHY and MOTION with "
                                    f"'Frames:' lines of values)") from err
        new = [o for o in bpy.data.objects if o not in before and o.type == "ARMATURE"]
        if not new:
            raise SceneError(f"the BVH importer made no armature from {str(path)!r}")
        rig = new[0]
        if used != scene:  # no window to switch: bring the rig and the file's timing over
            fps, fps_base = used.render.fps, used.render.fps_base
            frame_end = used.frame_end
            used.render.fps, used.render.fps_base, used.frame_end = saved[:3]
            _move_to_scene(rig, scene, from_scene=used)
            if saved[3] is not None and used.view_layers[0].objects.get(saved[3].name) is not None:
                used.view_layers[0].objects.active = saved[3]
            n_frames, _ = bvh_motion_header(text)
            scene.render.fps, scene.render.fps_base = fps, fps_base
            if n_frames:  # the importer only extends the scene: frame 1 + Frames
                scene.frame_end = max(scene.frame_end, frame_end if frame_end != saved[2] else 1 + n_frames)
            scene.view_layers[0].objects.active = rig
    return rig


def _free_channel(scene) -> int:
    return max((s.channel for s in timing.all_strips(scene)), default=0) + 1


def add_sound_strip(scene, audio_path, *, audio_offset_s: float = 0.0, frame: int | None = None,
                    name: str = "Music"):
    """Add a sound strip so that music time ``audio_offset_s`` plays at scene ``frame``.

    Parameters
    ----------
    scene : bpy.types.Scene
    audio_path : str or Path
    audio_offset_s : float
        Music time (seconds from the file's first sample) that lands on ``frame``; positive
        skips the start of the music, negative delays it (the strip then starts later, so the
        whole music stays audible).
    frame : int, optional
        Default: ``scene.frame_start``.
    name : str

    Returns
    -------
    bpy.types.SoundStrip
    """
    audio_path = Path(audio_path)
    if not audio_path.is_file():
        raise InvalidInputError(f"audio file not found: {str(audio_path)!r}")
    frame = scene.frame_start if frame is None else int(frame)
    se = scene.sequence_editor or scene.sequence_editor_create()
    strips = timing.top_strips(se)
    fps = timing.fps_eff(scene)
    # a delayed music (negative offset) starts its strip where music time 0 plays, so its end is
    # not cut by the strip's right handle; the sub-frame rest goes into sound_offset
    start = frame if audio_offset_s >= 0 else int(math.floor(frame - float(audio_offset_s) * fps + 1e-9))
    strip = strips.new_sound(name, str(audio_path), _free_channel(scene), start)
    # frame = start - trim + (t + sound_offset) * fps with t = audio_offset_s  =>
    strip.sound_offset = (frame - timing.strip_content_start(strip) + timing.strip_trim_start(strip)) / fps \
        - float(audio_offset_s)
    return strip


def set_scene_fps(scene, fps: float) -> None:
    """Set ``render.fps``/``fps_base`` so that :func:`timing.fps_eff` equals ``fps`` (frames/s)."""
    if not fps > 0:
        raise InvalidInputError(f"fps must be > 0, got {fps!r}")
    whole = max(1, int(round(fps)))
    scene.render.fps = whole
    scene.render.fps_base = whole / float(fps)
