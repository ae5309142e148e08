"""``beats``: the beats of an audio file, no Blender needed.

::

    python -m dance_keypose beats AUDIO [--json] [--bands LO-HI,...] [--tempo-min BPM] [--tempo-max BPM]
                                        [--tempo-hint BPM] [--method robust|paper]

Reads WAV, FLAC, OGG and MP3 through soundfile and runs
:func:`dance_keypose.core.beats.track_beats`. With ``--json`` prints one object
``{"tempo_bpm", "interval_s", "start_s", "beats_s", "strength", "warnings"}``
(seconds of the audio file; nulls and empty lists with a warning when no beat is
found, exit 0). A missing or unreadable file exits 1 with a one-line error; bad
options exit 2. Every default comes from :class:`~dance_keypose.core.params.BeatParams`.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import warnings

from ..core.errors import AudioError, InvalidInputError
from ..core.params import BeatParams
from . import EXIT_FAILED, EXIT_OK, EXIT_USAGE
from .detect import parse_bands

_BEAT = BeatParams()
#: Beat tracker methods (``BeatParams.method``).
METHODS = ("robust", "paper")
#: Digits kept for times and strengths in the output.
DIGITS = 6


def _tempo(text: str) -> float:
    from ..core.beats import TEMPO_LIMITS_BPM

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    lo, hi = TEMPO_LIMITS_BPM
    if not lo <= value <= hi:
        raise argparse.ArgumentTypeError(f"{text!r} is outside {lo:g}-{hi:g} BPM")
    return value


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``beats`` sub-command; defaults are read from BeatParams."""
    bands_default = ",".join(f"{lo:g}-{hi:g}" for lo, hi in _BEAT.bands_hz) or "one band over the whole spectrum"
    p = subparsers.add_parser(
        "beats", help="beats of an audio file (no Blender needed)",
        description="Beat tracking of an audio file (Shiratori et al. 2004, §2): onset components, "
                    "autocorrelation interval, pulse cross-correlation start, local-maximum tracking.")
    p.add_argument("audio", metavar="AUDIO", help="WAV, FLAC, OGG or MP3 file")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.add_argument("--bands", type=parse_bands, default=_BEAT.bands_hz, metavar="LO-HI,...",
                   help=f"frequency bands in Hz summed into D(t), eq. (3) (default: {bands_default})")
    p.add_argument("--tempo-min", type=_tempo, default=_BEAT.tempo_min_bpm, metavar="BPM",
                   help="slowest tempo considered (default: %(default)s)")
    p.add_argument("--tempo-max", type=_tempo, default=_BEAT.tempo_max_bpm, metavar="BPM",
                   help="fastest tempo considered (default: %(default)s)")
    p.add_argument("--tempo-hint", type=_tempo, default=_BEAT.tempo_hint_bpm, metavar="BPM",
                   help="prefer tempi near this (default: none)")
    p.add_argument("--method", choices=METHODS, default=_BEAT.method,
                   help="'paper' as printed, 'robust' with the measured improvements (default: %(default)s)")
    p.set_defaults(run=run)
    return p


def params_from_args(args) -> BeatParams:
    """The BeatParams a parsed command line asks for."""
    return dataclasses.replace(_BEAT, bands_hz=tuple(args.bands), tempo_min_bpm=args.tempo_min,
                               tempo_max_bpm=args.tempo_max, tempo_hint_bpm=args.tempo_hint,
                               method=args.method)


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
        "warnings": [str(w) for w in result.warnings],
    }


def run(args) -> int:
    from ..core.audio import load_audio
    from ..core.beats import check_params, track_beats

    params = params_from_args(args)
    try:
        check_params(params)
    except InvalidInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    try:
        samples, sr = load_audio(args.audio)
    except AudioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # they are in result.warnings
        result = track_beats(samples, sr=sr, params=params)
    if args.json:
        print(json.dumps(result_dict(result)))
        return EXIT_OK
    for w in result.warnings:
        print(f"warning: {w}", file=sys.stderr)
    if result.tempo_bpm is None:
        print("no beat found")
        return EXIT_OK
    print(f"tempo {result.tempo_bpm:.2f} BPM (interval {result.interval_s:.4f} s), start {result.start_s:.3f} s, "
          f"{result.n_beats} beats ({params.method})")
    print("time_s\tstrength")
    for t, s in zip(result.beat_times_s, result.strength):
        print(f"{t:.4f}\t{s:.3f}")
    return EXIT_OK
