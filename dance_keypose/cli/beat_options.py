"""The beat-tracker options shared by every command (``beats``, ``detect``): one definition.

``--bands LO-HI,...``, ``--tempo-min``, ``--tempo-max``, ``--tempo-hint``, the
tracker method, ``--meter`` and ``--first-downbeat``, with their defaults read from
:class:`~dance_keypose.core.params.BeatParams` and the same validators everywhere
(a tempo must lie inside :data:`dance_keypose.core.params.TEMPO_LIMITS_BPM`). The core's
analysis modules are imported only when a value is checked, so building a parser (and
``--help``) imports neither numpy nor scipy. ``--bands`` text is parsed by
:func:`dance_keypose.core.bands.parse_bands`.
"""

from __future__ import annotations

import argparse
import dataclasses
import math

from ..core.bands import describe_bands
from ..core.bands import parse_bands as _parse_bands
from ..core.errors import InvalidInputError
from ..core.params import BEAT_METHODS as METHODS
from ..core.params import TEMPO_LIMITS_BPM, BeatParams
from .validators import FRAME

_BEAT = BeatParams()
#: ``--first-downbeat Ns``: no music of a dance runs longer than a day; a larger time is a typo
#: (``1e9s``), which would otherwise move the downbeat to the last beat and shift every count.
MAX_DOWNBEAT_S = 86400.0


def parse_bands(text: str) -> tuple[tuple[float, float], ...]:
    """:func:`dance_keypose.core.bands.parse_bands` as an argparse ``type=`` (ArgumentTypeError)."""
    try:
        return _parse_bands(text)
    except InvalidInputError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def tempo_bpm(text: str) -> float:
    """A tempo in BPM inside :data:`dance_keypose.core.params.TEMPO_LIMITS_BPM` (argparse ``type=``)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    lo, hi = TEMPO_LIMITS_BPM
    if not (math.isfinite(value) and lo <= value <= hi):
        raise argparse.ArgumentTypeError(f"{text!r} is outside {lo:g}-{hi:g} BPM")
    return value


def first_downbeat(text: str) -> str:
    """A downbeat the user marks, ``FRAME`` or ``Ns`` (:func:`dance_keypose.core.meter.parse_downbeat`),
    as an argparse ``type=``: checked here, kept as the text."""
    from ..core.meter import parse_downbeat  # numpy only once a value is checked

    try:
        unit, value = parse_downbeat(text)
    except InvalidInputError as err:
        raise argparse.ArgumentTypeError(str(err)) from None
    if unit == "s" and value > MAX_DOWNBEAT_S:
        raise argparse.ArgumentTypeError(f"{text!r} lies past any music: give a time of the music within "
                                         f"{MAX_DOWNBEAT_S:g} s (seconds, e.g. 4.5s)")
    if unit == "frame" and not FRAME.contains(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a scene frame ({FRAME.text()})")
    return text.strip()


def add_beat_options(parser_or_group, *, method_flag: str = "--method") -> None:
    """Add ``--bands``, ``--tempo-min``, ``--tempo-max``, ``--tempo-hint`` and the method option.

    Parameters
    ----------
    parser_or_group : argparse.ArgumentParser or argument group
    method_flag : str
        Spelling of the method option (``detect`` says ``--beat-method``); its ``dest`` is
        always ``method``.
    """
    methods = METHODS
    g = parser_or_group
    lo, hi = TEMPO_LIMITS_BPM
    g.add_argument("--bands", type=parse_bands, default=_BEAT.bands_hz, metavar="LO-HI,...",
                   help=f"frequency bands in Hz summed into D(t), eq. (3) (default: {describe_bands(_BEAT.bands_hz)})")
    g.add_argument("--tempo-min", type=tempo_bpm, default=_BEAT.tempo_min_bpm, metavar="BPM",
                   help=f"slowest tempo considered, BPM, {lo:g}-{hi:g} (default: %(default)s)")
    g.add_argument("--tempo-max", type=tempo_bpm, default=_BEAT.tempo_max_bpm, metavar="BPM",
                   help=f"fastest tempo considered, BPM, {lo:g}-{hi:g} (default: %(default)s)")
    g.add_argument("--tempo-hint", type=tempo_bpm, default=_BEAT.tempo_hint_bpm, metavar="BPM",
                   help=f"prefer tempi near this one, BPM, {lo:g}-{hi:g} (default: none)")
    g.add_argument(method_flag, dest="method", choices=methods, default=_BEAT.method,
                   help="'paper' as printed, 'robust' with the measured improvements (default: %(default)s)")
    g.add_argument("--meter", type=int, choices=range(2, 13), default=_BEAT.meter, metavar="N",
                   help="beats per bar, 2-12 (default: from the music)")
    g.add_argument("--first-downbeat", type=first_downbeat, default=None, metavar="FRAME|Ns",
                   help="the beat nearest this scene frame (120) or time of the music (4.5s) is a downbeat: the "
                        "counts are renumbered from it, as Adjust Beats' Downbeat Here does (with --meter or the "
                        "music's meter, else 4 per bar; default: from the music)")


def beat_params_from_args(args: argparse.Namespace) -> BeatParams:
    """The :class:`BeatParams` a command line parsed with :func:`add_beat_options` asks for.

    Range checks across options (``--tempo-min`` below ``--tempo-max``, the hint inside
    the range) are :func:`dance_keypose.core.beats.check_params`' job.
    """
    return dataclasses.replace(_BEAT, bands_hz=tuple(args.bands), tempo_min_bpm=args.tempo_min,
                               tempo_max_bpm=args.tempo_max, tempo_hint_bpm=args.tempo_hint,
                               method=args.method, meter=args.meter)
