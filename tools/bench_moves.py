"""Benchmark: the ``moves`` mode and the segment labels on a 3-minute take at 120 fps.

Usage::

    .venv/bin/python tools/bench_moves.py [--runs N] [--instances K]

The take is a flowing synthetic dance (``flow`` style with ``--instances`` moves, 40 by default:
about 175 s, 21,000 frames at 120 fps, 18 body roles), built once before timing. Timed, median of
``--runs`` runs (>= 5), in the same run: the baseline ``detect_key_poses`` (mode ``paper``, true
beats); ``detect_moves`` (true beats and meter; it computes the part speeds itself, as a mode
would); ``analyse_moves`` given the part speeds (the cost the mode adds when the speeds are
shared); ``label_segments`` on the moves' segments, given the moves' analysis (as ``core.analyse`` runs
them: the added cost) and on its own.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dance_keypose.core import body  # noqa: E402
from dance_keypose.core.keyposes import detect_key_poses  # noqa: E402
from dance_keypose.core.labels import label_segments  # noqa: E402
from dance_keypose.core.move_params import MoveParams  # noqa: E402
from dance_keypose.core.moves import analyse_moves, detect_moves, detect_moves_analysed  # noqa: E402
from dance_keypose_synth.flow import make_flow_scenario  # noqa: E402

TARGET_ADDED_S = 0.5


def _median_s(fn, runs: int) -> float:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--instances", type=int, default=40)
    args = ap.parse_args(argv)
    runs = max(5, args.runs)
    sc = make_flow_scenario("flow", seed=0, with_music=False, n_instances=args.instances)
    pos, fps = sc.take.positions(), sc.take.fps
    beats, bib = sc.plan.beat_times_s, sc.plan.beat_in_bar
    arrays, _ = body.validate_positions(pos, fps=fps)
    speeds = body.part_speeds(arrays, fps=fps, sigma_s=MoveParams().sigma_s)[:2]
    res, analysis = detect_moves_analysed(pos, fps=fps, beat_times_s=beats, beat_in_bar=bib)
    rows = [
        ("detect_key_poses (paper, baseline)",
         _median_s(lambda: detect_key_poses(pos, fps=fps, beat_times_s=beats), runs)),
        ("detect_moves", _median_s(lambda: detect_moves(pos, fps=fps, beat_times_s=beats, beat_in_bar=bib), runs)),
        ("analyse_moves, speeds given", _median_s(lambda: analyse_moves(arrays, fps=fps, beat_times_s=beats,
                                                                        beat_in_bar=bib, _speeds=speeds), runs)),
        ("label_segments, the moves' analysis given (as core.analyse runs them)",
         _median_s(lambda: label_segments(pos, fps=fps, segments=res.segments, beat_times_s=beats, beat_in_bar=bib,
                                          moves=analysis), runs)),
        ("label_segments on its own (its own analysis of the bars)",
         _median_s(lambda: label_segments(pos, fps=fps, segments=res.segments, beat_times_s=beats,
                                          beat_in_bar=bib), runs)),
    ]
    print(f"take: {sc.take.n_frames} frames at {fps:g} fps ({sc.take.duration_s:.1f} s), {beats.size} beats, "
          f"{len(res.segments)} segments; median of {runs} runs")
    print("| step | median (s) |\n|---|---|")
    for name, t in rows:
        print(f"| {name} | {t:.3f} |")
    added = rows[1][1] - rows[0][1] + rows[3][1]
    ok = added <= TARGET_ADDED_S
    print(f"moves mode + labels versus the paper mode: {added:+.3f} s (target <= {TARGET_ADDED_S} s)"
          f"{'' if ok else ' OVER TARGET'}")
    out = Path(__file__).resolve().parents[1] / "out" / "bench" / "moves.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"runs": runs, "median_s": dict(rows), "added_s": added,
                               "target_added_s": TARGET_ADDED_S}, indent=2) + "\n")
    print(f"wrote {out}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
