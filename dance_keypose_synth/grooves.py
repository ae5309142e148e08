"""Seeded synthetic music for the grid decision (issue 19), each piece with its known answer: tempo,
meter and which beat is the downbeat.

Pieces (:data:`GROOVES`, rendered by :func:`render_groove_track`)
-----------------------------------------------------------------
``"pop groove 100"``
    A steady pop groove: kick on 1 and 3, a snare (louder than the kick over the whole spectrum) on 2
    and 4, closed hi-hats on every eighth note, a bass note on 1 and 3, a keyboard chord on every
    downbeat, changing every bar. 100 BPM in 4; the excerpt starts on beat 2 of a bar (a pick-up).
``"half-time 70"``
    A half-time feel: hi-hats on every eighth note, evenly (the pulse at 140 BPM is the busiest), the
    kick on 1, the snare on 3 only, a chord on every downbeat changing every bar. 70 BPM in 4, from
    beat 1 (a tracker drawn to 140 by the hats and the tempo prior must come back down).
``"soft piano 84 in 4"``
    Classical-like, no drums: soft piano notes (a 25 ms rise) on every beat and some eighths, of equal
    loudness; a bass note and a new chord on each downbeat, chords changing every bar. 84 BPM in 4,
    from beat 3; 15 s (four bars and a bit), like the GTZAN excerpts.
``"soft piano waltz 96"`` and ``"soft piano waltz 138"``
    The same instrument in 3: bass on 1, the chord on 2 and 3, a new chord every bar, from beat 1.

Every piece is the same, bit for bit, for the same seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .grid import beat_grid
from .music import PEAK, add_event, bass_sound, decay_env, hat_sound, kick_sound

#: Roots (Hz) of the chord progression (I - vi - IV - V in A: A3, F#3, D3, E3), one chord a bar.
PROGRESSION_HZ = (220.0, 185.0, 146.8, 164.8)
#: Chord tones above the root (semitones): a major triad (the minor vi keeps it: a colour, not a cue).
TRIAD = (0, 4, 7)
#: Melody pitch reference (Hz), A3: the melody moves on the A major scale above it.
MELODY_HZ = 220.0


@dataclass(frozen=True)
class Groove:
    """A piece's known answer and how to render it."""

    style: str
    tempo_bpm: float
    meter: int
    first_beat_in_bar: int
    n_beats: int
    rubato: float = 0.0


GROOVES = {
    "pop groove 100": Groove("pop", 100.0, 4, 2, 64),
    "half-time 70": Groove("half_time", 70.0, 4, 1, 48),
    "soft piano 84 in 4": Groove("piano", 84.0, 4, 3, 21, rubato=0.015),
    "soft piano waltz 96": Groove("piano_waltz", 96.0, 3, 1, 48, rubato=0.01),
    "soft piano waltz 138": Groove("piano_waltz", 138.0, 3, 1, 60, rubato=0.01),
}


def snare_sound(sr: float, rng: np.random.Generator) -> np.ndarray:
    """A snare: a short tone at 190 Hz under a longer burst of noise (bright: loud over the whole spectrum)."""
    n = int(0.18 * sr)
    t = np.arange(n) / sr
    body = np.sin(2 * np.pi * 190.0 * t) * decay_env(n, sr, 0.03)
    noise = rng.standard_normal(n) * decay_env(n, sr, 0.05)
    return 0.5 * body + noise / np.max(np.abs(noise))


def piano_sound(sr: float, freq_hz: float, rise_s: float = 0.025, tau_s: float = 0.5) -> np.ndarray:
    """A soft piano-like note: a few harmonics, a ``rise_s`` attack (no click), a slow decay."""
    n = int(1.0 * sr)
    t = np.arange(n) / sr
    env = np.minimum(t / rise_s, 1.0) * np.exp(-t / tau_s)
    return sum(np.sin(2 * np.pi * h * freq_hz * t) / h ** 1.5 for h in range(1, 5) if h * freq_hz < 0.45 * sr) * env


