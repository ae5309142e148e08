"""Key poses on the real takes in ../shared/data/dance: rates, stillness, and human move boundaries.

Usage::

    .venv/bin/python tools/eval_real.py [--data DIR] [--json OUT] [--draws N] [--why]

Takes (``/work/shared/data/README.md``; the data are read in place, never copied):

- ``salsa_3dlife_bertrand_c3_t1``: Kinect salsa, ``skdata`` (877, 3, 15) in mm, camera space with y
  up, :data:`SALSA_FPS` samples per second (measured, not stored); samples 0-87 and 876 untracked
  (all zeros: gaps); no audio: the 83 human beats of ``*feetcam-beats.txt`` moved into the Kinect
  clock by :data:`SALSA_BEAT_OFFSET_S` (those within the take); the 12 human move starts of the ``.svl`` file are the
  boundaries.
- Dance-with-Melody folders (``skeletons.json``, ``config.json``, ``audio.mp3``): positions in cm,
  y up, 25 fps; beats from :func:`dance_keypose.core.beats.track_beats` on the music segment that
  the motion covers (motion frame 0 plays at music time ``start_position / 25`` s); no boundaries.

Per take and mode (plus ``paper*``: ``paper`` with the paper's own settings, world-space CM and
absolute thresholds) it prints key poses per minute of tracked motion; stillness, the median
whole-body speed (mean of the five part speeds) at the key poses over the take's median; and,
where human boundaries exist, P/R/F of the key poses against them (``mir_eval.onset.f_measure``)
within a quarter beat and within one beat, next to the chance F of as many beats drawn at random
from the take's beats in the annotated span (seeded, median of ``--draws`` draws). ``--why`` also
prints, for the ``paper`` rows, why the key poses are (not) still (:func:`why`). Skips (exit 0)
when the data is absent.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dance_keypose.core.keyposes import detect_key_poses  # noqa: E402
from dance_keypose.core.params import PARTS, STOP_MODES, KeyPoseParams  # noqa: E402

DATA = ROOT.parent / "shared" / "data" / "dance"
MOTION_FPS = 25.0  # Dance-with-Melody frame rate (its README)
SALSA = "salsa_3dlife_bertrand_c3_t1"
SALSA_FPS = 24.0  # measured from the data (README: ~23.9-23.95 samples/s)
#: Kinect time = human beat time + offset. The README states the fit as "Kinect time = beat time -
#: 13.85 s", which puts every beat before the annotated moves (rms 10 s to the nearest move start);
#: adding it puts them on the moves (rms 95 ms), so the sign there is read as the clock difference.
SALSA_BEAT_OFFSET_S = 13.85
#: Kinect joint index per role (README: 0 head, 1 neck, 2-4 left shoulder/elbow/hand, 5-7 right,
#: 8 torso, 9-11 left hip/knee/foot, 12-14 right hip/knee/foot); pairs are midpoints.
SALSA_JOINTS = {"head": 0, "neck": 1, "shoulder_l": 2, "elbow_l": 3, "hand_l": 4, "shoulder_r": 5,
                "elbow_r": 6, "hand_r": 7, "chest": 8, "hip_l": 9, "knee_l": 10, "foot_l": 11,
                "hip_r": 12, "knee_r": 13, "foot_r": 14, "waist": (9, 12)}
#: Dance-with-Melody joint index per role (eval of issue 5; which side is left is unknown and
#: does not matter: every speed is unchanged by swapping the sides).
DWM_JOINTS = {
    "hip_l": 7, "hip_r": 16, "waist": (7, 16),
    "hand_l": 6, "hand_r": 15, "foot_l": 9, "foot_r": 18,
    "shoulder_l": 3, "shoulder_r": 12, "elbow_l": 4, "elbow_r": 13,
    "knee_l": 8, "knee_r": 17,
    "toe_l": (10, 11), "toe_r": (19, 20),  # toe and heel are not told apart: mid-foot
    "head": (0, 1), "neck": (3, 12),  # mid-shoulders stands for the cervicale
}
#: Rows per take: label -> KeyPoseParams fields.
ROWS = {**{m: {"mode": m} for m in STOP_MODES}, "paper*": {"mode": "paper", "cm_frame": "world",
                                                      "thresholds": "absolute"}}


def _roles(joints_m: np.ndarray, table: dict) -> dict:
    """role -> (T, 3) from joints (T, J, 3); a pair of indices is a midpoint."""
    return {r: joints_m[:, j] if isinstance(j, int) else 0.5 * (joints_m[:, j[0]] + joints_m[:, j[1]])
            for r, j in table.items()}


def load_take(folder: Path) -> tuple[dict, float, int]:
    """Dance-with-Melody: positions role -> (T, 3) metres z up, the music offset (s), the frame count."""
    data = json.loads((folder / "skeletons.json").read_text())
    config = json.loads((folder / "config.json").read_text())
    skel = np.asarray(data["skeletons"], dtype=float) + np.asarray(data["center"], dtype=float)[:, None, :]
    n = min(int(data["length"]), skel.shape[0], int(config["end_position"]) - int(config["start_position"]))
    skel = skel[:n]
    zup = np.stack([skel[..., 0], -skel[..., 2], skel[..., 1]], axis=-1) / 100.0  # cm y-up -> m z-up
    return _roles(zup, DWM_JOINTS), int(config["start_position"]) / MOTION_FPS, n


def beats_for(folder: Path, offset_s: float, duration_s: float):
    """Beat times (s, motion time) tracked on the music segment the motion covers, and the tempo."""
    from dance_keypose.core.audio import load_audio
    from dance_keypose.core.beats import track_beats

    samples, sr = load_audio(folder / "audio.mp3")
    i0 = int(round(offset_s * sr))
    i1 = int(round((offset_s + duration_s) * sr))
    result = track_beats(samples[i0:i1], sr=sr)
    return result.beat_times_s, result.tempo_bpm


def load_salsa(folder: Path) -> tuple[dict, np.ndarray, np.ndarray, int]:
    """Kinect salsa: positions (m, z up; NaN-free, zeros where untracked), beats and boundaries (s)."""
    from scipy.io import loadmat

    sk = np.asarray(loadmat(folder / "bertrand_c3_t1_kinect_1.mat")["skdata"], dtype=float)  # (T, 3, J) mm
    joints = np.transpose(sk, (0, 2, 1)) / 1000.0  # (T, J, 3) m, y up
    zup = np.stack([joints[..., 0], -joints[..., 2], joints[..., 1]], axis=-1)  # untracked zeros stay zeros
    beats = np.array([float(line.split()[0]) for line in (next(folder.glob("*beats.txt"))).read_text().split("\n")
                      if line.strip()]) + SALSA_BEAT_OFFSET_S
    n = zup.shape[0]
    beats = beats[(beats >= 0) & (beats <= (n - 1) / SALSA_FPS)]
    svl = next(folder.glob("*.svl")).read_text()
    starts = [int(f) for f, label in re.findall(r'<point frame="(\d+)" label="([^"]*)"', svl) if label != "end"]
    return _roles(zup, SALSA_JOINTS), beats, np.asarray(starts, dtype=float) / SALSA_FPS, n


def stillness(res, *, at: str = "beat") -> tuple[float, float]:
    """Median whole-body speed at the key poses over the take's median (tracked frames), and the median (m/s).

    ``at="beat"``: at the key poses' frames (their beats); ``at="pose"``: at the frames nearest to
    their held poses (``KeyPoseResult.pose_times_s``, halves up as the key frames), where the pose
    assets are sampled."""
    speed = np.mean([res.speeds[p] for p in PARTS], axis=0)
    tracked = ~res.cleaning.gap_frames
    median = float(np.median(speed[tracked]))
    if res.key_pose_indices.size == 0:
        return float("nan"), median
    idx = (res.key_pose_indices if at == "beat" else
           np.clip(np.floor(res.pose_times_s * res.fps + 0.5).astype(int), 0, speed.size - 1))
    return float(np.median(speed[idx])) / median, median


def why(res, beats) -> dict:
    """Why the key poses are (not) still, ``paper``-style: the whole-body speed over the take's median
    (1) by phase of the beat (10 bins, median, within the beats' span), (2) at the beats: how many are
    below 0.6, and (3) per key pose, at its beat frame, at the stillest frame within the beat's
    window (``thresholds["window_s"]``, by this measure) and at its held pose's frame (``pose_times_s``,
    stillest by the core's own measure, among the body's rest), with those frames' offsets."""
    speed = np.mean([res.speeds[p] for p in PARTS], axis=0) / stillness(res)[1]
    n = speed.size
    t = np.arange(n) / res.fps
    inside = (t >= beats[0]) & (t <= beats[-1])
    phase = (np.interp(t[inside], beats, np.arange(beats.size)) + 0.5) % 1.0  # 0.5 = on the beat
    bins = np.minimum((phase * 10).astype(int), 9)
    at = np.clip(np.floor(beats * res.fps + 0.5).astype(int), 0, n - 1)
    half = int(round(res.thresholds["window_s"] * res.fps))
    rows = []
    poses = np.clip(np.floor(res.pose_times_s * res.fps + 0.5).astype(int), 0, n - 1)
    for k, p in zip(res.key_pose_indices, poses):
        w = np.arange(max(0, k - half), min(n, k + half + 1))
        rows.append({"beat_s": float(k / res.fps), "at_beat": float(speed[k]), "stillest": float(speed[w].min()),
                     "offset_frames": int(w[np.argmin(speed[w])] - k), "at_pose": float(speed[p]),
                     "pose_offset_frames": int(p - k)})
    return {"by_phase": [float(np.median(speed[inside][bins == b])) for b in range(10)],
            "beats_below_0.6": int(np.sum(speed[at] < 0.6)), "beats": int(beats.size), "key_poses": rows}


