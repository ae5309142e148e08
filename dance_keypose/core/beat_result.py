"""The result of beat tracking: :class:`BeatResult` (beats, tempo, onsets, meter and counts)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def frozen_array(a, dtype=np.float64) -> np.ndarray:
    """``a`` as a read-only array of ``dtype`` (a copy)."""
    arr = np.array(a, dtype=dtype)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class BeatResult:
    """Beats of one piece of music.

    Attributes
    ----------
    beat_times_s : np.ndarray [shape=(n_beats,)]
        Beat times, seconds from the first sample, increasing.
    interval_s, tempo_bpm : float or None
        Average beat interval (eq. 4) and ``60 / interval_s``; None when no beat was found.
    start_s : float or None
        Beat start of eq. (5): the beat the §2.4 forward tracking started from, so
        ``start_s == beat_times_s[n_before_start]`` (``beat_times_s[0]`` unless backward
        tracking added earlier beats).
    strength : np.ndarray [shape=(n_beats,)]
        D(t) at each beat's frame divided by the piece's maximum of D, 0..1 (a confidence).
    onset : np.ndarray [shape=(n_frames,)]
        D(t) summed over the bands (eq. 3) as the method computed it (``"robust"``: from the
        log-compressed power); frame t is at ``t / onset_fps`` seconds (a beat at frame t is
        reported at ``(t + 0.5) / onset_fps``, see :data:`ONSET_OFFSET_FRAMES`).
    onset_fps : float
        Frames per second of ``onset`` (0 when there is none).
    band_onsets : np.ndarray [shape=(n_bands, n_frames)]
        D(t) of each band, for figures like the paper's Fig. 8.
    bands_hz : tuple of (float, float)
        The bands as used (Hz).
    warnings : tuple of str
        What the user should know (degenerate input, tempo at the range's edge, ...).
    method : str
        ``"paper"`` or ``"robust"``.
    n_before_start : int
        How many of the beats were added by tracking backwards from ``start_s`` (they come first).
    beat_in_bar : np.ndarray [shape=(n_beats,), dtype=int]
        Count of each beat in its bar: 1 on a downbeat, 2 .. ``meter`` after it; all 0 when the
        meter is unknown (:mod:`dance_keypose.core.meter`).
    meter : int or None
        Beats per bar (2, 3, 4; 6/8 felt in 2), None when unsure.
    meter_confidence : float
        0..1 (1 for a meter and downbeat the user gave).
    alternatives : tuple of :class:`.grid_choice.GridCandidate`
        The runner-up grids of the grid decision (``robust``), best first: each with its beats, tempo,
        meter, phase, score (log-evidence) and a one-line why; empty for ``paper``.
    grid_why : str
        One line: why the grid was chosen over the next alternative ("" for ``paper``).
    candidates : tuple of :class:`.grid_choice.GridCandidate`
        Every candidate grid the music's decision weighed, the chosen one first (empty for ``paper``):
        the grid decision with the dancer (:mod:`.grid_decision`) chooses among them again.
    """

    beat_times_s: np.ndarray
    interval_s: float | None
    tempo_bpm: float | None
    start_s: float | None
    strength: np.ndarray
    onset: np.ndarray
    onset_fps: float
    band_onsets: np.ndarray
    bands_hz: tuple[tuple[float, float], ...]
    warnings: tuple[str, ...] = ()
    method: str = "robust"
    n_before_start: int = 0
    beat_in_bar: np.ndarray | None = None
    meter: int | None = None
    meter_confidence: float = 0.0
    alternatives: tuple = ()
    grid_why: str = ""
    candidates: tuple = ()

    def __post_init__(self):
        for name in ("beat_times_s", "strength", "onset", "band_onsets"):
            object.__setattr__(self, name, frozen_array(getattr(self, name),
                                                   np.float32 if "onset" in name else np.float64))
        counts = np.zeros(self.beat_times_s.size, int) if self.beat_in_bar is None else self.beat_in_bar
        object.__setattr__(self, "beat_in_bar", frozen_array(counts, np.int64))
        if self.beat_in_bar.shape != self.beat_times_s.shape:
            raise ValueError(f"beat_in_bar has shape {self.beat_in_bar.shape}, the beats {self.beat_times_s.shape}")
        object.__setattr__(self, "warnings", tuple(self.warnings))
        object.__setattr__(self, "alternatives", tuple(self.alternatives))
        object.__setattr__(self, "candidates", tuple(self.candidates))

    @property
    def bar(self) -> np.ndarray:
        """Bar of each beat (int, 1 for the first downbeat's bar, 0 before it or when the meter is unknown)."""
        from .meter import bar_numbers

        return bar_numbers(self.beat_in_bar)

    @property
    def n_beats(self) -> int:
        return int(self.beat_times_s.size)

    @classmethod
    def empty(cls, *, warnings=(), onset=None, onset_fps: float = 0.0, band_onsets=None,
              bands_hz=(), method: str = "robust") -> BeatResult:
        """A result with no beat (degenerate input); ``warnings`` says why."""
        onset = np.zeros(0, np.float32) if onset is None else onset
        if band_onsets is None:
            band_onsets = np.zeros((0, np.size(onset)), np.float32)
        return cls(beat_times_s=np.zeros(0), interval_s=None, tempo_bpm=None, start_s=None, strength=np.zeros(0),
                   onset=onset, onset_fps=float(onset_fps), band_onsets=band_onsets, bands_hz=tuple(bands_hz),
                   warnings=tuple(warnings), method=method)
