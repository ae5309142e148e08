"""The grid the music and the dancer choose together, on the synthetic held-out-like takes (issue 19).

Each take goes through the one pipeline (``core.analyse.analyse``) from its rendered music and joint tracks,
with the defaults (``--beat-check motion``) and with the music alone (``none``); prints the grid's tempo,
meter, beat F (mir_eval, +-70 ms) and how it was decided. Run: ``PYTHONPATH=. .venv/bin/python
tools/eval_joint_grid.py [--seeds N]``.
"""

from __future__ import annotations

import argparse

import mir_eval
import numpy as np

from dance_keypose.core.analyse import AnalysisOptions, Music, analyse
from dance_keypose.core.params import KeyPoseParams
from dance_keypose_synth import make_scenario
from dance_keypose_synth.eighths import eighths_scenario, half_time_scenario

FPS = 60.0


def _row(name: str, sc, mode: str) -> str:
    cells = []
    for check in ("none", "motion"):
        a = analyse(sc.take.positions(), fps=FPS, music=Music(samples=sc.samples, sr=sc.sr),
                    options=AnalysisOptions(keypose=KeyPoseParams(mode=mode), check=check))
        f = mir_eval.beat.f_measure(np.asarray(sc.beat_times_s), a.grid.seconds())
        cells.append(f"{a.grid.tempo_bpm:.1f} / {a.grid.meter or '-'} / {f:.3f}")
        verdict = a.check.get("verdict", "-")
    true_bpm = 60.0 / float(np.median(np.diff(sc.beat_times_s)))
    return f"| {name} | {true_bpm:.0f} | {mode} | {cells[0]} | {cells[1]} | {verdict} |"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args(argv)
    print("| take | true BPM | mode | music alone: BPM / meter / beat F | music and dancer: BPM / meter / beat F "
          "| verdict |")
    print("|---|---|---|---|---|---|")
    for seed in range(args.seeds):
        print(_row(f"eighths 118, seed {seed}", eighths_scenario(seed=seed, fps=FPS), "moves"))
        print(_row(f"180 on 90, seed {seed}", half_time_scenario(seed=seed, fps=FPS), "paper"))
    for name in ("clean", "misstep", "fast", "double_time", "offbeat"):
        print(_row(name, make_scenario(name, fps=FPS), "paper"))


if __name__ == "__main__":
    main()