def boundary_scores(keys_s, bounds_s, beats, *, draws: int, seed: int = 0) -> dict:
    """P/R/F of key poses vs boundaries within 1/4 beat and 1 beat, and the chance F of random beats."""
    import mir_eval

    beat_s = float(np.median(np.diff(beats)))
    span = (bounds_s.min() - beat_s / 2, bounds_s.max() + beat_s / 2)
    keys = np.asarray([k for k in keys_s if span[0] <= k <= span[1]])
    pool = beats[(beats >= span[0]) & (beats <= span[1])]
    out = {"n_keys_in_span": int(keys.size), "n_boundaries": int(bounds_s.size)}
    rng = np.random.default_rng(seed)
    for label, window in (("quarter", beat_s / 4), ("beat", beat_s)):
        f, p, r = mir_eval.onset.f_measure(bounds_s, keys, window=window) if keys.size else (0.0, 0.0, 0.0)
        chance = [mir_eval.onset.f_measure(bounds_s, np.sort(rng.choice(pool, min(keys.size, pool.size),
                                                                        replace=False)), window=window)[0]
                  for _ in range(draws)] if keys.size else [0.0]
        out[label] = {"P": p, "R": r, "F": f, "chance_F": float(np.median(chance))}
    return out


def evaluate(pos, fps, beats, minutes, bounds=None, *, draws: int) -> dict:
    """One row per :data:`ROWS` entry."""
    rows = {}
    for label, fields in ROWS.items():
        res = detect_key_poses(pos, fps=fps, beat_times_s=beats, params=KeyPoseParams(**fields))
        ratio, median = stillness(res)
        row = {"key_poses": int(res.key_pose_times_s.size), "per_minute": res.key_pose_times_s.size / minutes,
               "stillness": ratio, "stillness_at_pose": stillness(res, at="pose")[0], "median_body_speed_mps": median,
               "thresholds": {k: float(v) for k, v in res.thresholds.items()},
               "cleaning": res.cleaning.summary(), "warnings": list(res.warnings)}
        if bounds is not None:
            row["boundaries"] = boundary_scores(res.key_pose_times_s, bounds, beats, draws=draws)
        if label == "paper" and beats.size >= 2:
            row["why"] = why(res, beats)
        rows[label] = row
    return rows


