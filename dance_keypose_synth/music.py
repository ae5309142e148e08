"""Seeded synthetic music on a known beat grid (the answers of the beat tests).

Styles
------
``"folk"``
    Japanese-folk-like: a taiko-style low drum on every beat (accented on the
    downbeat of each bar), plucked shamisen-like notes on a pentatonic scale on
    the beats and on some off-beats, quieter. Rubato comes from the grid itself
    (:func:`dance_keypose_synth.grid.beat_grid` with ``rubato``/``drift``).
``"kick_hat"``
    A kick drum on the beat and a louder hi-hat on the off-beat: a tracker that
    follows the loudest onsets locks to the off-beat.
``"click"``
    Short clicks on the beats.
``"waltz"``
    3/4 "oom-pah-pah": a bass note with a soft kick on beat 1 of each bar, a higher, quieter
    chord on beats 2 and 3 (the downbeat is in the low band).
``"double_time"``
    The strongest pulse at twice the beat: loud hi-hat clicks on every beat and every off-beat,
    a quiet kick on the beats only (the dance is at the kick's tempo).
``"offbeat"``
    A misleading track: loud chord stabs on the off-beats, quiet ticks on the beats (a tracker of
    the loudest onsets lands half a beat off).

The same arguments and seed give the same samples, bit for bit.
"""

from __future__ import annotations

import numpy as np

from dance_keypose.core.errors import InvalidInputError

STYLES = ("folk", "kick_hat", "click", "waltz", "double_time", "offbeat")
#: Peak amplitude of every rendering.
PEAK = 0.5
#: Beats per bar for the downbeat accent.
BEATS_PER_BAR = 4
#: Beats per bar of the ``"waltz"`` style.
WALTZ_BEATS_PER_BAR = 3
#: Miyako-bushi pentatonic scale (semitones above E3) for the shamisen-like notes.
_MIYAKO = np.array([0, 1, 5, 7, 8, 12, 13, 17, 19])
_E3_HZ = 164.81


def decay_env(n: int, sr: float, tau_s: float) -> np.ndarray:
    return np.exp(-np.arange(n) / (tau_s * sr))


def click_sound(sr: float) -> np.ndarray:
    n = int(0.01 * sr)
    t = np.arange(n) / sr
    return np.sin(2 * np.pi * 2000.0 * t) * decay_env(n, sr, 0.0015)


def kick_sound(sr: float) -> np.ndarray:
    n = int(0.25 * sr)
    t = np.arange(n) / sr
    f = 50.0 + 100.0 * np.exp(-t / 0.03)  # pitch drop 150 -> 50 Hz
    phase = 2 * np.pi * np.cumsum(f) / sr
    return np.sin(phase) * decay_env(n, sr, 0.08)


def hat_sound(sr: float, rng: np.random.Generator) -> np.ndarray:
    n = int(0.06 * sr)
    noise = rng.standard_normal(n)
    hp = np.diff(np.diff(noise, prepend=0.0), prepend=0.0)  # crude high-pass: second difference
    return hp / np.max(np.abs(hp)) * decay_env(n, sr, 0.012)


def _taiko(sr: float, rng: np.random.Generator) -> np.ndarray:
    n = int(0.5 * sr)
    t = np.arange(n) / sr
    f = 70.0 + 50.0 * np.exp(-t / 0.05)
    body = np.sin(2 * np.pi * np.cumsum(f) / sr) * decay_env(n, sr, 0.15)
    body += 0.4 * np.sin(2 * np.pi * 2.3 * np.cumsum(f) / sr) * decay_env(n, sr, 0.06)
    skin = rng.standard_normal(n) * decay_env(n, sr, 0.008) * 0.5  # the stick's slap
    return body + skin


def pluck_sound(sr: float, freq_hz: float, rng: np.random.Generator) -> np.ndarray:
    """Shamisen-like pluck: bright harmonics with a fast decay and a buzzing attack (sawari)."""
    n = int(0.4 * sr)
    t = np.arange(n) / sr
    out = np.zeros(n)
    for h in range(1, 9):
        if h * freq_hz >= 0.45 * sr:
            break
        out += np.sin(2 * np.pi * h * freq_hz * t + rng.uniform(0, 2 * np.pi)) / h * decay_env(n, sr, 0.25 / h)
    buzz = rng.standard_normal(n) * decay_env(n, sr, 0.004) * 0.3
    return out + buzz


def add_event(y: np.ndarray, event: np.ndarray, time_s: float, sr: float, gain: float) -> None:
    i = int(round(time_s * sr))
    if i >= y.size or i + event.size <= 0:
        return
    j0 = max(0, -i)
    j1 = min(event.size, y.size - i)
    y[i + j0:i + j1] += gain * event[j0:j1]