def _chord(sr: float, root_hz: float, soft: bool) -> np.ndarray:
    notes = [piano_sound(sr, 2.0 * root_hz * 2 ** (s / 12.0)) for s in TRIAD]
    return sum(notes) / len(notes) if soft else sum(notes)


def _pop(y, beats, counts, sr, rng, half_time: bool) -> None:
    kick, hats = kick_sound(sr), [hat_sound(sr, rng) for _ in range(8)]
    snare = snare_sound(sr, rng)
    bars = np.cumsum(counts == 1)
    for k, (b, c) in enumerate(zip(beats, counts)):
        root = PROGRESSION_HZ[int(bars[k]) % len(PROGRESSION_HZ)]
        if c == 1 or (c == 3 and not half_time):
            add_event(y, kick, b, sr, 0.8)
            add_event(y, bass_sound(sr, root / 4.0), b, sr, 0.5)
        if (c in (2, 4) and not half_time) or (c == 3 and half_time):
            add_event(y, snare, b, sr, 0.9)
        if c == 1:
            add_event(y, _chord(sr, root, soft=False), b, sr, 0.25)
        add_event(y, hats[int(rng.integers(8))], b, sr, 0.25)
        if k + 1 < beats.size:  # the "and": as loud as the beat's hat in half time
            add_event(y, hats[int(rng.integers(8))], 0.5 * (b + beats[k + 1]), sr, 0.25 if half_time else 0.2)


def _piano(y, beats, counts, sr, rng, meter: int) -> None:
    bars = np.cumsum(counts == 1)
    scale = (0, 2, 4, 5, 7, 9, 11, 12)
    for k, (b, c) in enumerate(zip(beats, counts)):
        root = PROGRESSION_HZ[int(bars[k]) % len(PROGRESSION_HZ)]
        if c == 1:
            add_event(y, piano_sound(sr, root / 2.0, tau_s=1.0), b, sr, 0.6)  # the bass note
        if meter == 3 and c == 1:
            continue  # oom-pah-pah: the chord on 2 and 3
        chord = _chord(sr, root, soft=True)
        if meter == 3:
            add_event(y, chord, b, sr, 0.35)
            continue
        melody = piano_sound(sr, 2.0 * MELODY_HZ * 2 ** (scale[int(rng.integers(len(scale)))] / 12.0))
        add_event(y, chord if c == 1 else melody, b, sr, 0.35)
        if k + 1 < beats.size and rng.random() < 0.5:  # an eighth note now and then, as loud
            step = piano_sound(sr, 2.0 * MELODY_HZ * 2 ** (scale[int(rng.integers(len(scale)))] / 12.0))
            add_event(y, step, 0.5 * (b + beats[k + 1]), sr, 0.35)


def render_groove_track(name: str, *, sr: float = 32000, seed: int = 0):
    """A piece of :data:`GROOVES` with its answer: ``(samples, sr, beat_times_s, beat_in_bar, meter)``.

    The grid starts at 0.5 s; ``beat_in_bar`` counts 1 .. meter from the piece's ``first_beat_in_bar``;
    the music runs 1.5 s past the last beat.
    """
    g = GROOVES[name]
    beats = beat_grid(tempo_bpm=g.tempo_bpm, n_beats=g.n_beats, rubato=g.rubato, seed=seed)
    counts = (np.arange(g.n_beats) + g.first_beat_in_bar - 1) % g.meter + 1
    rng = np.random.default_rng(seed)
    y = np.zeros(int(round((beats[-1] + 1.5) * sr)))
    if g.style in ("pop", "half_time"):
        _pop(y, beats, counts, sr, rng, half_time=g.style == "half_time")
    else:
        _piano(y, beats, counts, sr, rng, meter=g.meter)
    y *= PEAK / np.max(np.abs(y))
    return y.astype(np.float32), sr, beats, counts, g.meter
