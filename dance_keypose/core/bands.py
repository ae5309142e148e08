"""Frequency bands as text: ``"0-200,200-400"`` <-> ``((0.0, 200.0), (200.0, 400.0))`` (Hz).

One spelling for the panel's Bands field and the command line's ``--bands``; the empty text
and the empty tuple are the same thing (no split: one band over the whole spectrum).
"""

from __future__ import annotations

import math

from .errors import InvalidInputError

#: What the empty tuple of bands means, for help texts.
WHOLE_SPECTRUM = "one band over the whole spectrum"


def parse_bands(text: str) -> tuple[tuple[float, float], ...]:
    """``"0-200,200-400"`` -> ``((0.0, 200.0), (200.0, 400.0))`` (Hz); ``""`` -> ``()``.

    Raises
    ------
    InvalidInputError
        Naming the malformed band (``LO-HI`` with ``0 <= LO < HI``, both finite).
    """
    bands = []
    for part in filter(None, (p.strip() for p in text.split(","))):
        lo, sep, hi = part.partition("-")
        try:
            band = (float(lo), float(hi))
        except ValueError:
            band = None
        if not sep or band is None or not (0 <= band[0] < band[1] and math.isfinite(band[1])):
            raise InvalidInputError(f"bad band {part!r}: want LO-HI in Hz with 0 <= LO < HI, e.g. 0-200")
        bands.append(band)
    return tuple(bands)


def bands_text(bands_hz) -> str:
    """``((0, 200), (200, 400))`` -> ``"0-200,200-400"``; ``()`` -> ``""`` (what parses back to it)."""
    return ",".join(f"{lo:g}-{hi:g}" for lo, hi in bands_hz)


def describe_bands(bands_hz) -> str:
    """:func:`bands_text`, or :data:`WHOLE_SPECTRUM` for no bands (help texts)."""
    return bands_text(bands_hz) or WHOLE_SPECTRUM