def _offbeats(beats: np.ndarray) -> np.ndarray:
    """Midpoints between beats, plus one half-interval after the last beat."""
    if beats.size == 0:
        return beats
    if beats.size == 1:
        return beats[:0]
    mids = 0.5 * (beats[1:] + beats[:-1])
    return np.append(mids, beats[-1] + 0.5 * (beats[-1] - beats[-2]))


def render_music(beat_times_s, *, sr, duration_s, style: str = "folk", seed: int = 0) -> np.ndarray:
    """Render music whose beats are ``beat_times_s``.

    Parameters
    ----------
    beat_times_s : array_like [shape=(n_beats,)]
        Beat times (s), e.g. from :func:`~dance_keypose_synth.grid.beat_grid`.
    sr : float > 0
        Sample rate (Hz).
    duration_s : float > 0
        Length of the rendering (s); events past it are cut.
    style : {"folk", "kick_hat", "click", "waltz", "double_time", "offbeat"}
    seed : int
        Seed of every random choice (notes, noise).

    Returns
    -------
    np.ndarray [shape=(round(duration_s * sr),), dtype=float32]
        Mono samples, peak amplitude :data:`PEAK` (silence stays zeros).
    """
    if style not in STYLES:
        raise InvalidInputError(f"style must be one of {STYLES}, got {style!r}")
    if not (np.isfinite(sr) and sr > 0):
        raise InvalidInputError(f"sr must be > 0 Hz, got {sr!r}")
    if not (np.isfinite(duration_s) and duration_s > 0):
        raise InvalidInputError(f"duration_s must be > 0 seconds, got {duration_s!r}")
    beats = np.sort(np.asarray(beat_times_s, dtype=float).ravel())
    if not np.all(np.isfinite(beats)):
        raise InvalidInputError("beat_times_s holds NaN/inf")
    rng = np.random.default_rng(seed)
    y = np.zeros(int(round(duration_s * sr)))
    if style == "click":
        click = click_sound(sr)
        for b in beats:
            add_event(y, click, b, sr, 1.0)
    elif style == "kick_hat":
        kick = kick_sound(sr)
        hats = [hat_sound(sr, rng) for _ in range(4)]
        for b in beats:
            add_event(y, kick, b, sr, 0.5)
        for k, o in enumerate(_offbeats(beats)):
            add_event(y, hats[k % 4], o, sr, 1.0)  # louder than the kick
    elif style in ("waltz", "double_time", "offbeat"):
        _render_more(y, beats, sr, style, rng)
    else:
        drums = [_taiko(sr, rng) for _ in range(3)]
        notes = {int(s): pluck_sound(sr, _E3_HZ * 2 ** (s / 12.0), rng) for s in _MIYAKO}
        degree = 4
        off = _offbeats(beats)
        for k, b in enumerate(beats):
            accent = 1.0 if k % BEATS_PER_BAR == 0 else 0.7
            add_event(y, drums[k % 3], b, sr, accent)
            degree = int(np.clip(degree + rng.integers(-2, 3), 0, _MIYAKO.size - 1))
            add_event(y, notes[int(_MIYAKO[degree])], b, sr, 0.35)
            if k < off.size and rng.random() < 0.4:  # an off-beat note now and then, quieter
                degree = int(np.clip(degree + rng.integers(-1, 2), 0, _MIYAKO.size - 1))
                add_event(y, notes[int(_MIYAKO[degree])], off[k], sr, 0.2)
    peak = np.max(np.abs(y))
    if peak > 0:
        y *= PEAK / peak
    return y.astype(np.float32)


def chord_sound(sr: float, root_hz: float, rng: np.random.Generator, tau_s: float = 0.15) -> np.ndarray:
    """A short major triad of plucks on ``root_hz`` (mid band)."""
    return sum(pluck_sound(sr, root_hz * r, rng)[:int(0.3 * sr)] * decay_env(int(0.3 * sr), sr, tau_s)
               for r in (1.0, 1.26, 1.5))


def bass_sound(sr: float, freq_hz: float) -> np.ndarray:
    n = int(0.35 * sr)
    t = np.arange(n) / sr
    return (np.sin(2 * np.pi * freq_hz * t) + 0.3 * np.sin(4 * np.pi * freq_hz * t)) * decay_env(n, sr, 0.12)


