"""Benchmark: takes per minute of ``detect`` in batch, and the fixed cost of each take.

Usage::

    .venv/bin/python tools/bench_throughput.py [--runs N] [--takes-short N] [--takes-long N]

Builds (not timed) two synthetic takes — the ``clean`` dancer at 120 fps with its music at
44.1 kHz, 30 s and 180 s long — saved as ``.blend`` files, and copies each into a batch folder.
Then, ``--runs`` times in turn (medians reported):

- **batch**: the whole command ``python -m dance_keypose detect FOLDER --out-dir OUT --jobs J``
  for J = 1 and 2 and both lengths, wall time from start to exit -> takes per minute. Each take
  runs in a fresh spawned process (the bpy-module batch), so every take pays the start-up below.
- **fixed cost**: a process that starts Python and imports bpy and dance_keypose; and, inside one
  process, the three steps every take does — open the ``.blend``, run
  ``detect_key_poses_in_scene``, save the result (``save_as_mainfile(copy=True)``). Inside a real
  Blender (``blender -b --command dance_keypose detect``, the farm's tasks) takes run one after
  another in that process: a task pays start-up once, then open + run + save per take.

Every measure records wall seconds and CPU seconds (user + system of the command and its children,
``getrusage``; ``process_time`` in this process). Wall time is what this machine gave; CPU time
per take is what a core that does nothing else needs, so the sizing (10,000 three-minute takes
in 8 hours) is taken from CPU time, and the load average before and after is recorded beside it.
Writes ``out/bench/throughput.json`` and prints the tables of BENCHMARKS.md. Takes about 5
minutes on 2 free cores (POSIX only: ``resource``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="dkp-bench-user-"))

FPS = 120.0
SR = 44100
LENGTHS_S = (30.0, 180.0)
#: The sizing question: this many takes of LENGTHS_S[-1] in this many hours.
LIBRARY_TAKES, WINDOW_H = 10_000, 8.0
IMPORTS = "import bpy, dance_keypose.cli.detect, dance_keypose.blender.run"
#: What every take does inside one Blender process.
STEPS = ("open", "run", "save")


def build_take(seconds: float, folder: Path) -> Path:
    """Save a synthetic take of ``seconds`` (its music beside it) as ``folder/take_00.blend``."""
    import bpy
    import numpy as np

    from dance_keypose_synth import make_scenario
    from dance_keypose_synth.scene import build_scene_from_scenario

    bpy.ops.wm.read_homefile(use_factory_startup=True)
    n_beats = int(np.ceil(seconds * 85 / 60)) + 1
    scenario = make_scenario("clean", seed=0, fps=FPS, sr=SR, n_beats=n_beats)
    build_scene_from_scenario(scenario, workdir=folder, name=f"Dancer{seconds:.0f}")
    scene = bpy.context.scene
    scene.frame_end = scene.frame_start + int(round(seconds * FPS)) - 1  # exactly `seconds` of take
    path = folder / "take_00.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path), check_existing=False)
    bpy.ops.wm.read_homefile(use_factory_startup=True)
    return path


def in_process_steps(blend: Path, out: Path) -> dict:
    """Wall and CPU seconds of open, detect run and save of one take, in this process."""
    import bpy

    from dance_keypose.blender import run
    from dance_keypose.registration import properties_registered
    from dance_keypose.run_options import RunOptions

    marks = [(time.perf_counter(), time.process_time())]
    bpy.ops.wm.open_mainfile(filepath=str(blend), load_ui=False)
    marks.append((time.perf_counter(), time.process_time()))
    with properties_registered():  # the run keeps its settings and results on Scene.dance_keypose
        result = run.detect_key_poses_in_scene(bpy.context.scene, RunOptions())
    marks.append((time.perf_counter(), time.process_time()))
    bpy.ops.wm.save_as_mainfile(filepath=str(out), check_existing=False, copy=True)
    marks.append((time.perf_counter(), time.process_time()))
    bpy.ops.wm.read_homefile(use_factory_startup=True)
    out_row = {"n_key_poses": len(result.key_pose_frames())}
    for i, step in enumerate(STEPS):
        out_row[f"{step}_s"] = marks[i + 1][0] - marks[i][0]
        out_row[f"{step}_cpu_s"] = marks[i + 1][1] - marks[i][1]
    return out_row


def timed(cmd: list[str], **kwargs) -> tuple[float, float]:
    """(wall s, CPU s) of a whole command: start to exit, user + system of it and its children."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, **kwargs)
    seconds = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd[:6])} ... exited {done.returncode}: {done.stderr[-1500:]}")
    return seconds, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def batch(takes: list[Path], out: Path, jobs: int) -> tuple[float, float]:
    """(wall s, CPU s) of ``detect FOLDER --out-dir OUT --jobs J`` over the takes' folder."""
    shutil.rmtree(out, ignore_errors=True)
    (folder,) = {t.parent for t in takes}
    measured = timed([sys.executable, "-m", "dance_keypose", "detect", str(folder), "--out-dir", str(out),
                      "--jobs", str(jobs)], cwd=ROOT)
    reports = list(out.glob("*_keyposes.json"))
    if len(reports) != len(takes):
        raise RuntimeError(f"batch wrote {len(reports)} reports for {len(takes)} takes")
    return measured