def _fmt(b, key):
    if b is None:
        return "-"
    s = b[key]
    return f"{s['P']:.2f}/{s['R']:.2f}/{s['F']:.2f} ({s['chance_F']:.2f})"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DATA)
    ap.add_argument("--json", type=Path, default=None, help="also write the figures here")
    ap.add_argument("--draws", type=int, default=1000, help="random draws for the chance F (default: %(default)s)")
    ap.add_argument("--why", action="store_true", help="also print, for the paper rows, the body speed by "
                    "beat phase and at each key pose's beat and stillest frame of its window")
    args = ap.parse_args(argv)
    if not args.data.is_dir():
        print(f"skipped: no dance takes in {args.data} (the real data lives in ../shared, never in the repo)")
        return 0
    report = {}
    if (args.data / SALSA).is_dir():
        pos, beats, bounds, n = load_salsa(args.data / SALSA)
        tracked = int(np.sum(~np.all(pos["waist"] == 0, axis=1)))
        report[SALSA] = evaluate(pos, SALSA_FPS, beats, tracked / SALSA_FPS / 60.0, bounds, draws=args.draws)
    for folder in sorted(p for p in args.data.glob("*") if (p / "skeletons.json").is_file()):
        pos, offset_s, n = load_take(folder)
        beats, _tempo = beats_for(folder, offset_s, n / MOTION_FPS)
        report[folder.name] = evaluate(pos, MOTION_FPS, beats, n / MOTION_FPS / 60.0, draws=args.draws)
    if not report:
        print(f"skipped: no dance takes in {args.data}")
        return 0
    print("| take | mode | key poses | per minute | stillness at the beat | stillness at the held pose "
          "| P/R/F vs boundaries, 1/4 beat (chance F) | ±1 beat (chance F) |")
    print("| --- | --- | ---: | ---: | ---: | ---: | --- | --- |")
    for take, rows in report.items():
        for label, r in rows.items():
            b = r.get("boundaries")
            print(f"| {take} | {label} | {r['key_poses']} | {r['per_minute']:.1f} | {r['stillness']:.2f} | "
                  f"{r['stillness_at_pose']:.2f} | "
                  f"{_fmt(b, 'quarter')} | {_fmt(b, 'beat')} |")
    print("\n`paper*`: the paper's own settings (world-space CM, absolute 0.25/0.6 m/s, 0.08 m); the other rows "
          "use the defaults (take thresholds, CM along the path). Stillness: median whole-body speed (mean of the five "
          "part speeds) over the take's median (tracked frames), at the key poses' beat frames (their markers) and "
          "at the frames of their held poses (pose_times_s: the stillest instant of each window, the pose assets' "
          "frames).")
    if args.why:
        for take, rows in report.items():
            w = rows["paper"].get("why")
            if w:
                poses = ", ".join(f"{r['beat_s']:.2f}: {r['at_beat']:.2f}, {r['stillest']:.2f} "
                                  f"@ {r['offset_frames']:+d}, {r['at_pose']:.2f} @ {r['pose_offset_frames']:+d}"
                                  for r in w["key_poses"])
                print(f"\n{take} (paper): body speed / median by beat phase (tenths of a beat from half a beat before "
                      "to half after: the 5th and 6th meet on the beat): "
                      + " ".join(f"{v:.2f}" for v in w["by_phase"])
                      + f"; {w['beats_below_0.6']} of {w['beats']} beats below 0.6; key poses (beat s: at the beat,"
                      " stillest in the window @ offset frames, at the held pose @ offset frames): " + poses)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
