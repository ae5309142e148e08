"""Beat grid with slow tempo drift, shared by the synthetic music and dancer."""

from __future__ import annotations

import numpy as np


def beat_grid(*, tempo_bpm: float, n_beats: int, drift: float = 0.0, start_s: float = 0.5,
              rubato: float = 0.0, seed: int = 0) -> np.ndarray:
    """Times of ``n_beats`` beats in seconds.

    Parameters
    ----------
    tempo_bpm : float > 0
        Tempo at the start.
    n_beats : int > 0
    drift : float
        Peak relative tempo change, as live folk music drifts: the tempo factor
        follows half a sine over the piece, ``1 + drift * sin(pi * k / (n_beats - 2))``
        for interval ``k``, so it goes 1 -> 1 + drift (mid-piece) -> 1 (0.03: up to
        3 % faster in the middle and back; -0.03: up to 3 % slower).
    start_s : float >= 0
        Time of the first beat.
    rubato : float >= 0
        Standard deviation of a smooth random jitter of each interval, relative.
    seed : int
    """
    rng = np.random.default_rng(seed)
    interval = 60.0 / tempo_bpm
    phase = np.linspace(0.0, np.pi, max(n_beats - 1, 1))
    rel = 1.0 + drift * np.sin(phase)  # tempo factor per interval
    if rubato > 0:
        jitter = rng.normal(0.0, rubato, phase.size)
        kernel = np.ones(3) / 3.0
        rel = rel + np.convolve(jitter, kernel, mode="same")
    intervals = interval / rel
    return start_s + np.concatenate([[0.0], np.cumsum(intervals)])[:n_beats]
