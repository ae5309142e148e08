"""`make bench`: run every benchmark in turn; each writes out/bench/<name>.json and prints a table.

Usage: python tools/bench.py [NAME ...]   (names: beats, keyposes, moves, blender; default all)
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BENCHES = ("beats", "keyposes", "moves", "blender")


def main(argv: list[str]) -> int:
    names = argv or list(BENCHES)
    failed = []
    for name in names:
        script = ROOT / "tools" / f"bench_{name}.py"
        if not script.exists():
            print(f"bench {name}: {script} is missing", file=sys.stderr)
            failed.append(name)
            continue
        print(f"\n## {name}\n", flush=True)
        if subprocess.call([sys.executable, str(script)], cwd=ROOT) != 0:
            failed.append(name)
    if failed:
        print(f"failed: {', '.join(failed)}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
