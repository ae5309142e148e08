"""Bring your own beats: read a beats file into times (s) and, when it has them, positions in bar.

Formats (told apart by the text itself):

- one time in seconds per line; ``#`` starts a comment; further columns separated by spaces,
  tabs, commas or semicolons are ignored, except an integer second column, which is the
  position in bar of the beat/downbeat TSV that the usual neural trackers write
  (``time position`` per line, 1 = downbeat, whitespace or tab separated: madmom's
  ``DBNDownBeatTracker``, beat_this, ``*.beats`` annotations);
- a second column ``Beat`` / ``DownBeat`` (annotation tools): the beats are counted on from
  each DownBeat (1), 0 before the first;
- the JSON that ``beats --json`` prints (``{"beats_s": [...], "beat_in_bar": [...]}``; the keys
  ``beat_times_s``, ``beats``, ``times_s`` are read too), or a JSON list of times or of
  ``{"time_s": t}`` objects.

The times-only behaviour is that of the adapter's former ``parse_beat_file`` (the adapter,
``blender/run/beats.py``, now reads beats files only through this reader); the positions are the extension.
Pure: no Blender, no path expansion
(the caller resolves ``//`` paths).
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass

import numpy as np

from .errors import InvalidInputError

#: JSON object keys holding the beat times, in the order tried.
TIME_KEYS = ("beats_s", "beat_times_s", "beats", "times_s")
#: Second-column labels of annotation tools and their position in bar (1 = downbeat, 0 = unknown).
LABELS = {"downbeat": 1, "beat": 0}
#: A beats file larger than this (characters) is not a list of beat times.
MAX_BYTES = 64 * 2**20
#: A first column ``0,6000``: digits, one comma, digits (a decimal comma, or ``time,position``).
_COMMA_PAIR = re.compile(r"^[-+]?\d+,\d+$")


@dataclass(frozen=True)
class BeatFile:
    """The beats of a file.

    Attributes
    ----------
    times_s : np.ndarray [shape=(n,)], seconds, increasing, unique
    positions : np.ndarray [shape=(n,), dtype=int] or None
        Position of each beat in its bar (1 = downbeat), 0 where the file does not say; None when the
        file holds no position at all.
    meter : int or None
        Beats per bar: the largest position when the file numbers the beats, else None.
    """

    times_s: np.ndarray
    positions: np.ndarray | None
    meter: int | None


def read_beat_file(path) -> BeatFile:
    """Read a beats file (see the module docstring for the formats).

    Raises
    ------
    InvalidInputError
        Missing or unreadable file, a line that is not a time, no time, NaN/inf; the message names it.
    """
    path = os.fspath(path) if path else ""
    if not path:
        raise InvalidInputError("beat source 'file' needs a beats file (one time in seconds per line)")
    if not os.path.isfile(path):
        raise InvalidInputError(f"beats file not found: {path}")
    try:
        with open(path, encoding="utf-8-sig") as fh:  # a UTF-8 byte-order mark (Windows editors) is fine
            text = fh.read(MAX_BYTES + 1)
        if len(text) > MAX_BYTES:
            raise InvalidInputError(f"beats file {path} is larger than {MAX_BYTES // 2**20} MB: it is not a "
                                    "list of beat times")
    except (OSError, UnicodeDecodeError) as err:
        raise InvalidInputError(f"cannot read the beats file {path}: {err}") from None
    return parse_beat_text(text, name=path)


def read_beat_times(path) -> np.ndarray:
    """Only the times (s) of :func:`read_beat_file`: ``parse_beat_file``'s result, unique and sorted."""
    return read_beat_file(path).times_s


def parse_beat_text(text: str, *, name: str = "<text>") -> BeatFile:
    """:func:`read_beat_file` on the file's text; ``name`` is used in messages."""
    if text.lstrip().startswith(("{", "[")):
        times, pos = _parse_json(text, name)
    else:
        times, pos = _parse_lines(text, name)
    if not np.all(np.isfinite(times)):
        raise InvalidInputError(f"beats file {name} holds NaN or infinite times")
    if times.size == 0:
        raise InvalidInputError(f"beats file {name} holds no beat times")
    times, first = np.unique(times, return_index=True)
    if pos is None:
        return BeatFile(times_s=times, positions=None, meter=None)
    pos = pos[first]
    if np.any(pos == 1) and not np.any(pos > 1):  # Beat/DownBeat labels: count on from each downbeat
        pos = _count_from_downbeats(pos)
    _check_counting(pos, times, name)
    numbered = pos[pos > 0]
    meter = int(numbered.max()) if numbered.size and numbered.max() >= 2 else None
    return BeatFile(times_s=times, positions=pos, meter=meter)


