"""Evaluate the ``moves`` mode and the segment labels on flowing synthetic dances and the real salsa take.

Usage::

    PYTHONPATH=. .venv/bin/python tools/eval_moves.py [--seeds 5] [--json OUT] [--only synth|salsa|ballroom|pairs|dwm]
        [--set NAME=VALUE ...]

Beyond the flowing dances and the salsa: ballroom-like figures, two dancers of one choreography sharing
a move vocabulary (and compared bar by bar), and the Dance-with-Melody takes' plausibility
(tools/eval_moves_sections.py); a markdown table of every row at the end.

Synthetic: every style of :data:`dance_keypose_synth.flow.FLOW_STYLES` (seeds 0..n-1) in three
conditions: ``meter`` (the true beats and ``beat_in_bar``), ``beats only`` (the true beats, no meter)
and ``tracked`` (what a Blender run gets: the beats, meter and counts that
:func:`dance_keypose.core.beats.track_beats` finds in the scenario's music with the default
``BeatParams``, the counts passed only when the tracker gives a meter, as ``RunResult.beat_in_bar``
does; the metrics' tolerances stay those of the true beats). Real: ``../shared/data/dance/salsa_3dlife_bertrand_c3_t1``
(skipped when absent) with the 83 human beats (Kinect time = beat time + 13.85 s, see SALSA_BEAT_OFFSET_S) and their
downbeats as the meter, and without the meter.

Metrics, over the annotated span (first move start .. end of the last move, +- half a beat):

- boundary F (``mir_eval.onset.f_measure``) of our boundaries against the true move starts and
  the end of the last move, at 1/4 beat and at +-1 beat (the median beat interval);
- chance F: as many boundaries as ours drawn at random among the beats inside the span (seeded,
  median of 500 draws), at +-1 beat;
- same-move pairs: each true move takes the label of our move that overlaps it most (a segment, or
  the part of a compound segment ``A+B``, ``LabelledSegment.parts``, that covers it); over all
  pairs of true moves, recall = of the pairs that are the same move, the share we label alike;
  precision = of the pairs we label alike, the share that are the same move. "Same move" on the
  salsa take means the same human name (``suzie-q-a`` and ``suzie-q-b`` are the two different
  halves of one figure, so they are NOT the same move; ``forward-basic-step`` danced four times
  gives six same-move pairs).
"""

from __future__ import annotations

import argparse
import ast
import json
import re
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

from dance_keypose.core.labels import label_segments  # noqa: E402
from dance_keypose.core.move_params import LabelParams, MoveParams  # noqa: E402
from dance_keypose.core.moves import detect_moves  # noqa: E402
from dance_keypose_synth import make_scenario  # noqa: E402
from dance_keypose_synth.flow import FLOW_SCENARIOS  # noqa: E402

SALSA = ROOT.parent / "shared" / "data" / "dance" / "salsa_3dlife_bertrand_c3_t1"
SALSA_FPS = 24.0  # measured (README): not stored in the file
#: Kinect time (sample / 24) = beat time + 13.85 s. The data README writes "- 13.85 s"; read literally
#: that puts every beat 27.7 s away from the moves, while "+" gives its quoted fit (downbeats on the
#: move starts, rms 114 ms), so the README's sign is a slip.
SALSA_BEAT_OFFSET_S = 13.85
#: Kinect joint index of each role (README); the waist is the hips' midpoint.
KINECT_JOINTS = {"head": 0, "neck": 1, "shoulder_l": 2, "elbow_l": 3, "hand_l": 4, "shoulder_r": 5,
                 "elbow_r": 6, "hand_r": 7, "chest": 8, "hip_l": 9, "knee_l": 10, "foot_l": 11,
                 "hip_r": 12, "knee_r": 13, "foot_r": 14}


