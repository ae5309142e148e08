"""Argument validators: argparse ``type=`` functions that check a value's range at parse time.

Every numeric option of the command line goes through one of these, so a value out of range
is bad usage (exit 2) with the valid range in the message, and the same range text is
printed in ``--help`` (:meth:`Number.text`). Nothing here imports numpy, scipy or bpy:
building and checking the parser stays light.
"""

from __future__ import annotations

import argparse
import dataclasses
import math


@dataclasses.dataclass(frozen=True)
class Number:
    """A range of numbers, usable as an argparse ``type=``.

    Parameters
    ----------
    lo, hi : float, optional
        Bounds (None = unbounded on that side).
    lo_open, hi_open : bool
        Whether the bound itself is excluded.
    integer : bool
        Whole numbers only.
    unit : str
        Printed after the range (``"s"``, ``"m/s"``, ...).
    """

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    integer: bool = False
    unit: str = ""

    def __call__(self, text: str) -> float | int:
        try:
            value = int(text) if self.integer else float(text)
        except ValueError:
            kind = "an integer" if self.integer else "a number"
            raise argparse.ArgumentTypeError(f"not {kind}: {text!r} (valid: {self.text()})") from None
        if not math.isfinite(value) or not self.contains(value):
            raise argparse.ArgumentTypeError(f"{text!r} is out of range: must be {self.text()}")
        return value

    def contains(self, value: float) -> bool:
        """Whether ``value`` lies in the range."""
        if self.lo is not None and (value <= self.lo if self.lo_open else value < self.lo):
            return False
        if self.hi is not None and (value >= self.hi if self.hi_open else value > self.hi):
            return False
        return True

    def text(self) -> str:
        """The range as help and errors print it, e.g. ``> 0 and <= 0.5`` or ``1-3``."""
        unit = f" {self.unit}" if self.unit else ""
        if self.integer and self.lo is not None and self.hi is not None and not (self.lo_open or self.hi_open):
            return f"{self.lo:g}-{self.hi:g}{unit}"
        parts = []
        if self.lo is not None:
            parts.append(f"{'>' if self.lo_open else '>='} {self.lo:g}")
        if self.hi is not None:
            parts.append(f"{'<' if self.hi_open else '<='} {self.hi:g}")
        return (" and ".join(parts) or "any finite number") + unit


#: Seconds that may be negative (an offset).
ANY_SECONDS = Number(unit="s")
POSITIVE = Number(lo=0, lo_open=True)
POSITIVE_SECONDS = Number(lo=0, lo_open=True, unit="s")
NON_NEGATIVE_SECONDS = Number(lo=0, unit="s")
POSITIVE_SPEED = Number(lo=0, lo_open=True, unit="m/s")
NON_NEGATIVE_METRES = Number(lo=0, unit="m")
#: ``--window``: half-width around a beat as a fraction of the beat interval (windows of
#: neighbouring beats would overlap beyond one half).
BEAT_FRACTION = Number(lo=0, hi=0.5, lo_open=True)
#: ``--jobs``: worker processes.
JOBS = Number(lo=1, hi=256, integer=True)
#: ``--min-components``: moving components (left hand, right hand, feet: ``core.keyposes.COMPONENTS``).
MIN_COMPONENTS = Number(lo=1, hi=3, integer=True)
#: ``--frame-range``: Blender's own frame limits.
FRAME = Number(lo=-1048574, hi=1048574, integer=True)


def ranged_help(text: str, number: Number, default: str = "%(default)s") -> str:
    """``text`` followed by the valid range and the default, as every numeric option's help reads."""
    return f"{text} ({number.text()}; default: {default})"


class UsageError(Exception):
    """The command line contradicts itself or names a bad value or path (exit 2)."""
