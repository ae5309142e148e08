"""The beat-tracker options shared by every command (``beats``, ``detect``): one definition.

``--bands LO-HI,...``, ``--tempo-min``, ``--tempo-max``, ``--tempo-hint`` and the
tracker method, with their defaults read from
:class:`~dance_keypose.core.params.BeatParams` and the same validators everywhere
(a tempo must lie inside :data:`dance_keypose.core.beats.TEMPO_LIMITS_BPM`). The core
is imported lazily, so building a parser stays light.
"""

from __future__ import annotations

import argparse
import dataclasses
import math

from ..core.params import BeatParams

_BEAT = BeatParams()


def parse_bands(text: str) -> tuple[tuple[float, float], ...]:
    """``"0-200,200-400"`` -> ``((0.0, 200.0), (200.0, 400.0))`` (Hz); ``""`` -> ``()``.

    Raises
    ------
    argparse.ArgumentTypeError
        Naming the malformed band.
    """
    bands = []
    for part in filter(None, (p.strip() for p in text.split(","))):
        lo, sep, hi = part.partition("-")
        try:
            band = (float(lo), float(hi))
        except ValueError:
            band = None
        if not sep or band is None or not (0 <= band[0] < band[1] and math.isfinite(band[1])):
            raise argparse.ArgumentTypeError(f"bad band {part!r}: want LO-HI in Hz with 0 <= LO < HI, e.g. 0-200")
        bands.append(band)
    return tuple(bands)


def bands_text(bands: tuple[tuple[float, float], ...]) -> str:
    """``((0, 200), (200, 400))`` -> ``"0-200,200-400"``; ``()`` -> the default's description."""
    return ",".join(f"{lo:g}-{hi:g}" for lo, hi in bands) or "one band over the whole spectrum"


def tempo_bpm(text: str) -> float:
    """A tempo in BPM inside :data:`dance_keypose.core.beats.TEMPO_LIMITS_BPM` (argparse ``type=``)."""
    from ..core.beats import TEMPO_LIMITS_BPM

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    lo, hi = TEMPO_LIMITS_BPM
    if not (math.isfinite(value) and lo <= value <= hi):
        raise argparse.ArgumentTypeError(f"{text!r} is outside {lo:g}-{hi:g} BPM")
    return value


def add_beat_options(parser_or_group, *, method_flag: str = "--method") -> None:
    """Add ``--bands``, ``--tempo-min``, ``--tempo-max``, ``--tempo-hint`` and the method option.

    Parameters
    ----------
    parser_or_group : argparse.ArgumentParser or argument group
    method_flag : str
        Spelling of the method option (``detect`` says ``--beat-method``); its ``dest`` is
        always ``method``.
    """
    from ..core.beats import METHODS

    g = parser_or_group
    g.add_argument("--bands", type=parse_bands, default=_BEAT.bands_hz, metavar="LO-HI,...",
                   help=f"frequency bands in Hz summed into D(t), eq. (3) (default: {bands_text(_BEAT.bands_hz)})")
    g.add_argument("--tempo-min", type=tempo_bpm, default=_BEAT.tempo_min_bpm, metavar="BPM",
                   help="slowest tempo considered, BPM (default: %(default)s)")
    g.add_argument("--tempo-max", type=tempo_bpm, default=_BEAT.tempo_max_bpm, metavar="BPM",
                   help="fastest tempo considered, BPM (default: %(default)s)")
    g.add_argument("--tempo-hint", type=tempo_bpm, default=_BEAT.tempo_hint_bpm, metavar="BPM",
                   help="prefer tempi near this one, BPM (default: none)")
    g.add_argument(method_flag, dest="method", choices=METHODS, default=_BEAT.method,
                   help="'paper' as printed, 'robust' with the measured improvements (default: %(default)s)")
    g.add_argument("--meter", type=int, choices=range(2, 13), default=_BEAT.meter, metavar="N",
                   help="beats per bar, 2-12 (default: from the music)")


def beat_params_from_args(args: argparse.Namespace) -> BeatParams:
    """The :class:`BeatParams` a command line parsed with :func:`add_beat_options` asks for.

    Range checks across options (``--tempo-min`` below ``--tempo-max``, the hint inside
    the range) are :func:`dance_keypose.core.beats.check_params`' job.
    """
    return dataclasses.replace(_BEAT, bands_hz=tuple(args.bands), tempo_min_bpm=args.tempo_min,
                               tempo_max_bpm=args.tempo_max, tempo_hint_bpm=args.tempo_hint,
                               method=args.method, meter=args.meter)
