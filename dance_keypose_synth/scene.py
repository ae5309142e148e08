"""A synthetic scenario as files (BVH + FLAC) and as a Blender scene (tests, sample scenes, benchmarks).

:func:`write_take_files` needs no Blender; :func:`build_scene_from_scenario` imports those files
with the shipped adapter (:mod:`dance_keypose.blender.build`), as a user's take would arrive.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from .bvh import to_bvh


def write_take_files(scenario, folder, name: str = "Dancer") -> tuple[Path, Path | None]:
    """Write ``<name>.bvh`` (the take, metres) and ``<name>.flac`` (the music, 24-bit) into ``folder``.

    Returns
    -------
    (bvh_path, audio_path) : the audio path is None when the scenario has no music
        (``with_music=False``). Music louder than full scale is normalised to peak 1.
    """
    import soundfile as sf

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", name) or "take"
    bvh_path = folder / f"{stem}.bvh"
    bvh_path.write_text(to_bvh(scenario.take))
    samples = np.asarray(scenario.samples, dtype=np.float32)
    if samples.size == 0:
        return bvh_path, None
    peak = float(np.max(np.abs(samples)))
    if peak > 1.0:
        samples = samples / peak
    audio_path = folder / f"{stem}.flac"
    sf.write(str(audio_path), samples, int(scenario.sr), subtype="PCM_24")
    return bvh_path, audio_path


def build_scene_from_scenario(scenario, *, workdir, scene=None, name: str = "Dancer"):
    """Turn a synthetic scenario into a Blender scene: BVH dancer + FLAC music strip.

    Take frame 0 and music time 0 both land on ``scene.frame_start`` (1 in a new file), so
    scene frame ``f`` shows motion sample ``f - frame_start`` at ``(f - frame_start) / fps`` s.

    Parameters
    ----------
    scenario : dance_keypose_synth.Scenario
        Its ``take`` (SynthTake, metres), ``samples`` and ``sr``.
    workdir : str or Path
        Folder for ``<name>.bvh`` and ``<name>.flac`` (created when missing).
    scene : bpy.types.Scene, optional
        Default: the context scene.
    name : str
        Name of the armature object and the files.

    Returns
    -------
    (bpy.types.Object, bpy.types.SoundStrip or None)
        The strip is None when the scenario has no music (``with_music=False``).
    """
    import bpy

    from dance_keypose.blender import build

    scene = scene or bpy.context.scene
    bvh_path, audio_path = write_take_files(scenario, workdir, name)
    scene.frame_start = 1
    armature = build.import_bvh(bvh_path, scene=scene, scale=1.0)
    armature.name = name
    build.set_scene_fps(scene, float(scenario.take.fps))
    scene.frame_start = 1
    scene.frame_end = int(np.asarray(scenario.take.root_positions_m).shape[0])
    if audio_path is None:
        return armature, None
    strip = build.add_sound_strip(scene, audio_path, frame=scene.frame_start, name=f"{name} music")
    return armature, strip
