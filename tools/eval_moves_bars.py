"""Where the ``moves`` mode's bars and boundaries come from on the ballroom-like figures (issue 20).

Usage::

    PYTHONPATH=. .venv/bin/python tools/eval_moves_bars.py [--seeds 3] [--only ballroom|flow]

Per scenario and seed, with beats only (no ``beat_in_bar``), the bar the motion gives
(:func:`dance_keypose.core.motion_meter.estimate_motion_meter`) read from two novelty curves of the same
self-similarity matrix: Foote's (what :func:`dance_keypose.core.moves.analyse_moves` uses, ``kernel_beats``)
and the structure features' (:func:`dance_keypose.core.novelty.structure_novelty`, ``MoveParams``'
``structure_*`` fields); each with its meter, whether its phase holds the true move starts (``ok``: every
true start on one of its downbeats, modulo its meter), its confidence and the share ``p`` of gap-shuffled
peaks whose best phase holds at least as much weight (a permutation p-value). Then, with the true meter,
how many true move starts on each position in the bar our boundaries hit exactly and within one beat, and
where the novelty's largest value within two beats of each true start lies (offset histogram: a curve
that sees the moves peaks at 0); and what the labels make of the TRUE boundaries, through the bars and
through the segments (``LabelParams.bar_units``).

Findings it was written for (seeds 0-2, see the issue-20 report): Foote's novelty does not peak at the
figures' starts (offsets spread evenly over -2..2), so its motion bar is wrong or unsure, while the
structure curve gives the figures' bar (waltz 3, latin 4, tango 2: its 6- and 8-beat figures keep the
half bar); with the meter known the bar prior finds the starts on downbeats and misses those that cross
the bar line (tango: 14 of 18 starts on beat 1 hit exactly, 1 of 21 on beat 3); and even the true
boundaries labelled through the bars pair the tango's figures badly (recall 0.34 against 1.00 through the
segments): a six-beat figure starting on beat 3 is not made of the same bars as one starting on beat 1.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

from scipy.signal import find_peaks  # noqa: E402

from dance_keypose.core.motion_meter import N_NULL, estimate_motion_meter  # noqa: E402
from dance_keypose.core.move_params import MoveParams  # noqa: E402
from dance_keypose.core.moves import analyse_moves  # noqa: E402
from dance_keypose.core.novelty import robust_z, structure_novelty  # noqa: E402


def structure_curve(ssm: np.ndarray, params: MoveParams = MoveParams()) -> np.ndarray:
    """The structure-feature novelty as ``analyse_moves`` mixes it in (``structure_weight`` > 0)."""
    k = max(2, int(round(params.structure_neighbours * ssm.shape[0])))
    out = np.mean([robust_z(structure_novelty(ssm, neighbours=k, half_width=int(h),
                                              min_lag=params.structure_min_lag_beats))
                   for h in params.structure_beats], axis=0)
    out[0] = min(out[0], 0.0)
    return out


def phase_p_value(curve: np.ndarray, meter: int) -> float:
    """Share of gap-shuffled peaks (``N_NULL`` seeded draws) whose best phase modulo ``meter`` holds at
    least the weight share the curve's best phase holds."""
    peaks, _ = find_peaks(np.concatenate([[-np.inf], curve, [-np.inf]]))
    peaks = peaks - 1
    w = np.clip(curve[peaks], 0.0, None)
    if w.sum() <= 0:
        return 1.0
    full = np.bincount(peaks, weights=w, minlength=meter)
    share = max(full[p::meter].sum() for p in range(meter)) / w.sum()
    rng = np.random.default_rng(0)
    gaps = np.diff(np.concatenate([[-1], peaks]))
    hits = 0
    for _ in range(N_NULL):
        order = rng.permutation(gaps.size)
        wn = np.bincount(np.cumsum(gaps[order]) - 1, weights=w[order], minlength=meter)
        hits += max(wn[p::meter].sum() for p in range(meter)) / w.sum() >= share - 1e-12
    return hits / N_NULL


def bar_row(curve: np.ndarray, starts: np.ndarray) -> str:
    est = estimate_motion_meter(curve)
    if est.beat_in_bar is None:
        return "no bar"
    ok = bool(np.all(est.beat_in_bar[starts[starts < curve.size]] == 1))
    return (f"m {est.meter} {'ok ' if ok else 'off'} conf {est.confidence:.2f}"
            f" p {phase_p_value(curve, int(est.meter)):.2f}")


