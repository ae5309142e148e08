"""Rebuild every sample scene: ``make scenes`` (runs with .venv-lts, Blender 4.5 LTS).

Each scene is generated from the project's own seeded synthetic dancer and
music (``dance_keypose_synth``), so everything here is CC0 and known
exactly:

- ``<name>.blend``  the dancer armature (imported from the synthetic BVH with
  Blender's own importer) and a sound strip playing the music, saved
  compressed from Blender 4.5 so every supported version opens it;
- ``<name>.flac``   the music (16-bit FLAC, lossless and small; the strip's path is
  relative, ``//<name>.flac``);
- ``<name>.truth.json`` the true beats (audio seconds and scene frames), the
  true key poses (take seconds and scene frames), fps, tempo and its drift,
  scenario, seed, ``generator_version`` (``dance_keypose_synth.GENERATOR_VERSION``)
  and ``layout_version`` (:data:`LAYOUT_VERSION`).

Every scene's music drifts slightly in tempo (2-3 % faster mid-piece and back),
as the live folk music of the paper's takes does; the dancer follows the beats.

Usage::

    python sample_scenes/make_scenes.py [--out DIR] [NAME ...]

The test ``tests/test_sample_scenes.py`` rebuilds the scenes into a temporary
folder with :func:`build_scene` and checks the committed files match.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

#: Version of this script's output layout; bump when the files it writes change shape
#: (2: ``tempo_drift``; ``generator_version`` and ``layout_version`` as separate fields).
LAYOUT_VERSION = 2
#: Decimal places kept for times (s) and frames in the truth JSON, so that it compares exactly
#: across numpy versions (1 µs, 1e-6 frame).
TRUTH_DECIMALS = 6
ARMATURE_NAME = "Dancer"


@dataclass(frozen=True)
class SceneSpec:
    """One sample scene: which synthetic scenario, with which seed, tempo drift and rates.

    ``drift`` is the peak relative tempo change of the music (``make_scenario(drift=...)``).
    """

    name: str
    scenario: str
    description: str
    drift: float
    seed: int = 0
    fps: float = 120.0
    sr: int = 32000


SCENES = (
    SceneSpec("aizu_clean", "clean",
              "calm folk dance (like Aizu-bandaisan): clear whole-body stops on chosen beats, "
              "music with slight tempo drift", drift=0.03),
    SceneSpec("aizu_misstep", "misstep",
              "the same dance with missteps: hands and feet keep drifting while the body stops, "
              "music with slight tempo drift", drift=0.025),
    SceneSpec("jongara_fast", "fast",
              "fast dance (like Jongara-bushi) with short stops, music with slight tempo drift", drift=0.02),
)


def _rounded(values) -> list[float]:
    return [round(float(v), TRUTH_DECIMALS) for v in values]


def _write_music(samples, sr: int, path: Path) -> None:
    import numpy as np
    import soundfile as sf

    x = np.clip(np.asarray(samples, dtype=np.float64), -1.0, 1.0)
    sf.write(str(path), x, int(sr), format="FLAC", subtype="PCM_16")


def build_scene(spec: SceneSpec, out_dir: Path) -> dict[str, Path]:
    """Generate one scene into ``out_dir``; returns the paths written.

    Starts from Blender's factory settings (the running ``bpy`` module's
    current file is replaced).
    """
    import bpy
    import numpy as np

    from dance_keypose.blender import read, timing
    from dance_keypose_synth import GENERATOR_VERSION, make_scenario
    from dance_keypose_synth.scene import build_scene_from_scenario

    out_dir = Path(out_dir).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {"blend": out_dir / f"{spec.name}.blend", "audio": out_dir / f"{spec.name}.flac",
             "truth": out_dir / f"{spec.name}.truth.json"}

    bpy.ops.wm.read_homefile(use_factory_startup=True)
    scene = bpy.context.scene
    for obj in list(bpy.data.objects):  # the default cube, camera and light
        bpy.data.objects.remove(obj, do_unlink=True)
    scene.name = spec.name
    scene.render.filepath = "//render/"  # not the factory /tmp/
    scenario = make_scenario(spec.scenario, seed=spec.seed, fps=spec.fps, sr=spec.sr, drift=spec.drift)
    # build beside the result (Blender remembers the folder it imported from, relative to the .blend),
    # then delete the intermediate BVH and audio
    scratch = [out_dir / f"{ARMATURE_NAME}.bvh", out_dir / f"{ARMATURE_NAME}.flac"]
    clash = [p for p in scratch if p.exists()]
    if clash:
        raise FileExistsError(f"{', '.join(map(str, clash))} would be overwritten: move it away first")
    try:
        armature, strip = build_scene_from_scenario(scenario, workdir=out_dir, scene=scene, name=ARMATURE_NAME)
        _write_music(scenario.samples, scenario.sr, paths["audio"])
        sound = strip.sound
        sound.filepath = str(paths["audio"])  # made relative (//name.flac) by the save below
        sound.name = paths["audio"].name
        strip.name = "Music"

        frame0, frame_last = read.take_frame_range(armature)
        fps = timing.fps_eff(scene)
        beat_frames = timing.audio_time_to_frame(scene, strip, scenario.beat_times_s)
        key_take_s = [float(t) for t in scenario.key_pose_times_s]
        truth = {
            "scene": spec.name,
            "description": spec.description,
            "scenario": spec.scenario,
            "seed": spec.seed,
            "generator_version": GENERATOR_VERSION,
            "layout_version": LAYOUT_VERSION,
            "licence": "CC0-1.0",
            "fps": round(float(fps), TRUTH_DECIMALS),
            "sr": int(scenario.sr),
            "tempo_bpm": round(float(scenario.tempo_bpm), TRUTH_DECIMALS),  # at the start
            "tempo_drift": round(float(scenario.drift), TRUTH_DECIMALS),  # peak relative change
            # the drifting music's average: 60 s over the mean beat interval
            "tempo_mean_bpm": round(60.0 / float(np.mean(np.diff(scenario.beat_times_s))), TRUTH_DECIMALS),
            "armature": armature.name,
            "sound_strip": strip.name,
            "audio": paths["audio"].name,
            "take_frames": [int(frame0), int(frame_last)],
            "beats": {
                "audio_s": _rounded(scenario.beat_times_s),
                "frames": _rounded(beat_frames),
            },
            "key_poses": {
                "take_s": _rounded(key_take_s),
                "frames": [int(round(frame0 + t * fps)) for t in key_take_s],
            },
        }
        bpy.context.preferences.filepaths.use_relative_paths = True
        bpy.context.preferences.filepaths.save_version = 0  # no <name>.blend1 backups
        bpy.ops.wm.save_as_mainfile(filepath=str(paths["blend"]), compress=True, relative_remap=True,
                                    copy=False)
    finally:
        for path in scratch:
            path.unlink(missing_ok=True)
    paths["truth"].write_text(json.dumps(truth, indent=1) + "\n", encoding="utf-8")
    return paths


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="scenes to build (default: all): "
                        + ", ".join(s.name for s in SCENES))
    parser.add_argument("--out", type=Path, default=HERE, help="folder to write (default: sample_scenes/)")
    args = parser.parse_args(argv)
    known = {s.name: s for s in SCENES}
    unknown = [n for n in args.names if n not in known]
    if unknown:
        parser.error(f"unknown scene(s) {', '.join(unknown)}; known: {', '.join(known)}")
    os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="dkp-blender-user-"))
    import bpy

    print(f"Blender {bpy.app.version_string}")
    for spec in (known[n] for n in args.names) if args.names else SCENES:
        paths = build_scene(spec, args.out)
        sizes = ", ".join(f"{p.name} {p.stat().st_size / 1e3:.0f} kB" for p in paths.values())
        print(f"{spec.name}: {sizes}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