def _check_counting(pos: np.ndarray, times: np.ndarray, name: str) -> None:
    """Positions must count bars: after position p comes p + 1 or a new bar's 1 (0 = unknown breaks the count).

    Raises
    ------
    InvalidInputError
        For a jump (1, 2, 3, 4, 7): the meter would be read as the largest position.
    """
    prev, cur = pos[:-1], pos[1:]
    bad = np.flatnonzero((prev > 0) & (cur > 0) & (cur != prev + 1) & (cur != 1))
    if bad.size:
        i = int(bad[0]) + 1
        raise InvalidInputError(f"beats file {name}: the positions in bar do not count (position {int(pos[i])} "
                                f"after {int(pos[i - 1])} at {times[i]:.3f} s; a bar counts 1, 2, ... and starts "
                                "again at 1): fix them or drop the second column")


def _count_from_downbeats(pos: np.ndarray) -> np.ndarray:
    """1 at each downbeat, 2, 3, ... after it; 0 before the first downbeat."""
    down = np.cumsum(pos == 1)
    idx = np.arange(pos.size)
    last_down = np.maximum.accumulate(np.where(pos == 1, idx, -1))
    return np.where(down > 0, idx - last_down + 1, 0).astype(int)


def _parse_json(text: str, name: str) -> tuple[np.ndarray, np.ndarray | None]:
    try:
        data = json.loads(text)
    except ValueError as err:
        raise InvalidInputError(f"beats file {name} is not valid JSON: {err}") from None
    positions = None
    if isinstance(data, dict):
        for key in TIME_KEYS:
            if key in data:
                positions = data.get("beat_in_bar")
                data = data[key]
                break
        else:
            raise InvalidInputError(f"beats file {name}: JSON object without 'beats_s' "
                                    f"(keys: {', '.join(map(str, data))})")
    try:
        times = np.asarray([float(v["time_s"] if isinstance(v, dict) else v) for v in data], dtype=float)
    except (TypeError, ValueError, KeyError) as err:
        raise InvalidInputError(f"beats file {name}: the beats are not numbers ({err})") from None
    pos = None
    if positions is not None:
        try:
            pos = np.asarray([int(p) for p in positions], dtype=int)
        except (TypeError, ValueError) as err:
            raise InvalidInputError(f"beats file {name}: beat_in_bar is not whole numbers ({err})") from None
        if pos.size != times.size:
            raise InvalidInputError(f"beats file {name}: {pos.size} beat_in_bar values for {times.size} beats")
    return times, pos


def _parse_lines(text: str, name: str) -> tuple[np.ndarray, np.ndarray | None]:
    _refuse_decimal_commas(text, name)
    values, positions = [], []
    for n, line in enumerate(text.splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        cols = line.replace(",", " ").replace(";", " ").split()
        try:
            values.append(float(cols[0]))
        except ValueError:
            raise InvalidInputError(f"beats file {name}, line {n}: {cols[0]!r} is not a time in "
                                    "seconds") from None
        positions.append(_position(cols[1]) if len(cols) > 1 else None)
    times = np.asarray(values, dtype=float)
    if not positions or any(p is None for p in positions):
        return times, None  # a column of positions counts only when every line has one
    return times, np.asarray(positions, dtype=int)


def _refuse_decimal_commas(text: str, name: str) -> None:
    """Refuse times written with a decimal comma (``0,6000``), which would read as time 0, position 6000.

    A first column ``digits,digits`` is a decimal comma when the digits after the comma are no
    position in bar (a leading zero, or more than :func:`_position` accepts); one such line makes the
    whole file one of decimal commas. (``3,1`` alone could be ``time,position`` and is read so.)

    Raises
    ------
    InvalidInputError
    """
    for n, line in enumerate(text.splitlines(), 1):
        first = line.split("#", 1)[0].replace(";", " ").split()
        if not first or not _COMMA_PAIR.match(first[0]):
            continue
        after = first[0].split(",", 1)[1]
        if after.startswith("0") or _position(after) is None:
            raise InvalidInputError(f"beats file {name}, line {n}: {first[0]!r} has a decimal comma; write the "
                                    f"times with a decimal point ({first[0].replace(',', '.')})")


def _position(col: str) -> int | None:
    """Position in bar from a second column: a whole number >= 1, or a Beat/DownBeat label; else None."""
    label = LABELS.get(col.lower())
    if label is not None:
        return label
    try:
        v = float(col)
    except ValueError:
        return None
    return int(v) if v.is_integer() and 1 <= v <= 64 else None
