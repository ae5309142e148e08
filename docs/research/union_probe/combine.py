"""The grid decision on the dumps of ``dump.py``: A linear (main), B mel-dB (the patch), C both trackers' grids
scored on the linear evidence, D both scored on the mel evidence. ``DEDUPE=0.8`` drops a second tracker's grid
that matches one already there (F >= 0.8). Run: ``REPO=. python docs/research/union_probe/combine.py A C``."""

import dataclasses
import os
import pickle
import sys
import warnings

import numpy as np

sys.path.insert(0, os.environ.get("REPO", "."))
warnings.simplefilter("ignore")
import mir_eval  # noqa: E402

from dance_keypose.core.grid_choice import MusicEvidence, _f_measure, choose, music_candidates  # noqa: E402

DEDUPE = float(os.environ.get("DEDUPE", "0"))


def load(path):
    with open(path, "rb") as fh:
        return pickle.load(fh)


def f_measure(ref, est):
    return float(mir_eval.beat.f_measure(np.asarray(ref, float), np.asarray(est, float))) if len(est) else 0.0


def key(c):
    return (c.level, c.times_s[0], c.times_s.size)


def run(ev, parts):
    cands = []
    for tag, frames in parts:
        new = [dataclasses.replace(c, level=f"{tag}{c.level}") for c in music_candidates(ev, frames)]
        if DEDUPE and cands:
            old = {key(c): c.times_s for c in cands}
            drop = {key(c) for c in new
                    if any(_f_measure(h, c.times_s) >= DEDUPE and abs(c.times_s.size / h.size - 1) < 0.2
                           for h in old.values())}
            new = [c for c in new if key(c) not in drop]
        cands += new
    return choose(cands).chosen


def main():
    lin, mel = load("lin.pkl"), load("mel.pkl")
    variants = sys.argv[1:] or ["A", "B", "C", "D"]
    tot = {v: [] for v in variants}
    for name, L in lin.items():
        M = mel[name]
        if L["ev"] is None or M["ev"] is None:
            print(name, "no evidence")
            continue
        ev_l, ev_m = MusicEvidence(**L["ev"]), MusicEvidence(**M["ev"])
        both = [("", L["frames"]), ("mel ", M["frames"])]
        opts = {"A": (ev_l, both[:1]), "B": (ev_m, [("", M["frames"])]), "C": (ev_l, both), "D": (ev_m, both)}
        row, truth = f"{name[:26]:26s} {L['kind']:6s}", L["truth"]
        for v in variants:
            c = run(*opts[v])
            if truth is None:
                row += f" | {v} {c.tempo_bpm:5.1f} m{c.meter} {c.level[:8]}"
                continue
            F = f_measure(truth, c.times_s)
            level = abs(c.tempo_bpm / (60 / np.median(np.diff(truth))) - 1) <= 0.04
            row += f" | {v} F {F:.2f} {c.tempo_bpm:5.1f}{'' if level else '!'} m{c.meter} {c.level[:8]:8s}"
            tot[v].append((L["kind"], F, level, c.meter == L["meter"]))
        print(row)
    for v in variants:
        r = [t for t in tot[v] if t[0] == "real"]
        s = [t for t in tot[v] if t[0] != "real"]
        print(f"{v} real mean F {np.mean([t[1] for t in r]):.3f} level {sum(t[2] for t in r)}/{len(r)} "
              f"meter {sum(t[3] for t in r)} | synthetic mean F {np.mean([t[1] for t in s]):.3f} "
              f"level {sum(t[2] for t in s)}/{len(s)}")


main()