def load_salsa(folder: Path = SALSA) -> dict:
    """The salsa take: positions (m, z up) of the tracked samples, fps, first sample, beats, moves.

    The all-zero samples (skeleton not tracked: 0-87 and 876) are cut off the ends; a tracked run
    is required between them. Jumps of the Kinect are tamed by a 5-sample running median.
    """
    import scipy.io
    from scipy.ndimage import median_filter

    sk = scipy.io.loadmat(folder / "bertrand_c3_t1_kinect_1.mat")["skdata"].astype(float)  # (T, 3, 15) mm
    tracked = ~np.all(sk == 0, axis=(1, 2))
    idx = np.flatnonzero(tracked)
    first, last = int(idx[0]), int(idx[-1])
    if not np.all(tracked[first:last + 1]):
        raise SystemExit("the salsa take has gaps inside its tracked run: the loader only cuts the ends")
    sk = median_filter(sk[first:last + 1], size=(5, 1, 1), mode="nearest")
    zup = np.stack([sk[:, 0], -sk[:, 2], sk[:, 1]], axis=1) / 1000.0  # mm, y up -> m, z up (det +1)
    positions = {role: np.ascontiguousarray(zup[:, :, j]) for role, j in KINECT_JOINTS.items()}
    positions["waist"] = 0.5 * (positions["hip_l"] + positions["hip_r"])
    text = (folder / "Bertrand_c3_t1_DanceAnnotationTool.svl").read_text()
    points = [(int(f), lab) for f, lab in re.findall(r'<point frame="(\d+)" label="([^"]*)"', text)]
    rows = [
        line.split() for line in (folder / "bertrand_c3_t1_feetcam-beats.txt").read_text().splitlines() if line.strip()
    ]
    beat_s = np.array([float(r[0]) for r in rows]) + SALSA_BEAT_OFFSET_S - first / SALSA_FPS  # take time
    down = np.array([r[1] == "DownBeat" for r in rows])
    beat_in_bar = np.zeros(beat_s.size, dtype=int)
    k = 0
    for i, d in enumerate(down):
        k = 1 if d else k + 1
        beat_in_bar[i] = max(k, 1) if np.any(down[:i + 1]) else 0
    keep = (beat_s >= 0) & (beat_s <= (last - first) / SALSA_FPS)
    starts_s = np.array([(f - first) / SALSA_FPS for f, _ in points])
    return {"positions": positions, "fps": SALSA_FPS, "first_sample": first, "beats": beat_s[keep],
            "beat_in_bar": beat_in_bar[keep], "bounds_s": starts_s, "labels": [lab for _, lab in points[:-1]]}


def boundary_scores(ref_s, est_s, beats, rng, n_draws=500) -> dict:
    """F at 1/4 beat and +-1 beat over the annotated span, and the chance F of as many random beats.

    ``beats`` are the true beats: they set the tolerances and the beats the chance draws pick from."""
    import mir_eval

    iv = float(np.median(np.diff(beats)))
    lo, hi = ref_s[0] - iv / 2, ref_s[-1] + iv / 2
    est = np.asarray(est_s)[(est_s >= lo) & (est_s <= hi)]
    span_beats = beats[(beats >= lo) & (beats <= hi)]
    f_q = mir_eval.onset.f_measure(ref_s, est, window=iv / 4)[0]
    f_1 = mir_eval.onset.f_measure(ref_s, est, window=iv)[0]
    draws = [mir_eval.onset.f_measure(ref_s, np.sort(rng.choice(span_beats, size=min(est.size, span_beats.size),
                                                                replace=False)), window=iv)[0]
             for _ in range(n_draws)] if est.size else [0.0]
    return {"f_quarter": float(f_q), "f_beat": float(f_1), "chance_f_beat": float(np.median(draws)),
            "n_est": int(est.size), "n_ref": int(len(ref_s))}


def pair_scores(true_bounds_s, true_labels, spans, our_labels, fps) -> dict:
    """Same-move pair recall and precision (see the module docstring); ``spans`` are the inclusive
    sample ranges of our moves (a compound segment's parts, every other segment whole)."""
    seg_t = np.array([(a / fps, (b + 1) / fps) for a, b in spans])
    ours = []
    for t0, t1 in zip(true_bounds_s[:-1], true_bounds_s[1:]):
        overlap = np.clip(np.minimum(seg_t[:, 1], t1) - np.maximum(seg_t[:, 0], t0), 0, None)
        ours.append(our_labels[int(np.argmax(overlap))])
    n = len(true_labels)
    same_true = same_ours = both = 0
    for i in range(n):
        for j in range(i + 1, n):
            st, so = true_labels[i] == true_labels[j], ours[i] == ours[j]
            same_true += st
            same_ours += so
            both += st and so
    return {
        "pair_recall": both / same_true if same_true else float("nan"),
        "pair_precision": both / same_ours if same_ours else float("nan"),
        "true_pairs": same_true,
        "our_pairs": same_ours,
        "our_labels": "".join(o if len(o) == 1 else f"[{o}]" for o in ours),
    }


def tracked_beats(sc) -> tuple[np.ndarray, np.ndarray | None, float]:
    """The beats and counts a Blender run gets from the scenario's music (see the module docstring)."""
    from dance_keypose.core.beats import track_beats

    r = track_beats(sc.samples, sr=sc.sr)
    beats = np.asarray(r.beat_times_s, dtype=float)
    bib = np.asarray(r.beat_in_bar)
    known = r.meter is not None and bib.size == beats.size and bib.size and np.all(bib >= 1)
    return beats, (bib if known else None), float(r.meter_confidence)