def oracle_pairs(sc, *, meter: bool, bar_units: bool) -> tuple[float, float, str]:
    """Same-move pair recall and precision of the labels of the TRUE moves (segments cut at the true
    boundaries), through the bars or the segments (``LabelParams.bar_units``): what the labels make of
    perfect boundaries."""
    from dataclasses import replace

    from eval_moves import pair_scores

    from dance_keypose.core.keyposes import segments_from_keys
    from dance_keypose.core.labels import label_segments
    from dance_keypose.core.move_params import LabelParams
    from dance_keypose.core.timebase import frame_index

    pl, fps, pos = sc.plan, sc.take.fps, sc.take.positions()
    n = next(iter(pos.values())).shape[0]
    segs = segments_from_keys(np.unique(frame_index(pl.boundary_times_s, fps=fps, n_frames=n)), n)
    lab = label_segments(pos, fps=fps, segments=segs, beat_times_s=pl.beat_times_s,
                         beat_in_bar=pl.beat_in_bar if meter else None,
                         params=replace(LabelParams(), bar_units=bar_units))
    spans = [sp for seg in lab.segments for sp in seg.spans()]
    r = pair_scores(np.asarray(pl.boundary_times_s), list(pl.labels), [f for f, _ in spans],
                    [lb for _, lb in spans], fps)
    return r["pair_recall"], r["pair_precision"], lab.units


def scenario(name: str, seed: int):
    if name.startswith("ballroom"):
        from dance_keypose_synth.ballroom import make_ballroom_scenario
        return make_ballroom_scenario(name, seed=seed)
    from dance_keypose_synth import make_scenario
    return make_scenario(name, seed=seed, with_music=False)


def main(argv=None) -> int:
    from dance_keypose_synth.ballroom import BALLROOM_SCENARIOS
    from dance_keypose_synth.flow import FLOW_SCENARIOS

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--only", choices=("ballroom", "flow"))
    args = ap.parse_args(argv)
    names = (() if args.only == "flow" else BALLROOM_SCENARIOS) + (() if args.only == "ballroom" else FLOW_SCENARIOS)
    for name in names:
        hits: dict = {}
        offsets: dict = {"foote": Counter(), "structure": Counter()}
        for seed in range(args.seeds):
            sc = scenario(name, seed)
            pl = sc.plan
            starts = np.asarray(pl.move_start_beats)
            pos = sc.take.positions()
            free = analyse_moves(pos, fps=sc.take.fps, beat_times_s=pl.beat_times_s)
            st = structure_curve(free.ssm)
            print(f"{name:16s} seed {seed}  bar from Foote: {bar_row(free.novelty, starts):32s}"
                  f" from structure: {bar_row(st, starts)}")
            for tag, curve in (("foote", free.novelty), ("structure", st)):
                for s in starts[starts < curve.size - 2]:
                    w = np.arange(max(s - 2, 0), s + 3)
                    offsets[tag][int(w[np.argmax(curve[w])] - s)] += 1
            known = analyse_moves(pos, fps=sc.take.fps, beat_times_s=pl.beat_times_s, beat_in_bar=pl.beat_in_bar)
            ours = known.beat_index[known.boundaries]
            for s in starts:
                h = hits.setdefault(int(pl.beat_in_bar[s]), [0, 0, 0])
                h[0] += 1
                h[1] += int(s in ours)
                h[2] += int(np.any(np.abs(ours - s) <= 1))
        print(f"{name:16s} meter known, true starts by bar position: "
              + ", ".join(f"beat {k}: {v[1]}/{v[0]} exact, {v[2]}/{v[0]} +-1" for k, v in sorted(hits.items())))
        for meter in (True, False):
            rows = [oracle_pairs(scenario(name, seed), meter=meter, bar_units=bu)
                    for bu in (True, False) for seed in range(args.seeds)]
            k = args.seeds
            print(f"{name:16s} true boundaries, {'meter' if meter else 'beats only'}: pairs R/P through the bars "
                  f"{np.nanmean([r[0] for r in rows[:k]]):.2f}/{np.nanmean([r[1] for r in rows[:k]]):.2f}"
                  f" (units {' '.join(r[2] for r in rows[:k])}), through the segments "
                  f"{np.nanmean([r[0] for r in rows[k:]]):.2f}/{np.nanmean([r[1] for r in rows[k:]]):.2f}")
        for tag, c in offsets.items():
            print(f"{name:16s} {tag} novelty's largest value near each start, offset: "
                  + " ".join(f"{k:+d}:{c[k]}" for k in range(-2, 3)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
