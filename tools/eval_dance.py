"""Key poses on the real dance takes in ../shared/data/dance (no key-pose annotations exist).

Usage::

    .venv/bin/python tools/eval_dance.py [--data DIR] [--json OUT]

For each take folder (``skeletons.json``, ``config.json``, ``audio.mp3``): joint positions in
centimetres, y up, are turned into metres, z up (``(x, y, z) -> (x, -z, y) / 100``); beats come
from :func:`dance_keypose.core.beats.track_beats` on the music segment that the motion covers
(motion frame 0 plays at music time ``start_position / 25`` s). Prints, for every mode, key poses
per minute and how still the body is at the key poses: the whole-body speed (mean of the five
part speeds) at the key poses divided by the take's median whole-body speed, next to the same
ratio at as many beats drawn at random (seeded, 500 draws: 5th percentile and median). Skips
(exit 0) when the data is absent.

Joints (``/work/shared/data/README.md``): 0, 1 head; 3-4-5-6 shoulder-elbow-wrist-hand of one arm,
12-13-14-15 the other; 7-8-9 hip-knee-ankle of one leg with 10, 11 toe/heel points, 16-17-18 the
other with 19, 20. Which side is left is not established: the mapping takes the first of each pair
as ``_l``. Every speed, and so every key pose, is unchanged by swapping the sides (the body frame's
x and y axes flip together; ``tests/core/test_keyposes.py`` checks this), so the choice does not
matter.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dance_keypose.core.keyposes import detect_key_poses  # noqa: E402
from dance_keypose.core.params import MODES, PARTS, KeyPoseParams  # noqa: E402

DATA = ROOT.parent / "shared" / "data" / "dance"
MOTION_FPS = 25.0  # the dataset's frame rate (its README)

#: role -> joint index, or a pair of indices whose midpoint stands for the role.
JOINTS = {
    "hip_l": 7, "hip_r": 16, "waist": (7, 16),
    "hand_l": 6, "hand_r": 15, "foot_l": 9, "foot_r": 18,
    "shoulder_l": 3, "shoulder_r": 12, "elbow_l": 4, "elbow_r": 13,
    "knee_l": 8, "knee_r": 17,
    "toe_l": (10, 11), "toe_r": (19, 20),  # toe and heel are not told apart: mid-foot
    "head": (0, 1), "neck": (3, 12),  # mid-shoulders stands for the cervicale
}


def load_take(folder: Path) -> tuple[dict, float, int]:
    """Positions role -> (T, 3) metres z up, the music offset (s) and the frame count."""
    data = json.loads((folder / "skeletons.json").read_text())
    config = json.loads((folder / "config.json").read_text())
    skel = np.asarray(data["skeletons"], dtype=float) + np.asarray(data["center"], dtype=float)[:, None, :]
    n = min(int(data["length"]), skel.shape[0], int(config["end_position"]) - int(config["start_position"]))
    skel = skel[:n]
    zup = np.stack([skel[..., 0], -skel[..., 2], skel[..., 1]], axis=-1) / 100.0  # cm y-up -> m z-up
    pos = {}
    for role, j in JOINTS.items():
        pos[role] = zup[:, j] if isinstance(j, int) else 0.5 * (zup[:, j[0]] + zup[:, j[1]])
    return pos, int(config["start_position"]) / MOTION_FPS, n


def beats_for(folder: Path, offset_s: float, duration_s: float):
    """Beat times (s, motion time) tracked on the music segment the motion covers."""
    from dance_keypose.core.audio import load_audio
    from dance_keypose.core.beats import track_beats

    samples, sr = load_audio(folder / "audio.mp3")
    i0 = int(round(offset_s * sr))
    i1 = int(round((offset_s + duration_s) * sr))
    result = track_beats(samples[i0:i1], sr=sr)
    return result.beat_times_s, result.tempo_bpm


def stillness(res, beats: np.ndarray, *, draws: int = 500, seed: int = 0) -> dict:
    """Whole-body speed at the key poses against as many random beats (seeded), relative to the median.

    The whole-body speed is the mean of the five part speeds. ``random_ratio_p5`` and
    ``random_ratio_median`` are the 5th percentile and the median, over ``draws`` random choices of
    ``n_key`` beats (without replacement), of the median ratio at those beats: a key-pose ratio
    below ``random_ratio_p5`` means the key poses are stiller than beats picked at random.
    """
    body_speed = np.mean([res.speeds[p] for p in PARTS], axis=0)  # m/s
    median = float(np.median(body_speed))
    n_key = int(res.key_pose_indices.size)
    at_keys = body_speed[res.key_pose_indices] / median if n_key else np.zeros(0)
    beat_idx = np.unique(np.clip(np.rint(beats * res.fps).astype(int), 0, body_speed.size - 1))
    rand = None
    if n_key and beat_idx.size >= n_key:
        rng = np.random.default_rng(seed)
        rand = np.array([np.median(body_speed[rng.choice(beat_idx, n_key, replace=False)]) / median
                         for _ in range(draws)])
    return {
        "median_body_speed_mps": median,
        "key_ratio_median": float(np.median(at_keys)) if n_key else None,
        "key_ratio_max": float(np.max(at_keys)) if n_key else None,
        "random_ratio_p5": float(np.percentile(rand, 5)) if rand is not None else None,
        "random_ratio_median": float(np.median(rand)) if rand is not None else None,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DATA)
    ap.add_argument("--json", type=Path, default=None, help="also write the figures here")
    ap.add_argument("--auto", action="store_true", help="scale the thresholds from each take (auto_thresholds)")
    args = ap.parse_args(argv)
    folders = sorted(p for p in args.data.glob("*") if (p / "skeletons.json").is_file()) if args.data.is_dir() else []
    if not folders:
        print(f"skipped: no dance takes in {args.data} (the real data lives in ../shared, never in the repo)")
        return 0
    report = {}
    for folder in folders:
        pos, offset_s, n = load_take(folder)
        duration_s = n / MOTION_FPS
        beats, tempo = beats_for(folder, offset_s, duration_s)
        print(f"\n### {folder.name}: {n} frames at {MOTION_FPS:g} fps ({duration_s:.1f} s), "
              f"music from {offset_s:.2f} s, {beats.size} tracked beats"
              + (f" ({tempo:.1f} BPM)" if tempo else ""))
        print("| mode | key poses | per minute | speed at key / median (median, max) "
              "| as many random beats (5th pct, median) |")
        print("| --- | --- | --- | --- | --- |")
        report[folder.name] = {"frames": n, "beats": int(beats.size), "tempo_bpm": tempo, "modes": {}}
        for mode in MODES:
            res = detect_key_poses(pos, fps=MOTION_FPS, beat_times_s=beats, params=KeyPoseParams(mode=mode, auto_thresholds=args.auto))
            st = stillness(res, beats)
            per_min = res.key_pose_times_s.size / (duration_s / 60.0)
            kr = "-" if st["key_ratio_median"] is None else f"{st['key_ratio_median']:.2f}, {st['key_ratio_max']:.2f}"
            ob = "-" if st["random_ratio_p5"] is None else f"{st['random_ratio_p5']:.2f}, {st['random_ratio_median']:.2f}"
            print(f"| {mode} | {res.key_pose_times_s.size} | {per_min:.1f} | {kr} | {ob} |")
            report[folder.name]["modes"][mode] = {"key_poses": int(res.key_pose_times_s.size),
                                                  "per_minute": per_min, **st,
                                                  "cm_method": res.cm_method, "warnings": list(res.warnings)}
            if mode == "paper":
                report[folder.name]["thresholds"] = dict(res.thresholds)
                report[folder.name]["median_speed_mps"] = {p: float(np.median(res.speeds[p])) for p in PARTS}
        print("median part speeds (m/s): " + ", ".join(
            f"{p} {v:.2f}" for p, v in report[folder.name]["median_speed_mps"].items()))
        thr = report[folder.name]["thresholds"]
        print(f"thresholds: min {thr['min_speed_mps']:.3f} m/s, max {thr['max_speed_mps']:.3f} m/s, "
              f"foot {thr['foot_length_m']:.3f} m, beat window ±{thr['window_s']:.3f} s (scale {thr['scale']:.2f})")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
