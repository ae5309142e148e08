"""Compare two performances of one choreography bar by bar (core/compare.py), with a figure like the paper's Fig. 11.

Usage::

    PYTHONPATH=. .venv/bin/python tools/compare_takes.py --pair ballroom_tango [--seed 0] [--figure OUT.png] \
        [--json OUT]
    PYTHONPATH=. .venv/bin/python tools/compare_takes.py --npz A.npz B.npz [--figure OUT.png] [--json OUT]

``--pair``: two synthetic dancers of one choreography (``dance_keypose_synth.ballroom.make_ballroom_pair``:
the second one late, larger and dancing another figure on three known figures), scored against those
notes. ``--npz``: two takes saved as ``fps``, ``beat_times_s``, optional ``beat_in_bar`` and
``pos_<role>`` arrays ``(n, 3)`` metres z up. Both takes are cut into moves and labelled with one
shared move vocabulary (core/vocabulary.py), so the two label ribbons use one set of names.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dance_keypose.core.compare import Performance, compare  # noqa: E402
from dance_keypose.core.labels import label_segments  # noqa: E402
from dance_keypose.core.moves import detect_moves  # noqa: E402
from dance_keypose.core.vocabulary import label_with_vocabulary  # noqa: E402


def _load_npz(path: Path) -> dict:
    z = np.load(path)
    pos = {k[4:]: np.asarray(z[k], dtype=float) for k in z.files if k.startswith("pos_")}
    return {"positions": pos, "fps": float(z["fps"]), "beats": np.asarray(z["beat_times_s"], dtype=float),
            "beat_in_bar": np.asarray(z["beat_in_bar"]).astype(int) if "beat_in_bar" in z.files else None}


def performances(takes: list, names: list) -> list:
    """Moves and labels of each take (one shared vocabulary), as :class:`Performance` values."""
    vocab, out = None, []
    for take, name in zip(takes, names):
        res = detect_moves(take["positions"], fps=take["fps"], beat_times_s=take["beats"],
                           beat_in_bar=take["beat_in_bar"])
        lab = label_segments(take["positions"], fps=take["fps"], segments=res.segments, beat_times_s=take["beats"],
                             beat_in_bar=take["beat_in_bar"])
        lab, vocab = label_with_vocabulary(take["positions"], fps=take["fps"], labels=lab, beat_times_s=take["beats"],
                                           vocabulary=vocab, source=name)
        out.append(Performance(take["positions"], take["fps"], take["beats"], take["beat_in_bar"],
                               segment_labels=lab, name=name))
    return out


def score_against_notes(comparison, plan) -> dict:
    """Per note of the second dancer (late, larger, different): whether a bar overlapping that figure is flagged so."""
    beats, starts = plan.beat_times_s, plan.move_start_beats
    out = {}
    for i, note in enumerate(plan.dancer_notes):
        if not note:
            continue
        t0, t1 = beats[starts[i]], beats[starts[i + 1]]
        hit = [f for (_, j), f in zip(comparison.pairs, comparison.flags)
               if min(t1, comparison.bars_b[j][1]) - max(t0, comparison.bars_b[j][0]) > 0]
        out[note] = any(note in f.split() for f in hit)
    flagged = sum(bool(f) for f in comparison.flags)
    out["flagged_bars"] = flagged
    out["bars"] = len(comparison.flags)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--pair", help="a ballroom-like synthetic scenario (two dancers of one choreography)")
    src.add_argument("--npz", nargs=2, type=Path, metavar=("A.npz", "B.npz"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--figure", type=Path)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    plan = None
    if args.pair:
        from dance_keypose_synth.ballroom import make_ballroom_pair

        a, b = make_ballroom_pair(args.pair, seed=args.seed)
        takes = [{"positions": s.take.positions(), "fps": s.take.fps, "beats": s.plan.beat_times_s,
                  "beat_in_bar": s.plan.beat_in_bar} for s in (a, b)]
        names, plan = [f"{args.pair} dancer 1", f"{args.pair} dancer 2"], b.plan
    else:
        takes, names = [_load_npz(p) for p in args.npz], [p.stem for p in args.npz]
    pa, pb = performances(takes, names)
    c = compare(pa, pb)
    print("| bar A | bar B | label A | label B | distance | lag (beats) | size ratio | flags |\n"
          "|---|---|---|---|---|---|---|---|")
    for (i, j), d, lag, amp, f in zip(c.pairs, c.distance, c.lag_beats, c.amplitude, c.flags):
        print(f"| {i + 1} | {j + 1} | {c.labels_a[i]} | {c.labels_b[j]} | {d:.2f} | {lag:+.2f} | {amp:.2f} | {f} |")
    doc = {"takes": names, "comparison": c.as_dict()}
    if plan is not None:
        doc["score"] = score_against_notes(c, plan)
        print("against the notes:", doc["score"])
    if args.figure:
        from dance_keypose.figures.compare import write_comparison_figure

        print("figure written:", write_comparison_figure(c, args.figure, names=tuple(names)))
    if args.json:
        args.json.write_text(json.dumps(doc, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