def run_take(positions, fps, beats, beat_in_bar, bounds_s, labels, rng, params=MoveParams(),
             label_params=LabelParams(), true_beats=None, meter_confidence=1.0) -> dict:
    res = detect_moves(positions, fps=fps, beat_times_s=beats, beat_in_bar=beat_in_bar,
                       meter_confidence=meter_confidence, params=params)
    lab = label_segments(positions, fps=fps, segments=res.segments, beat_times_s=beats, beat_in_bar=beat_in_bar,
                         meter_confidence=meter_confidence, params=label_params)
    ref_beats = np.asarray(beats if true_beats is None else true_beats)
    out = boundary_scores(np.asarray(bounds_s), res.key_pose_times_s, ref_beats, rng)
    spans = [sp for seg in lab.segments for sp in seg.spans()]
    out.update(pair_scores(np.asarray(bounds_s), list(labels), [f for f, _ in spans], [lb for _, lb in spans], fps))
    out["our_segment_labels"] = " ".join(lab.labels)
    out["label_units"] = lab.units
    return out


def draw_figure(take: dict, out: Path, params, label_params) -> None:
    """Self-similarity with boundaries and labels above a label ribbon (human moves below it)."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from dance_keypose.core.moves import analyse_moves
    from dance_keypose.figures.moves import plot_label_ribbon, plot_self_similarity, segment_times

    pos, fps, beats = take["positions"], take["fps"], take["beats"]
    an = analyse_moves(pos, fps=fps, beat_times_s=beats, beat_in_bar=take["beat_in_bar"], params=params)
    res = detect_moves(pos, fps=fps, beat_times_s=beats, beat_in_bar=take["beat_in_bar"], params=params)
    lab = label_segments(pos, fps=fps, segments=res.segments, beat_times_s=beats, beat_in_bar=take["beat_in_bar"],
                         params=label_params)
    spans = segment_times(res.segments, fps=fps)
    fig = Figure(figsize=(7, 9))
    ax = fig.add_axes((0.1, 0.3, 0.85, 0.65))
    plot_self_similarity(ax, an.ssm, an.beat_times_s, boundary_times_s=res.key_pose_times_s,
                         segment_times_s=spans, labels=lab.labels)
    rib = fig.add_axes((0.1, 0.17, 0.85, 0.04), sharex=None)
    plot_label_ribbon(rib, spans, lab.labels)
    human = fig.add_axes((0.1, 0.08, 0.85, 0.04))
    b = take["bounds_s"]
    names = sorted(set(take["labels"]))
    plot_label_ribbon(human, list(zip(b[:-1], b[1:])), [chr(ord("a") + names.index(n)).upper() for n in take["labels"]])
    human.set_ylabel("human", rotation=0, ha="right", va="center")
    for a in (rib, human):
        a.set_xlim(an.beat_times_s[0], an.beat_times_s[-1])
    fig.savefig(out, dpi=90)
    print(f"figure written: {out}")


def _mean(values) -> float:
    values = np.asarray(values, dtype=float)
    return float(np.mean(values[np.isfinite(values)])) if np.isfinite(values).any() else float("nan")


def _fmt(name, r) -> str:
    return (f"{name:28s} F@1/4 {r['f_quarter']:.2f}  F@1beat {r['f_beat']:.2f} (chance {r['chance_f_beat']:.2f})"
            f"  pairs R {r['pair_recall']:.2f} P {r['pair_precision']:.2f}  ({r['n_est']:.1f} vs {r['n_ref']} bounds)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="override a MoveParams field (or LabelParams with label.NAME), Python literal")
    ap.add_argument("--only", choices=SECTIONS, help="evaluate one section only")
    ap.add_argument("--figure", type=Path, help="also draw the salsa take's self-similarity and label ribbon (PNG)")
    args = ap.parse_args(argv)
    mp, lp = {}, {}
    for item in args.set:
        key, value = item.split("=", 1)
        (lp if key.startswith("label.") else mp)[key.removeprefix("label.")] = ast.literal_eval(value)
    params, label_params = replace(MoveParams(), **mp), replace(LabelParams(), **lp)
    rng = np.random.default_rng(0)
    results: dict = {}
    for tag in (("meter", "beats only", "tracked") if args.only in (None, "synth") else ()):
        print(f"== synthetic flowing dances ({tag}), seeds 0..{args.seeds - 1}: mean over seeds")
        for name in FLOW_SCENARIOS:
            rows = []
            for seed in range(args.seeds):
                sc = make_scenario(name, seed=seed, with_music=tag == "tracked")
                pl = sc.plan
                beats, bib, conf = (pl.beat_times_s, pl.beat_in_bar if tag == "meter" else None, 1.0) \
                    if tag != "tracked" else tracked_beats(sc)
                rows.append(run_take(sc.take.positions(), sc.take.fps, beats, bib, pl.boundary_times_s, pl.labels,
                                     rng, params, label_params, true_beats=pl.beat_times_s, meter_confidence=conf))
            mean = {k: _mean([r[k] for r in rows]) for k in rows[0] if not isinstance(rows[0][k], str)}
            results[f"{name}/{tag}"] = mean
            print(_fmt(name, mean))
    if args.only not in (None, "salsa"):
        pass
    elif SALSA.exists():
        take = load_salsa()
        for meter in (True, False):
            tag = "meter" if meter else "beats only"
            r = run_take(take["positions"], take["fps"], take["beats"], take["beat_in_bar"] if meter else None,
                         take["bounds_s"], take["labels"], rng, params, label_params)
            results[f"salsa/{tag}"] = r
            print(f"== real salsa take ({tag})")
            print(_fmt("salsa_3dlife_bertrand_c3_t1", r), " labels", r["our_labels"], f"({r['label_units']}:",
                  r["our_segment_labels"] + ")")
        if args.figure:
            draw_figure(take, args.figure, params, label_params)
    else:
        print(f"real salsa take absent ({SALSA}): skipped")
    more_sections(args, rng, params, label_params, results)
    print_table(results)
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    return 0


SECTIONS = ("synth", "salsa", "ballroom", "pairs", "dwm")
DWM = ROOT.parent / "shared" / "data" / "dance"


def more_sections(args, rng, params, label_params, results: dict) -> None:
    """The ballroom-like figures, two dancers sharing a vocabulary (and compared), the DWM takes
    (tools/eval_moves_sections.py)."""
    import eval_moves_sections as more

    from dance_keypose_synth.ballroom import BALLROOM_SCENARIOS, make_ballroom_scenario

    for tag in (("meter", "beats only") if args.only in (None, "ballroom") else ()):
        print(f"== ballroom-like figures ({tag}), seeds 0..{args.seeds - 1}: mean over seeds")
        for name in BALLROOM_SCENARIOS:
            rows = []
            for seed in range(args.seeds):
                sc = make_ballroom_scenario(name, seed=seed)
                pl = sc.plan
                rows.append(run_take(sc.take.positions(), sc.take.fps, pl.beat_times_s,
                                     pl.beat_in_bar if tag == "meter" else None, pl.boundary_times_s, pl.labels,
                                     rng, params, label_params))
            results[f"{name}/{tag}"] = {
                k: _mean([r[k] for r in rows]) for k in rows[0] if not isinstance(rows[0][k], str)
            }
            print(_fmt(name, results[f"{name}/{tag}"]))
    if args.only in (None, "pairs"):
        print(f"== two dancers of one choreography, one shared vocabulary, seeds 0..{args.seeds - 1}")
        for name in BALLROOM_SCENARIOS + tuple(FLOW_SCENARIOS):
            rows, notes = [], []
            for seed in range(args.seeds):
                if name in BALLROOM_SCENARIOS:
                    a, b, takes = more.ballroom_pairs(name, seed)
                    notes.append(more.compare_notes(a, b))
                else:
                    takes = more.flow_pairs(name, seed)
                rows.append(more.shared_vocabulary_pairs(takes))
            r = {k: _mean([x[k] for x in rows]) for k in ("pair_recall", "pair_precision", "entries")}
            if notes:
                r.update({f"compare_{k}": _mean([float(n[k]) for n in notes]) for k in ("late", "larger", "different")})
                r["compare_flagged_share"] = _mean([n["flagged"] / n["bars"] for n in notes])
            results[f"{name}/pair"] = r
            print(f"{name:28s} cross-take pairs R {r['pair_recall']:.2f} P {r['pair_precision']:.2f}"
                  f"  ({r['entries']:.1f} entries)" + ("  compare: late/larger/different found "
                  f"{r['compare_late']:.2f}/{r['compare_larger']:.2f}/{r['compare_different']:.2f}, "
                  f"{r['compare_flagged_share']:.2f} of the bars flagged" if notes else ""))
    if args.only in (None, "dwm"):
        for folder in (DWM / "DANCE_W_14", DWM / "DANCE_C_8"):
            if not folder.exists():
                print(f"{folder.name} absent: skipped")
                continue
            r = more.dwm_plausibility(folder)
            results[f"{folder.name}/dwm"] = r
            print(f"== {folder.name} (no annotations; beats and meter from its music): {r}")


def print_table(results: dict) -> None:
    """One markdown table of every row that has boundary or pair figures."""
    print(
        "\n| take / condition | F@1/4 beat | F@±1 beat | chance F@±1 | pairs R | pairs P |\n|---|---|---|---|---|---|"
    )
    for key, r in results.items():
        if "pair_recall" not in r:
            continue
        cells = [f"{r[k]:.2f}" if k in r else "" for k in ("f_quarter", "f_beat", "chance_f_beat")]
        print(f"| {key} | " + " | ".join(cells) + f" | {r['pair_recall']:.2f} | {r['pair_precision']:.2f} |")


if __name__ == "__main__":
    raise SystemExit(main())
