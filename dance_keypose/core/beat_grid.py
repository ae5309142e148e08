"""Beat grids as values: renumber from a downbeat, halve, double, shift, re-grid, counts from a file.

A :class:`BeatGrid` is the beats and everything that follows them (the music's time of each beat,
its strength, its count in the bar); every function here returns a new grid and changes nothing.
The panel's Adjust Beats, the ``beats`` command, the dancer's check and :func:`.analyse.analyse`
call the same functions, so a correction means the same everywhere.

The grid's clock is the caller's: ``times`` in seconds (``rate`` 1, the core and the ``beats``
command) or in scene frames (``rate`` = fps, the Blender run's kept beats); ``audio_s`` is the
music's own clock and follows the beats.

Counts: ``beat_in_bar`` is 1 on a downbeat, 2 .. meter after it, 0 (or None) when unknown.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .errors import InvalidInputError
from .meter import bar_numbers, counts_from_downbeat, estimate_meter, renumber_from_downbeat
from .params import TEMPO_LIMITS_BPM

#: Beats per bar assumed when the user marks a downbeat and neither they nor the music gave a meter.
DEFAULT_METER = 4
#: Every warning that asks the user to mark the first downbeat names this option (the tracker's and the
#: source's): once they have marked it, :func:`with_downbeat` drops such warnings.
MARK_DOWNBEAT_HINT = "--first-downbeat"


@dataclass(frozen=True)
class BeatGrid:
    """Beats and what follows them.

    Attributes
    ----------
    times : np.ndarray [shape=(n,)], increasing, on the caller's clock (seconds, or scene frames)
    rate : float > 0, clock units per second (1 for seconds, fps for scene frames)
    audio_s : np.ndarray [shape=(n,)] or None, the music's time of each beat (s; NaN where unknown)
    strength : np.ndarray [shape=(n,)] or None, 0..1 (NaN where unknown)
    beat_in_bar : np.ndarray [shape=(n,)] int or None, 1 = downbeat, 0 = unknown; None: all unknown
    meter : int or None, beats per bar
    meter_confidence : float, 0..1 (1 for counts the user or a file gave)
    bar : np.ndarray [shape=(n,)] int or None, the bar of each beat when not the one the counts imply
        (a frame range kept bar 12 as bar 12); None: :func:`.meter.bar_numbers` of the counts
    tempo_bpm : float or None
    adjusted : str, the hand corrections applied (``"halved, shifted +10 ms"``)
    """

    times: np.ndarray
    rate: float = 1.0
    audio_s: np.ndarray | None = None
    strength: np.ndarray | None = None
    beat_in_bar: np.ndarray | None = None
    meter: int | None = None
    meter_confidence: float = 0.0
    bar: np.ndarray | None = None
    tempo_bpm: float | None = None
    adjusted: str = ""

    @property
    def size(self) -> int:
        return int(np.size(self.times))

    def counts(self) -> np.ndarray:
        """``beat_in_bar`` as ints, 0 (unknown) for every beat without a meter. [shape=(n,)]"""
        if self.beat_in_bar is None or self.meter is None:
            return np.zeros(self.size, dtype=int)
        return np.asarray(self.beat_in_bar, dtype=int).reshape(-1)

    def bars(self) -> np.ndarray:
        """Bar of each beat (1 = the first downbeat's bar, 0 before it or unknown). [shape=(n,)] int"""
        if self.bar is not None and self.meter is not None:
            return np.asarray(self.bar, dtype=int).reshape(-1)
        return bar_numbers(self.counts())

    def seconds(self) -> np.ndarray:
        """``times`` in seconds on the grid's clock (``times / rate``)."""
        return np.asarray(self.times, dtype=float) / self.rate  # units / (units/s) = s


def tempo_of(grid: BeatGrid) -> float | None:
    """The grid's tempo (BPM): its own, else from the median interval; None with fewer than 2 beats."""
    if grid.tempo_bpm is not None:
        return float(grid.tempo_bpm)
    if grid.size < 2:
        return None
    return 60.0 / float(np.median(np.diff(grid.seconds())))  # s/min / (s/beat)


def _note(grid: BeatGrid, note: str) -> str:
    return ", ".join(filter(None, [grid.adjusted, note]))


def _unknown_counts() -> dict:
    return {"beat_in_bar": None, "meter": None, "meter_confidence": 0.0, "bar": None}


def without_downbeat_hint(warnings) -> tuple[str, ...]:
    """``warnings`` without those asking the user to mark the first downbeat (:data:`MARK_DOWNBEAT_HINT`)."""
    return tuple(w for w in warnings if MARK_DOWNBEAT_HINT not in w)


def with_downbeat(grid: BeatGrid, *, at: float, on: str = "times", meter: int | None = None,
                  note: str = "") -> BeatGrid:
    """The counts renumbered with the beat nearest ``at`` a downbeat (Downbeat Here, ``--first-downbeat``).

    Parameters
    ----------
    grid : BeatGrid
    at : float, a time on the clock named by ``on``
    on : ``"times"`` (the grid's own clock) or ``"audio"`` (the music's seconds, ``audio_s``)
    meter : int, optional, the user's (``--meter``); else the grid's; else :data:`DEFAULT_METER`
    note : str, a hand correction to add to ``adjusted`` (Downbeat Here: ``"downbeat at frame 120"``;
        `` (4 per bar)`` is appended)

    Raises
    ------
    InvalidInputError
        ``on="audio"`` and the grid has no music times, or ``at`` is not finite.
    """
    if on not in ("times", "audio"):
        raise InvalidInputError(f"a downbeat is on 'times' or 'audio', got {on!r}")
    if grid.size == 0:
        return grid
    if on == "audio" and grid.audio_s is None:
        raise InvalidInputError("these beats have no music times: give the downbeat as a scene frame instead")
    meter = int(meter or grid.meter or DEFAULT_METER)
    clock = np.asarray(grid.times if on == "times" else grid.audio_s, dtype=float)
    counts = renumber_from_downbeat(clock, meter=meter, downbeat_s=float(at))  # the nearest beat on that clock
    adjusted = _note(grid, f"{note} ({meter} per bar)") if note else grid.adjusted
    return dataclasses.replace(grid, beat_in_bar=counts, meter=meter, meter_confidence=1.0, bar=None,
                               adjusted=adjusted)


def counted_from_first(grid: BeatGrid, meter: int) -> BeatGrid:
    """Counts in ``meter`` from the first beat (a forced meter on beats that mark no downbeat):
    confidence 0, so that it is known to be a guess."""
    counts = counts_from_downbeat(grid.size, int(meter), 0)
    return dataclasses.replace(grid, beat_in_bar=counts, meter=int(meter), meter_confidence=0.0, bar=None)


def file_counts(positions, meter) -> tuple[np.ndarray | None, int | None]:
    """A beats file's positions in the bar as counts, with its meter (None, None without): every beat's
    position (the neural trackers' TSV, ``beats --json``); positions missing (0) before the first downbeat
    count back from it."""
    if positions is None or meter is None or not np.any(np.asarray(positions) == 1):
        return None, None
    pos = np.asarray(positions, dtype=int).copy()
    first = int(np.flatnonzero(pos == 1)[0])
    pos[:first] = np.where(pos[:first] > 0, pos[:first], (np.arange(first) - first) % int(meter) + 1)
    return pos, int(meter)


def select(grid: BeatGrid, index) -> BeatGrid:
    """The beats at ``index`` (indices or a boolean mask) with every per-beat column; the bars keep their
    numbers (a frame range keeps bar 12 as bar 12)."""
    def pick(v):
        return None if v is None else np.asarray(v)[index]

    bars = grid.bars() if grid.meter is not None else None
    return dataclasses.replace(grid, times=np.asarray(grid.times, dtype=float)[index], audio_s=pick(grid.audio_s),
                               strength=pick(grid.strength), beat_in_bar=pick(grid.beat_in_bar), bar=pick(bars))


def sorted_unique(grid: BeatGrid) -> BeatGrid:
    """The beats in time order, a time that markers or a file repeat kept once."""
    times = np.asarray(grid.times, dtype=float)
    order = np.argsort(times, kind="stable")
    if np.any(np.diff(times[order]) <= 0):
        _, first = np.unique(times[order], return_index=True)
        order = order[first]
    if np.array_equal(order, np.arange(times.size)):
        return grid
    return select(grid, order)


def _check_tempo(grid: BeatGrid, factor: float, what: str) -> float | None:
    tempo = tempo_of(grid)
    lo, hi = TEMPO_LIMITS_BPM
    if tempo is not None and not lo <= tempo * factor <= hi:
        raise InvalidInputError(f"cannot {what} the tempo: {tempo:.1f} BPM would become {tempo * factor:.1f} BPM, "
                                f"outside {lo:g}-{hi:g} BPM (nothing was changed)")
    return None if grid.tempo_bpm is None else float(grid.tempo_bpm) * factor


def halve(grid: BeatGrid, *, keep_odd: bool = False) -> BeatGrid:
    """Every other beat (the even ones 0, 2, ... or the odd ones): half the tempo; the counts become unknown.

    Raises
    ------
    InvalidInputError
        The halved tempo would fall below :data:`.params.TEMPO_LIMITS_BPM` (the slowest tempo any setting
        allows); nothing is changed.
    """
    tempo = _check_tempo(grid, 0.5, "halve")
    halved = select(grid, np.arange(int(keep_odd), grid.size, 2))
    return dataclasses.replace(halved, tempo_bpm=tempo, adjusted=_note(grid, "halved" + (" (odd beats)" * keep_odd)),
                               **_unknown_counts())


def double(grid: BeatGrid) -> BeatGrid:
    """A beat half-way between each pair (the music's times too; strength unknown there): twice the tempo;
    the counts become unknown.

    Raises
    ------
    InvalidInputError
        The doubled tempo would exceed :data:`.params.TEMPO_LIMITS_BPM`; nothing is changed.
    """
    tempo = _check_tempo(grid, 2.0, "double")
    if grid.size < 2:
        return dataclasses.replace(grid, tempo_bpm=tempo, adjusted=_note(grid, "doubled"), **_unknown_counts())

    def interleave(v, mid):
        out = np.empty(2 * v.size - 1)
        out[0::2], out[1::2] = v, mid
        return out

    def midpoints(v):
        return None if v is None else interleave(np.asarray(v, float), 0.5 * (np.asarray(v, float)[:-1]
                                                                               + np.asarray(v, float)[1:]))

    strength = None if grid.strength is None else interleave(np.asarray(grid.strength, float),
                                                             np.full(grid.size - 1, np.nan))
    return dataclasses.replace(grid, times=midpoints(grid.times), audio_s=midpoints(grid.audio_s), strength=strength,
                               tempo_bpm=tempo, adjusted=_note(grid, "doubled"), **_unknown_counts())


def shift(grid: BeatGrid, *, seconds: float) -> BeatGrid:
    """Every beat ``seconds`` later (earlier when negative); the counts stay."""
    if not math.isfinite(seconds):
        raise InvalidInputError(f"beat shift must be a finite number of seconds, got {seconds!r}")
    if seconds == 0:
        return grid
    audio = None if grid.audio_s is None else np.asarray(grid.audio_s, float) + seconds
    return dataclasses.replace(grid, times=np.asarray(grid.times, float) + seconds * grid.rate,  # s * units/s
                               audio_s=audio, adjusted=_note(grid, f"shifted {seconds * 1000.0:+g} ms"))


def regrid(grid: BeatGrid, times, *, tempo_bpm: float | None, onset=None, onset_fps: float = 0.0,
           meter: int | None = None) -> BeatGrid:
    """The grid moved onto new ``times`` (same clock; e.g. the grid the dancer follows): the music's times
    interpolated there, and with the music's onsets D(t) the strength read there and the counts found again
    (:func:`.meter.estimate_meter`, ``meter`` forced when given); without them, renumbered from the old first
    downbeat when ``meter`` is forced, else unknown.

    Parameters
    ----------
    grid : BeatGrid
    times : array-like [shape=(m,)], increasing, on ``grid``'s clock
    tempo_bpm : float or None, the new grid's tempo
    onset : np.ndarray [shape=(n_frames,)], optional, the tracker's D(t) on the music's clock
    onset_fps : float, frames per second of ``onset``
    meter : int, optional, the user's forced meter
    """
    new = np.asarray(times, dtype=float).reshape(-1)
    old = np.asarray(grid.times, dtype=float)
    audio_s = None if grid.audio_s is None else np.interp(new, old, np.asarray(grid.audio_s, float))
    strength, counts, found, conf = None, None, None, 0.0
    if onset is not None and audio_s is not None and onset_fps > 0 and np.size(onset):
        d = np.asarray(onset, dtype=float)
        idx = np.clip(np.rint(audio_s * onset_fps - 0.5).astype(int), 0, d.size - 1)
        strength = np.clip(d[idx] / max(float(d.max()), 1e-12), 0.0, 1.0)
        m = estimate_meter(idx, onset=d, meter=meter)
        counts, found, conf = m.beat_in_bar, m.meter, m.confidence
    elif meter is not None:
        downs = old[grid.counts() == 1]
        found = int(meter)
        counts = renumber_from_downbeat(new, meter=found, downbeat_s=float(downs[0] if downs.size else new[0]))
        conf = 1.0
    return dataclasses.replace(grid, times=new, audio_s=audio_s, strength=strength, tempo_bpm=tempo_bpm,
                               beat_in_bar=None if found is None else counts, meter=found,
                               meter_confidence=float(conf), bar=None)


__all__ = ["BeatGrid", "DEFAULT_METER", "MARK_DOWNBEAT_HINT", "tempo_of", "with_downbeat", "counted_from_first",
           "file_counts", "select", "sorted_unique", "halve", "double", "shift", "regrid", "without_downbeat_hint"]