def _render_more(y: np.ndarray, beats: np.ndarray, sr: float, style: str, rng: np.random.Generator) -> None:
    """The styles added with issue 11 (their own random stream: the older styles are unchanged)."""
    if style == "waltz":
        kick, bass = kick_sound(sr), [bass_sound(sr, f) for f in (55.0, 61.7, 73.4)]
        chords = [chord_sound(sr, f, rng) for f in (220.0, 246.9, 293.7)]
        for k, b in enumerate(beats):
            bar = k // WALTZ_BEATS_PER_BAR
            if k % WALTZ_BEATS_PER_BAR == 0:
                add_event(y, bass[bar % 3], b, sr, 1.0)
                add_event(y, kick, b, sr, 0.4)
            else:
                add_event(y, chords[bar % 3], b, sr, 0.35)
    elif style == "double_time":
        kick, hats = kick_sound(sr), [hat_sound(sr, rng) for _ in range(4)]
        for k, b in enumerate(beats):
            add_event(y, kick, b, sr, 0.15)
            add_event(y, hats[k % 4], b, sr, 1.0)
        for k, o in enumerate(_offbeats(beats)):
            add_event(y, hats[(k + 2) % 4], o, sr, 1.0)
    else:  # offbeat
        chords = [chord_sound(sr, f, rng, tau_s=0.08) for f in (196.0, 220.0)]
        tick = click_sound(sr)
        for b in beats:
            add_event(y, tick, b, sr, 0.15)
        for k, o in enumerate(_offbeats(beats)):
            add_event(y, chords[k % 2], o, sr, 1.0)


#: Named beat-tracking test tracks (issue 2): keyword arguments of :func:`render_track`.
TRACKS = {
    "click 72 BPM 32 kHz": dict(tempo_bpm=72, n_beats=40),
    "click 100 BPM 44.1 kHz": dict(tempo_bpm=100, n_beats=50, sr=44100),
    "click 128 BPM 22.05 kHz": dict(tempo_bpm=128, n_beats=60, sr=22050),
    "click 160 BPM 48 kHz": dict(tempo_bpm=160, n_beats=70, sr=48000),
    "drift +3 %": dict(tempo_bpm=110, n_beats=80, style="folk", drift=0.03),
    "drift -3 %": dict(tempo_bpm=110, n_beats=80, style="click", drift=-0.03),
    "kick on the beat, louder hat off the beat": dict(tempo_bpm=120, n_beats=60, style="kick_hat", sr=44100),
    "pause of 4 beats": dict(tempo_bpm=100, n_beats=60, style="folk", pause=(25, 29)),
    "folk-like 96 BPM rubato": dict(tempo_bpm=96, n_beats=60, style="folk", rubato=0.02),
    "folk-like 85 BPM rubato": dict(tempo_bpm=85, n_beats=50, style="folk", rubato=0.03, seed=3),
}


def render_track(*, tempo_bpm: float, n_beats: int, sr: float = 32000, style: str = "click",
                 drift: float = 0.0, rubato: float = 0.0, pause: tuple[int, int] | None = None,
                 seed: int = 0) -> tuple[np.ndarray, float, np.ndarray]:
    """A test track with its true beats: ``(samples (n,) float32, sr, beat_times_s)``.

    The grid starts at 0.5 s and the music runs 1 s past the last beat.
    ``pause=(a, b)`` silences the music from just before beat ``a`` to just
    before beat ``b``; the pulse (the true beats) goes on through it.
    """
    from .grid import beat_grid

    beats = beat_grid(tempo_bpm=tempo_bpm, n_beats=n_beats, drift=drift, rubato=rubato, seed=seed)
    y = render_music(beats, sr=sr, duration_s=float(beats[-1] + 1.0), style=style, seed=seed)
    if pause:
        a, b = pause
        y[int((beats[a] - 0.05) * sr):int((beats[b] - 0.05) * sr)] = 0.0
    return y, sr, beats


#: Music whose tempo changes halfway (issue 19's "a tempo change halfway"): name -> (BPM before, BPM after, style).
TEMPO_CHANGES = {"waltz 100 -> 130": (100, 130, "waltz"), "clicks 130 -> 100": (130, 100, "click"),
                 "folk 100 -> 80": (100, 80, "folk"), "kick + hat 90 -> 120": (90, 120, "kick_hat"),
                 "folk 100 -> 130": (100, 130, "folk")}


def render_tempo_change(before_bpm: float, after_bpm: float, *, style: str, sr: float = 44100,
                        seed: int = 3) -> tuple[np.ndarray, float, np.ndarray]:
    """40 beats at ``before_bpm`` from 0.5 s, then 44 at ``after_bpm`` (the change near 24 s at 100 BPM), the
    music running 1 s past the last beat: ``(samples, sr, beat_times_s)``."""
    from .grid import beat_grid

    first = beat_grid(tempo_bpm=before_bpm, n_beats=40)
    beats = np.concatenate([first, first[-1] + 60.0 / after_bpm * np.arange(1, 45)])
    return render_music(beats, sr=sr, duration_s=float(beats[-1] + 1.0), style=style, seed=seed), sr, beats
