"""Benchmark: the whole "Detect Key Poses" run in Blender on a 3-minute take at 120 fps.

Usage::

    .venv/bin/python tools/bench_blender.py [--runs N] [--seconds S] [--fps F]

Builds (once, not timed) the synthetic dancer (``clean`` scenario lengthened to ``--seconds``; a
25-bone BVH rig imported with Blender's importer) and its music as a sound strip, then times
``dance_keypose.blender.run.detect_key_poses_in_scene`` — read the strip's audio, track the
beats, read the take (fast path), detect the key poses, write markers, pose assets and curves —
``--runs`` times (>= 3) and reports the median, excluding Blender's start-up. In the same run it
reads the same joints by stepping ``scene.frame_set`` through every frame and reports the ratio
to the fast read. Prints a markdown table and writes ``out/bench/blender.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="dkp-bench-user-"))

#: Issue 4: the whole run in at most this, median (s).
TARGET_S = 1.0  # issue 9: the whole Detect Key Poses on a 3-minute 120 fps take under 1 s


def _stage_times(scene, arm, options) -> tuple[dict, object]:
    """Each stage of the run once, on its own: ({stage: seconds}, the take read by the fast path)."""
    from dance_keypose.blender import bones, read
    from dance_keypose.core.beats import track_beats
    from dance_keypose.core.keyposes import detect_key_poses

    out = {}
    t0 = time.perf_counter()
    strip = read.find_sound_strip(scene)
    audio = read.read_strip_audio(scene, strip)
    out["read_audio_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    beats = track_beats(audio.samples, sr=audio.sr, params=options.beat)
    out["track_beats_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    take = read.read_take(scene, arm, bones.map_bones(arm), frame_range=options.frame_range)
    out["read_take_fast_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    detect_key_poses(take.positions, fps=take.fps, beat_times_s=beats.beat_times_s, params=options.keypose)
    out["detect_key_poses_s"] = time.perf_counter() - t0
    return out, take


def _frame_set_read(scene, arm, take) -> tuple[float, float]:
    """Read the take's role joints by ``frame_set`` on every frame: (seconds, max |diff| to fast, m)."""
    names = {role: bone for role, bone in take.bones.items()}
    pbs = {role: arm.pose.bones[bone] for role, bone in names.items()}
    world = np.array(arm.matrix_world)
    unit_m = scene.unit_settings.scale_length
    out = {role: np.empty((take.frames.size, 3)) for role in names}
    old = scene.frame_current
    t0 = time.perf_counter()
    try:
        for i, frame in enumerate(take.frames):
            scene.frame_set(int(frame))
            for role, pb in pbs.items():
                out[role][i] = pb.head
    finally:
        scene.frame_set(old)
    seconds = time.perf_counter() - t0
    diff = 0.0
    for role, heads in out.items():
        w = (heads @ world[:3, :3].T + world[:3, 3]) * unit_m
        diff = max(diff, float(np.max(np.abs(w - take.positions[role]))))
    return seconds, diff


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=180.0)
    ap.add_argument("--fps", type=float, default=120.0)
    ap.add_argument("--sr", type=int, default=32000, help="music sample rate (Hz)")
    args = ap.parse_args(argv)
    runs = max(3, args.runs)

    t_start = time.perf_counter()
    import bpy

    from dance_keypose.blender import run
    from dance_keypose.run_options import RunOptions
    from dance_keypose_synth import make_scenario
    from dance_keypose_synth.scene import build_scene_from_scenario

    startup_s = time.perf_counter() - t_start
    bpy.ops.wm.read_homefile(use_factory_startup=True)
    n_beats = int(np.ceil(args.seconds * 85 / 60)) + 1
    scenario = make_scenario("clean", seed=0, fps=args.fps, sr=args.sr, n_beats=n_beats)
    from dance_keypose.registration import properties_registered

    with tempfile.TemporaryDirectory(prefix="dkp-bench-") as workdir, properties_registered():
        t0 = time.perf_counter()
        arm, strip = build_scene_from_scenario(scenario, workdir=workdir)
        build_s = time.perf_counter() - t0
        scene = bpy.context.scene
        n_frames = int(round(args.seconds * args.fps))  # exactly --seconds of the take
        frame_range = (scene.frame_start, scene.frame_start + n_frames - 1)
        options = RunOptions(armature=arm.name, frame_range=frame_range)
        run.detect_key_poses_in_scene(scene, options)  # warm-up (imports, caches)
        times, result = [], None
        for _ in range(runs):
            t0 = time.perf_counter()
            result = run.detect_key_poses_in_scene(scene, options)
            times.append(time.perf_counter() - t0)
        from dance_keypose.report import report_dict

        read_method = report_dict(result)["params"]["read_method"]  # while the scene is alive
        stages, take = _stage_times(scene, arm, options)
        frame_set_s, frame_set_diff_m = _frame_set_read(scene, arm, take)
        audio_s = float(scenario.samples.shape[0]) / scenario.sr
        n_bones = len(arm.data.bones)
        bpy.ops.wm.read_homefile(use_factory_startup=True)  # let go of the files before they are deleted

    median = statistics.median(times)
    stages["write_and_rest_s"] = max(0.0, median - sum(stages.values()))
    ratio = frame_set_s / stages["read_take_fast_s"]
    result = {
        "bench": "blender", "python": platform.python_version(), "bpy": bpy.app.version_string,
        "numpy": np.__version__, "machine": platform.machine(), "cpus": os.cpu_count(),
        "take_s": n_frames / args.fps, "fps": args.fps, "n_frames": int(n_frames), "n_bones": n_bones,
        "audio_s": audio_s, "sr": args.sr, "runs": runs,
        "detect_key_poses_run_median_s": median, "detect_key_poses_run_times_s": times,
        "target_s": TARGET_S, "meets_target": median <= TARGET_S,
        "n_beats": int(result.beats.frames.size), "n_key_poses": int(result.key_pose_frames().size),
        "stages_s": stages, "frame_set_read_s": frame_set_s, "frame_set_over_fast_ratio": ratio,
        "frame_set_vs_fast_max_diff_m": frame_set_diff_m, "read_method": read_method,
        "bpy_import_s": startup_s, "scene_build_s": build_s,
    }
    out = ROOT / "out" / "bench" / "blender.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")

    print(f"Detect Key Poses in Blender {bpy.app.version_string} (Python {platform.python_version()}), "
          f"{n_frames} frames ({n_frames / args.fps:.0f} s at {args.fps:g} fps), {n_bones} bones, "
          f"{audio_s:.0f} s of music at {args.sr} Hz; median of {runs} runs\n")
    print("| measure | seconds |")
    print("|---|---:|")
    print(f"| whole run (`detect_key_poses_in_scene`), median | {median:.3f} |")
    print(f"| whole run, fastest of {runs} | {min(times):.3f} |")
    print(f"| target | {TARGET_S:.3f} |")
    for name, value in stages.items():
        print(f"| stage: {name[:-2].replace('_', ' ')} | {value:.3f} |")
    print(f"| same joints by `frame_set` on every frame | {frame_set_s:.3f} |")
    print(f"| ratio frame_set / fast read | {ratio:.1f}x |")
    print(f"\nbeats {result['n_beats']}, key poses {result['n_key_poses']}, fast vs frame_set "
          f"max diff {frame_set_diff_m:.2e} m; written {out.relative_to(ROOT)}")
    return 0 if median <= TARGET_S else 1


if __name__ == "__main__":
    try:
        code = main(sys.argv[1:])
    except SystemExit as exc:  # argparse: --help (0) or bad usage (2)
        code = exc.code if isinstance(exc.code, int) else 2
    except BaseException:  # noqa: BLE001 - print it, then leave without the exit hang
        import traceback

        traceback.print_exc()
        code = 2
    sys.stdout.flush()
    sys.stderr.flush()
    # bpy 4.5 as a module can hang at interpreter exit after a large scene; everything is written.
    os._exit(code)
