"""A whole process for paired timing of the beat tracker (``farm-bench --vs``): one checkout's ``track_beats``
run 5 times on one audio file, decoding it once.

    python tools/beats_repeat.py --write-input m3.flac          # the bench's 3-minute input, once
    farm-bench -n 7 --vs "python tools/beats_repeat.py OTHER_CHECKOUT m3.flac" -- python tools/beats_repeat.py . m3.flac

``OTHER_CHECKOUT`` is another checkout of this repository (``git worktree add --detach ../base COMMIT``).
"""

from __future__ import annotations

import sys
from pathlib import Path


def main(argv: list[str]) -> int:
    if argv[:1] == ["--write-input"] and len(argv) == 2:
        import soundfile

        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from bench_beats import SR, make_input

        soundfile.write(argv[1], make_input(180.0), SR)
        return 0
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    sys.path.insert(0, str(Path(argv[0]).resolve()))
    from dance_keypose.core.audio import load_audio
    from dance_keypose.core.beats import track_beats

    y, sr = load_audio(argv[1])
    for _ in range(5):
        track_beats(y, sr=sr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
