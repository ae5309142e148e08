"""Benchmark: a 3-minute take at 120 fps (21,600 frames, 25 joints) to key poses.

Usage::

    .venv/bin/python tools/bench_keyposes.py [--runs N] [--seconds S] [--fps F]

The take is the synthetic dancer (``clean`` scenario lengthened to ``--seconds``), its 25 joints
computed by FK once before timing; the 18 joints that carry a body role go to
``detect_key_poses`` (true beats). Reports the median wall time over ``--runs`` runs (>= 5) for
every mode with the defaults, and for ``paper*`` (``paper`` with the paper's settings: world-space
CM, absolute thresholds; the baseline of the same run), prints a markdown table and writes
``out/bench/keyposes.json``.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dance_keypose.core.keyposes import detect_key_poses  # noqa: E402
from dance_keypose.core.params import STOP_MODES, KeyPoseParams  # noqa: E402
from dance_keypose_synth import make_scenario  # noqa: E402

TARGET_S = 0.1


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--seconds", type=float, default=180.0)
    ap.add_argument("--fps", type=float, default=120.0)
    args = ap.parse_args(argv)
    runs = max(5, args.runs)

    n_beats = int(np.ceil(args.seconds * 85 / 60)) + 1
    sc = make_scenario("clean", seed=0, fps=args.fps, with_music=False, n_beats=n_beats)
    take = sc.take
    n_keep = int(round(args.seconds * args.fps))  # exactly --seconds of frames
    joints = take.joint_positions()[:n_keep]  # (T, 25, 3)
    beats = sc.beat_times_s[sc.beat_times_s < n_keep / args.fps]
    index = {n: i for i, n in enumerate(take.joint_names)}
    positions = {role: np.ascontiguousarray(joints[:, index[j]]) for role, j in take.role_joints.items()}
    n_frames, n_joints = joints.shape[:2]

    rows = []
    runs_of = {mode: KeyPoseParams(mode=mode) for mode in STOP_MODES}
    runs_of["paper*"] = KeyPoseParams(cm_frame="world", thresholds="absolute")  # the paper's settings, baseline
    for mode, params in runs_of.items():
        detect_key_poses(positions, fps=take.fps, beat_times_s=beats, params=params)  # warm-up
        times = []
        for _ in range(runs):
            t0 = time.perf_counter()
            res = detect_key_poses(positions, fps=take.fps, beat_times_s=beats, params=params)
            times.append(time.perf_counter() - t0)
        rows.append({"mode": mode, "median_s": statistics.median(times), "min_s": min(times),
                     "max_s": max(times), "runs": runs, "n_key_poses": int(res.key_pose_times_s.size)})

    print(f"Key poses: {n_frames} frames at {take.fps:g} fps ({n_frames / take.fps:.0f} s), "
          f"{n_joints} joints ({len(positions)} with a role), {beats.size} beats; "
          f"median of {runs} runs; target <= {TARGET_S} s (mode paper)\n")
    print("| mode | median (s) | min (s) | max (s) | key poses |")
    print("| --- | --- | --- | --- | --- |")
    for r in rows:
        print(f"| {r['mode']} | {r['median_s']:.4f} | {r['min_s']:.4f} | {r['max_s']:.4f} | {r['n_key_poses']} |")
    paper = rows[0]["median_s"]
    ok = paper <= TARGET_S
    print(f"\npaper: {paper:.4f} s -> {'OK' if ok else 'OVER TARGET'}")

    out = ROOT / "out" / "bench"
    out.mkdir(parents=True, exist_ok=True)
    report = {
        "bench": "keyposes", "n_frames": n_frames, "fps": take.fps, "n_joints": n_joints,
        "n_roles": len(positions), "n_beats": int(beats.size), "runs": runs,
        "target_s": TARGET_S, "ok": ok, "modes": rows,
        "machine": {"python": platform.python_version(), "numpy": np.__version__,
                    "platform": platform.platform()},
    }
    (out / "keyposes.json").write_text(json.dumps(report, indent=2) + "\n")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
