"""``--bands`` text <-> band tuples (kept here while they move into the core), and the old import path.

:func:`parse_bands` and :func:`bands_text` stay in this module until they move into a core
module (another change does that); the beat-tracker options themselves live in
:mod:`dance_keypose.cli.beat_options`, re-exported here for the modules that still import
them from ``cli.options``.
"""

from __future__ import annotations

import argparse
import math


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


from .beat_options import add_beat_options, beat_params_from_args, tempo_bpm  # noqa: E402,F401 - old path