def sizing(per_min: float) -> dict:
    need = LIBRARY_TAKES / (WINDOW_H * 60)
    return {"takes_per_min": per_min, "takes_in_window": per_min * WINDOW_H * 60,
            "needed_per_min": need, "units_needed": math.ceil(need / per_min)}


def measure(args) -> dict:
    """Build the takes, run every measure ``args.runs`` times in turn; the samples."""
    work = Path(tempfile.mkdtemp(prefix="dkp-throughput-"))
    samples: dict[str, list[float]] = {}
    steps: dict[str, list[dict]] = {f"{s:.0f}s": [] for s in LENGTHS_S}
    counts = {LENGTHS_S[0]: args.takes_short, LENGTHS_S[1]: args.takes_long}
    try:
        masters, takes = {}, {}
        for s in LENGTHS_S:  # the copies beside the first take: its music is found at the same place
            masters[s] = build_take(s, work / f"batch_{s:.0f}s")
            takes[s] = [masters[s]] + [Path(shutil.copy2(masters[s], masters[s].with_name(f"take_{i:02d}.blend")))
                                       for i in range(1, counts[s])]
        in_process_steps(masters[LENGTHS_S[0]], work / "warm.blend")  # warm-up: imports, caches
        for r in range(max(3, args.runs)):  # every measure once per round: drift spreads over all
            for key, cmd in (("python_start", [sys.executable, "-c", "pass"]),
                             ("start_and_imports", [sys.executable, "-c", IMPORTS])):
                wall_s, cpu_s = timed(cmd, cwd=ROOT)
                samples.setdefault(f"{key}_s", []).append(wall_s)
                samples.setdefault(f"{key}_cpu_s", []).append(cpu_s)
            for s in LENGTHS_S:
                steps[f"{s:.0f}s"].append(in_process_steps(masters[s], work / f"result_{s:.0f}s.blend"))
                for jobs in (1, 2):
                    wall_s, cpu_s = batch(takes[s], work / f"out_{s:.0f}s_{jobs}", jobs)
                    samples.setdefault(f"batch_{s:.0f}s_jobs{jobs}_s", []).append(wall_s)
                    samples.setdefault(f"batch_{s:.0f}s_jobs{jobs}_cpu_s", []).append(cpu_s)
            print(f"round {r + 1} done", file=sys.stderr, flush=True)
    finally:
        import bpy

        bpy.ops.wm.read_homefile(use_factory_startup=True)
        shutil.rmtree(work, ignore_errors=True)
    return {"samples": samples, "steps": steps, "counts": {f"{s:.0f}s": n for s, n in counts.items()}}


def summarise(raw: dict, *, chunk: int) -> dict:
    """Medians, takes per minute (wall, and per dedicated core from CPU time) and the sizing."""
    med = {k: statistics.median(v) for k, v in raw["samples"].items()}
    per_take = {length: {k: statistics.median(row[k] for row in rows) for k in rows[0] if k.endswith("_s")}
                for length, rows in raw["steps"].items()}
    throughput = {}
    for length, n in raw["counts"].items():
        for jobs in (1, 2):
            wall_s, cpu_s = med[f"batch_{length}_jobs{jobs}_s"], med[f"batch_{length}_jobs{jobs}_cpu_s"]
            throughput[f"{length}_jobs{jobs}"] = {
                "takes": n, "wall_s": wall_s, "cpu_s": cpu_s, "takes_per_min": n / wall_s * 60,
                "cpu_s_per_take": cpu_s / n, "takes_per_min_per_core": n / cpu_s * 60}
    long = f"{LENGTHS_S[-1]:.0f}s"
    in_blender_cpu_s = sum(per_take[long][f"{step}_cpu_s"] for step in STEPS)
    task_cpu_s = med["start_and_imports_cpu_s"] + chunk * in_blender_cpu_s  # one farm task of `chunk` takes
    sizes = {
        "farm_worker_per_core": sizing(chunk / task_cpu_s * 60),
        "pip_batch_per_core": sizing(throughput[f"{long}_jobs1"]["takes_per_min_per_core"]),
        "pip_batch_jobs2_measured": sizing(throughput[f"{long}_jobs2"]["takes_per_min"]),
    }
    return {"medians_s": med, "per_take_in_process_s": per_take, "throughput": throughput,
            "farm_task_cpu_s": task_cpu_s, "sizing": sizes}


