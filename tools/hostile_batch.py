"""A hostile batch (issue 22): N takes, each with its own music, and one random fault per round.

    PYTHONPATH=. python tools/hostile_batch.py [--takes 20] [--rounds 20] [--seed 22] [--work DIR]

Dev only (minutes; not a unit test: ``tests/cli/test_hostile_batch.py`` runs a short form). The takes
are built once; each round removes a few takes' results (so that the batch has work), then throws one
fault at ``python -m dance_keypose detect TAKES --jobs 2 --out-dir OUT``: SIGINT, SIGTERM, SIGHUP or
SIGKILL to the batch, its process group or one worker at a random moment; a full disk (emulated with
RLIMIT_FSIZE: writes past the limit fail with EFBIG, see ``tests/cli/hostile.py``); or one take's music
replaced by other music of the same size (half the time with its old modification time). Then it checks
the exit status, the summary's truth, the inputs and the out-dir, and that a rerun redoes exactly what
is not up to date (``tests/cli/hostile_checks.py``). Prints a table of rounds and a final line; exit 1
on any violation.
"""

from __future__ import annotations

import argparse
import random
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from tests.cli import hostile  # noqa: E402
from tests.cli.hostile_checks import Hostile, Round  # noqa: E402


def plan(rounds: int, rng: random.Random, kinds=hostile.FAULTS) -> list[str]:
    """``rounds`` faults: every kind once when there is room, the rest at random, shuffled."""
    kinds = list(kinds)
    faults = kinds[:rounds] + [rng.choice(kinds) for _ in range(rounds - len(kinds))]
    rng.shuffle(faults)
    return faults


def setup(work: Path, n_takes: int) -> Hostile:
    """The takes (built once) and a first complete batch, so that every round starts from results."""
    folder, names = hostile.make_takes(work, n_takes)
    game = Hostile(folder, names, work / "out")
    first = game.first_batch()
    if first.code != 0:
        raise SystemExit(f"the first batch failed ({first.code}): {first.stderr[-2000:]}")
    return game


def play(game: Hostile, faults: list[str], rng: random.Random, log=print) -> list[Round]:
    blend_size = max(p.stat().st_size for p in game.out.glob("*_keyposes.blend"))
    log(f"{'round':>5}  {'fault':<14} {'target':<8} {'exit':>4}  {'ran':>3}  {'summary':<26} {'redone':>6} "
        f"{'kept':>4}  ok")
    rounds = []
    for i, fault in enumerate(faults, 1):
        start = time.monotonic()
        rnd = game.play(fault, rng, blend_size=blend_size)
        rounds.append(rnd)
        ran = "?" if rnd.ran is None else rnd.ran
        log(f"{i:>5}  {fault:<14} {rnd.target or '-':<8} {rnd.code!s:>4}  {ran!s:>3}  {rnd.summary:<26} "
            f"{rnd.redone:>6} {rnd.kept:>4}  {'NO' if rnd.violations else 'yes'} ({time.monotonic() - start:.0f} s)",
            flush=True)
        for v in rnd.violations:
            log(f"       ! {v}", flush=True)
    return rounds


def final_line(rounds: list[Round], n_takes: int, seed: int) -> str:
    bad = sum(1 for r in rounds if r.violations)
    hit = sum(1 for r in rounds if r.fault in hostile.SIGNAL_FAULTS and r.code != 0)
    kinds = ", ".join(f"{k} {sum(r.fault == k for r in rounds)}" for k in hostile.FAULTS)
    return (f"hostile batch: {len(rounds)} rounds on {n_takes} takes (seed {seed}; {kinds}): "
            f"{len(rounds) - bad} clean, {bad} with violations; {hit} signals stopped a running batch or failed "
            f"a take; "
            f"{sum(r.redone for r in rounds)} takes redone and {sum(r.kept for r in rounds)} kept by the reruns")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--takes", type=int, default=20)
    p.add_argument("--rounds", type=int, default=20)
    p.add_argument("--seed", type=int, default=22)
    p.add_argument("--faults", default=",".join(hostile.FAULTS), help="the kinds to draw from (default: all)")
    p.add_argument("--work", type=Path, help="folder for the takes and results (default: a temporary one)")
    args = p.parse_args(argv)
    rng = random.Random(args.seed)
    with tempfile.TemporaryDirectory(prefix="hostile-") as tmp:
        work = args.work or Path(tmp)
        start = time.monotonic()
        game = setup(work, args.takes)
        rounds = play(game, plan(args.rounds, rng, args.faults.split(",")), rng)
        print(final_line(rounds, args.takes, args.seed) + f" ({time.monotonic() - start:.0f} s)")
    return 1 if any(r.violations for r in rounds) else 0


if __name__ == "__main__":
    sys.exit(main())
