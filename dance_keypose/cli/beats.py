"""``beats``: the beats of an audio file, no Blender needed.

::

    python -m dance_keypose beats AUDIO [--json] [--bands LO-HI,...] [--tempo-min BPM] [--tempo-max BPM]
                                        [--tempo-hint BPM] [--method robust|paper] [--meter N]

Reads WAV, FLAC, OGG and MP3 through soundfile and runs
:func:`dance_keypose.core.beats.track_beats`. With ``--json`` prints one object
``{"tempo_bpm", "interval_s", "start_s", "beats_s", "strength", "meter", "beat_in_bar", "warnings", "grid"}``
(seconds of the audio file; ``meter`` beats per bar or null when unsure, ``beat_in_bar``
1 on a downbeat .. meter, 0 when the meter is unknown; ``grid``: ``{"why", "alternatives": [{"tempo_bpm",
"meter", "phase", "score", "why"}, ...]}``, the grid decision's runner-ups; nulls and empty lists with a
warning when no beat is found, exit 0). A missing or unreadable file exits 1 with a one-line error; bad
options exit 2. Every default comes from :class:`~dance_keypose.core.params.BeatParams`;
the beat options are defined once, in :mod:`dance_keypose.cli.beat_options`.
"""

from __future__ import annotations

import argparse
import json
import sys

from ..core.errors import AudioError, InvalidInputError
from .beat_options import add_beat_options, beat_params_from_args
from .exits import EXIT_FAILED, EXIT_OK, EXIT_USAGE

#: Digits kept for times and strengths in the output.
DIGITS = 6


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``beats`` sub-command; defaults are read from BeatParams (cli/beat_options.py)."""
    p = subparsers.add_parser(
        "beats", help="beats of an audio file (no Blender needed)",
        description="Beat tracking of an audio file (Shiratori et al. 2004, §2): onset components, "
                    "autocorrelation interval, pulse cross-correlation start, local-maximum tracking.")
    p.add_argument("audio", metavar="AUDIO", help="WAV, FLAC, OGG or MP3 file")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    add_beat_options(p)
    p.set_defaults(run=run)
    return p


def result_dict(result) -> dict:
    """The ``--json`` object of a BeatResult."""
    def num(v):
        return None if v is None else round(float(v), DIGITS)

    return {
        "tempo_bpm": num(result.tempo_bpm),
        "interval_s": num(result.interval_s),
        "start_s": num(result.start_s),
        "beats_s": [round(float(t), DIGITS) for t in result.beat_times_s],
        "strength": [round(float(s), DIGITS) for s in result.strength],
        "meter": None if result.meter is None else int(result.meter),
        "beat_in_bar": [int(c) for c in result.beat_in_bar],
        "warnings": [str(w) for w in result.warnings],
        "grid": {"why": result.grid_why,
                 "alternatives": [{"tempo_bpm": num(c.tempo_bpm), "meter": c.meter, "phase": int(c.phase),
                                   "score": num(c.music_score), "why": c.why} for c in result.alternatives]},
    }


def with_first_downbeat(result, downbeat_s: float, *, meter: int | None):
    """``result`` with its counts renumbered from the beat nearest ``downbeat_s`` (music time), as Blender's
    ``--first-downbeat`` and Downbeat Here do (:func:`dance_keypose.core.beat_grid.with_downbeat`: ``meter``,
    else the music's, else 4 per bar); no warning asks to mark the downbeat any more."""
    import dataclasses

    from ..core import beat_grid

    grid = beat_grid.BeatGrid(times=result.beat_times_s, audio_s=result.beat_times_s, meter=result.meter,
                              beat_in_bar=result.beat_in_bar, meter_confidence=result.meter_confidence)
    grid = beat_grid.with_downbeat(grid, at=downbeat_s, on="audio", meter=meter)
    return dataclasses.replace(result, beat_in_bar=grid.counts(), meter=grid.meter,
                               meter_confidence=grid.meter_confidence,
                               warnings=beat_grid.without_downbeat_hint(result.warnings))


def run(args) -> int:
    from ..core.beats import check_params
    from ..core.meter import parse_downbeat
    from ..core.onset_blocks import track_file_beats

    params = beat_params_from_args(args)
    try:
        check_params(params)
        down = None if args.first_downbeat is None else parse_downbeat(args.first_downbeat)
        if down is not None and down[0] != "s":
            raise InvalidInputError(f"--first-downbeat {args.first_downbeat}: an audio file has no frames, "
                                    "give the time of the music in seconds (4.5s)")
    except InvalidInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    try:  # a long file in blocks: bounded memory (warnings come in result.warnings only)
        result = track_file_beats(args.audio, params=params)
    except AudioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    if down is not None:  # as Blender's --first-downbeat and Downbeat Here (core/beat_grid.py)
        result = with_first_downbeat(result, down[1], meter=params.meter)
    if args.json:
        print(json.dumps(result_dict(result)))
        return EXIT_OK
    for w in result.warnings:
        print(f"warning: {w}", file=sys.stderr)
    if result.tempo_bpm is None:
        print("no beat found")
        return EXIT_OK
    print(f"tempo {result.tempo_bpm:.2f} BPM (interval {result.interval_s:.4f} s), start {result.start_s:.3f} s, "
          f"{result.n_beats} beats ({params.method}), "
          + (f"{result.meter} beats per bar" if result.meter else "meter unclear"))
    print("time_s\tstrength\tbeat_in_bar")
    for t, s, c in zip(result.beat_times_s, result.strength, result.beat_in_bar):
        print(f"{t:.4f}\t{s:.3f}\t{c}")
    return EXIT_OK