def print_tables(result: dict) -> None:
    med, per_take, sizes = result["medians_s"], result["per_take_in_process_s"], result["sizing"]
    long = f"{LENGTHS_S[-1]:.0f}s"
    print(f"bpy {result['bpy']} (Python {result['python']}), {result['cpus']} cores, load average "
          f"{result['load_before'][0]:.1f} -> {result['load_after'][0]:.1f}; takes at {FPS:g} fps, music at "
          f"{SR} Hz; medians of {result['runs']} runs\n")
    print("| batch `detect FOLDER --jobs J` | takes | wall s | takes/min (wall) | CPU s/take "
          "| takes/min per free core |")
    print("|---|---:|---:|---:|---:|---:|")
    for key, t in result["throughput"].items():
        length, jobs = key.split("_jobs")
        print(f"| {length[:-1]} s takes, --jobs {jobs} | {t['takes']} | {t['wall_s']:.1f} | {t['takes_per_min']:.1f} "
              f"| {t['cpu_s_per_take']:.2f} | {t['takes_per_min_per_core']:.1f} |")
    print("\n| fixed cost per take (wall s / CPU s) | 30 s take | 3 min take |")
    print("|---|---:|---:|")
    for key, label in (("python_start", "process start (Python)"),
                       ("start_and_imports", "start + import bpy, dance_keypose")):
        cell = f"{med[key + '_s']:.2f} / {med[key + '_cpu_s']:.2f}"
        print(f"| {label} | {cell} | {cell} |")
    for step in STEPS:
        cells = [f"{per_take[n][step + '_s']:.2f} / {per_take[n][step + '_cpu_s']:.2f}" for n in ("30s", long)]
        label = "the detection run itself (not fixed)" if step == "run" else f"{step} the .blend"
        print(f"| {label} | {cells[0]} | {cells[1]} |")
    need = sizes["farm_worker_per_core"]["needed_per_min"]
    print(f"\nsizing: {LIBRARY_TAKES} takes of {LENGTHS_S[-1]:.0f} s in {WINDOW_H:g} h = {need:.1f} takes/min\n")
    print("| unit | takes/min | takes in 8 h | units for 10,000 in 8 h |")
    print("|---|---:|---:|---:|")
    labels = {"farm_worker_per_core": f"Flamenco worker on a free core, tasks of {result['chunk']} takes in "
                                      "Blender (from CPU time)",
              "pip_batch_per_core": "pip batch on a free core, one process per take (from CPU time)",
              "pip_batch_jobs2_measured": "pip batch --jobs 2 on this 2-core machine (wall, as measured)"}
    for key, label in labels.items():
        z = sizes[key]
        print(f"| {label} | {z['takes_per_min']:.1f} | {z['takes_in_window']:.0f} | {z['units_needed']} |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3, help="repetitions of every measure (>= 3)")
    ap.add_argument("--takes-short", type=int, default=8, help="takes in the 30 s batch")
    ap.add_argument("--takes-long", type=int, default=4, help="takes in the 3 min batch")
    ap.add_argument("--chunk", type=int, default=20, help="takes per farm task, for the sizing")
    args = ap.parse_args(argv)
    import bpy

    load_before = os.getloadavg()
    raw = measure(args)
    result = {"bench": "throughput", "python": platform.python_version(), "bpy": bpy.app.version_string,
              "machine": platform.machine(), "cpus": os.cpu_count(), "runs": max(3, args.runs),
              "fps": FPS, "sr": SR, "chunk": args.chunk, "load_before": load_before,
              "load_after": os.getloadavg(), "samples_s": raw["samples"], "steps_samples": raw["steps"],
              "library": {"takes": LIBRARY_TAKES, "take_s": LENGTHS_S[-1], "window_h": WINDOW_H},
              **summarise(raw, chunk=args.chunk)}
    out = ROOT / "out" / "bench" / "throughput.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    print_tables(result)
    print(f"\nwritten {out.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    exit_code = 2
    try:
        exit_code = main(sys.argv[1:])
    except SystemExit as exc:  # argparse: --help (0) or bad usage (2)
        exit_code = exc.code if isinstance(exc.code, int) else 2
    except BaseException:  # noqa: BLE001 - os._exit below would swallow the traceback
        __import__("traceback").print_exc()
    finally:  # leave without the bpy module's exit teardown (it can hang after a large scene)
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(exit_code)
