"""The dancer's side of the grid decision (issue 19): is the music's grid kept or corrected, and what follows.

Usage::

    PYTHONPATH=. .venv/bin/python tools/eval_dancer_grid.py [--seeds 5] [--fps 60] [--no-real]

Synthetic takes with known answers (``dance_keypose_synth/eighths.py``: the eighth-note dance at 118 BPM over
118 BPM music, the 180 BPM stopping dance over music whose loud pulse is 90, each over ``--seeds``
seeds and varied noise, speed and travel; and the issue-11 scenarios ``double_time``, ``click_180``
under a wrong tempo hint of 90, ``offbeat``, ``clean``): the music's grid from
:func:`dance_keypose.core.beats.track_beats`, the dancer's check
(:func:`dance_keypose.core.beat_check.check_beats`, evidence ``steps`` in mode ``moves``, else
``stillness``), then :func:`dance_keypose.core.detect.detect` with defaults on the resulting grid (the
tracker's counts when its grid is kept); beats F (+-70 ms) and key-pose / move-boundary F within a
quarter beat (``mir_eval.onset.f_measure``). Real takes (``../shared/data/dance``: the DWM waltz W_14
and cha-cha C_8 on the beats tracked from their music, the salsa on its human beats): the verdict of
both evidences, which must not flip a right grid. Prints markdown tables.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import mir_eval
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

#: Beat match window (s).
BEAT_TOLERANCE_S = 0.07
#: Key-pose / boundary match window (beats).
QUARTER_BEAT = 0.25
#: Variations of the eighth-note dance: label -> keyword arguments (``speed 0.15``: arms and hips barely move,
#: as in a ballroom hold, while the feet step on).
EIGHTHS_VARIANTS = {"": {}, "noise x3": {"noise": 3.0}, "speed 0.7": {"speed": 0.7}, "travel 0.4": {"travel_mps": 0.4},
                    "speed 0.15": {"speed": 0.15}}
#: Variations of the 180 BPM stopping dancer (``travel``: its root's speed between holds, m/s).
HALF_TIME_VARIANTS = {"": {}, "noise x3": {"noise": 3.0}, "speed 0.7": {"speed": 0.7},
                      "travel 1.6": {"travel_mps": 1.6}, "travel 0.6": {"travel_mps": 0.6}}


def synthetic_cases(seeds: int, fps: float):
    """(label, scenario, mode, BeatParams) for every synthetic case."""
    from dance_keypose.core.params import BeatParams
    from dance_keypose_synth import make_scenario
    from dance_keypose_synth.eighths import eighths_scenario, half_time_scenario

    for seed in range(seeds):
        for label, kw in EIGHTHS_VARIANTS.items():
            yield f"eighths 118, seed {seed} {label}", eighths_scenario(seed=seed, fps=fps, **kw), "moves", BeatParams()
    for seed in range(seeds):
        for label, kw in HALF_TIME_VARIANTS.items():
            yield (f"180 on 90, seed {seed} {label}", half_time_scenario(seed=seed, fps=fps, **kw), "paper",
                   BeatParams())
    for name in ("double_time", "offbeat", "clean"):
        yield name, make_scenario(name, fps=fps), "paper", BeatParams()
    yield "click_180, hint 90", make_scenario("click_180", fps=fps), "paper", BeatParams(tempo_hint_bpm=90.0)


def _f(ref_s, est_s, tempo_bpm: float) -> float:
    return float(mir_eval.onset.f_measure(np.asarray(ref_s), np.asarray(est_s),
                                          window=QUARTER_BEAT * 60.0 / tempo_bpm)[0])


def run_synthetic(sc, mode: str, beat_params) -> dict:
    from dance_keypose.core.beat_check import check_beats
    from dance_keypose.core.beats import track_beats
    from dance_keypose.core.detect import detect
    from dance_keypose.core.params import KeyPoseParams, mode_traits

    r = track_beats(sc.samples, sr=sc.sr, params=beat_params)
    evidence = "stillness" if mode_traits(mode).uses_stops else "steps"
    pos = sc.take.positions()
    c = check_beats(r.beat_times_s, pos, fps=sc.take.fps, corrected=True, evidence=evidence)
    grid = c.corrected_beats_s if c.corrects else r.beat_times_s
    counts = None
    if not c.corrects and r.meter is not None and np.all(np.asarray(r.beat_in_bar) >= 1):
        counts = np.asarray(r.beat_in_bar)
    res = detect(pos, fps=sc.take.fps, beat_times_s=grid, beat_in_bar=counts, params=KeyPoseParams(mode=mode))
    return {"music_bpm": r.tempo_bpm, "check": c, "after_bpm": 60.0 / float(np.median(np.diff(grid))),
            "beats_f": float(mir_eval.beat.f_measure(np.asarray(sc.beat_times_s), grid)),
            "keys_f": _f(sc.key_pose_times_s, res.key_pose_times_s, sc.tempo_bpm)}


def real_takes():
    """(label, positions, fps, beats s on the motion's clock) of the shared real takes that are present."""
    data = ROOT.parent / "shared" / "data" / "dance"
    from eval_moves import load_salsa
    from eval_real import MOTION_FPS, beats_for, load_take

    for name in ("DANCE_W_14", "DANCE_C_8"):
        if (data / name).is_dir():
            pos, offset_s, n = load_take(data / name)
            yield name, pos, MOTION_FPS, beats_for(data / name, offset_s, n / MOTION_FPS)[0], "tracked from its music"
    salsa = data / "salsa_3dlife_bertrand_c3_t1"
    if salsa.is_dir():
        s = load_salsa(salsa)
        yield "salsa (Kinect)", s["positions"], s["fps"], s["beats"], "human beats"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=5, help="seeds of each held-out-like synthetic take")
    p.add_argument("--fps", type=float, default=60.0, help="motion frame rate of the synthetic takes")
    p.add_argument("--no-real", action="store_true", help="skip the real takes")
    args = p.parse_args(argv)
    from dance_keypose.core.beat_check import check_beats

    print("| take | true BPM | mode | music BPM | verdict (confidence) | grid BPM | beats F | key poses / moves F |")
    print("|---|---|---|---|---|---|---|---|")
    for label, sc, mode, bp in synthetic_cases(args.seeds, args.fps):
        r = run_synthetic(sc, mode, bp)
        c = r["check"]
        print(f"| {label} | {sc.tempo_bpm:.0f} | {mode} | {r['music_bpm']:.1f} | {c.verdict} ({c.confidence:.2f}) | "
              f"{r['after_bpm']:.1f} | {r['beats_f']:.3f} | {r['keys_f']:.3f} |")
    if args.no_real:
        return 0
    print()
    print("| real take | beats | BPM | stillness: verdict (confidence) | steps: verdict (confidence) |")
    print("|---|---|---|---|---|")
    for label, pos, fps, beats, source in real_takes():
        cells = []
        for evidence in ("stillness", "steps"):
            c = check_beats(beats, pos, fps=fps, evidence=evidence)
            cells.append(f"{c.verdict}{'' if c.ratio is None else f' x{c.ratio}'} ({c.confidence:.2f})")
        print(f"| {label} | {source} | {60.0 / float(np.median(np.diff(beats))):.1f} | {cells[0]} | {cells[1]} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
