"""Onset components of the music (paper §2.2): spectrum, d(t, f) (eqs. 1-2), D(t) (eq. 3).

Everything runs at one internal rate (:data:`INTERNAL_SR`, the paper's 32 kHz):
the input is resampled first (polyphase), so the spectrum has the same bins,
the same window and the same hop whatever the file's rate. An odd rate
(44,101 Hz) goes through the closest small-factor fraction instead of a slow
whole-signal FFT; its effective rate is off by a few ppm and the frame rate
uses it exactly, so times stay exact (:func:`resample_factors`). The spectrogram is computed
in blocks of frames and reduced to per-band D(t) at once, so a long piece never
holds its whole spectrogram in memory.

Conventions: frame ``t`` is centred on internal sample ``t * hop`` (the signal
is padded by half a window at both ends), so its time is ``t / fps`` seconds.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import scipy.fft
import scipy.signal

from .block_threads import in_threads
from .errors import InvalidInputError
from .harmony import CHROMA_STEP, fold_chroma

#: Internal sample rate (Hz): the paper recorded at 32 kHz (§4).
INTERNAL_SR = 32000
#: Standard deviation of the Gaussian window as a fraction of its length (±3 sigma inside the window).
GAUSS_STD_FRACTION = 1.0 / 6.0
#: Frames per block of the streamed spectrogram: about 0.5 MB of float32 per array at 513 bins, so the dozen
#: passes of eqs. (1)-(3) over a block stay in the processor's cache (measured: 2048 frames, 2 MB, about 10 %
#: slower on the whole tracking; the results do not depend on it).
BLOCK_FRAMES = 256
#: Half-length of the anti-aliasing filter of the resampler, in periods of the larger rate factor.
RESAMPLE_HALF_PERIODS = 3
#: Largest up/down factor of the polyphase resampler (filter of 6 * factor + 1 taps); an odd rate
#: whose exact ratio needs more is resampled by the closest fraction with smaller terms.
MAX_RESAMPLE_FACTOR = 1000
#: Input rates within this relative distance of :data:`INTERNAL_SR` are analysed as they are; the
#: STFT keeps its sample counts, so the window and hop differ from their seconds by less than this.
RATE_TOLERANCE = 1.0e-3


@dataclass(frozen=True)
class OnsetBands:
    """Per-band onset components D(t) (eq. 3) of one piece.

    Attributes
    ----------
    band_onsets : np.ndarray [shape=(n_bands, n_frames), dtype=float32]
        D(t) of each band.
    fps : float
        Frames per second (effective internal rate / hop; 125.0 for the usual rates).
    bands_hz : tuple of (float, float)
        The bands as used, Hz, ``[lo, hi)``.
    n_window, n_hop : int
        Window and hop in internal samples.
    chroma : np.ndarray [shape=(12, ceil(n_frames / CHROMA_STEP)), dtype=float32] or None
        The log-compressed power averaged over groups of :data:`CHROMA_STEP` frames (column j: frames
        ``j * CHROMA_STEP`` onwards) folded onto pitch classes by the ``chroma_weights`` given to
        :func:`onset_bands` (:mod:`.harmony`); None when none were given.
    mel_onset : np.ndarray [shape=(n_frames,), dtype=float32] or None
        D(t) of the whole spectrum computed on the power in mel bands and decibels (:mod:`.mel`) when a
        ``mel`` spectrum was given to :func:`onset_bands`; None otherwise.
    """

    band_onsets: np.ndarray
    fps: float
    bands_hz: tuple[tuple[float, float], ...]
    n_window: int
    n_hop: int
    chroma: np.ndarray | None = None
    mel_onset: np.ndarray | None = None


def is_real(value) -> bool:
    """A real number (Python or numpy int/float), not a bool, not a string."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def resample_factors(sr: float) -> tuple[int, int]:
    """Polyphase factors ``(up, down)`` taking a rate of ``sr`` Hz to (about) :data:`INTERNAL_SR`.

    Rates within :data:`RATE_TOLERANCE` of the internal rate are analysed as they are
    (``(1, 1)``). Otherwise the exact ratio ``INTERNAL_SR / sr`` is used when both of its
    terms are at most :data:`MAX_RESAMPLE_FACTOR` (44.1 kHz: 320/441; 48 kHz: 2/3), else the
    closest fraction with terms that small (44,101 Hz: 119/164; 47,999 Hz: 2/3). The
    effective rate ``sr * up / down`` (:func:`internal_rate`) then differs from
    :data:`INTERNAL_SR` by far less than :data:`RATE_TOLERANCE`, and every time computed
    from it is exact.

    Parameters
    ----------
    sr : float >= 1
        Input rate (Hz).

    Returns
    -------
    up, down : int >= 1
    """
    if abs(sr / INTERNAL_SR - 1.0) <= RATE_TOLERANCE:
        return 1, 1
    ratio = Fraction(INTERNAL_SR) / Fraction(float(sr))  # exact, also for a fractional sr
    if max(ratio.numerator, ratio.denominator) <= MAX_RESAMPLE_FACTOR:
        return ratio.numerator, ratio.denominator
    limit = MAX_RESAMPLE_FACTOR
    while True:
        # bound the larger term: approximate the ratio (< 1) or its inverse (> 1)
        small = ratio if ratio < 1 else 1 / ratio
        approx = small.limit_denominator(limit)
        if approx > 0:
            up, down = (approx.numerator, approx.denominator) if ratio < 1 else (approx.denominator,
                                                                                  approx.numerator)
            if abs(up / (down * float(ratio)) - 1.0) <= 0.1 * RATE_TOLERANCE:
                return up, down
        limit *= 10  # only for extreme rates (a few Hz, or many MHz)


def internal_rate(sr: float) -> float:
    """The rate (Hz) of :func:`to_internal_rate`'s output: ``sr * up / down``, within
    :data:`RATE_TOLERANCE` of :data:`INTERNAL_SR` (exactly 32000.0 for the usual rates)."""
    up, down = resample_factors(sr)
    return float(sr) * up / down


def to_internal_rate(mono: np.ndarray, *, sr: float) -> np.ndarray:
    """Resample a mono signal to :func:`internal_rate` (polyphase, scipy.signal.resample_poly).

    Parameters
    ----------
    mono : np.ndarray [shape=(n,)]
    sr : float >= 1
        Rate of ``mono`` in Hz (any rate: see :func:`resample_factors`).

    Returns
    -------
    np.ndarray [shape=(ceil(n * up / down),), dtype=float32]
        At ``internal_rate(sr)`` Hz; ``mono`` itself (as float32) when no resampling is needed.
        Feeding the result back with ``sr=internal_rate(sr)`` changes nothing.
    """
    x = np.asarray(mono, dtype=np.float32)
    up, down = resample_factors(sr)
    if up == down:
        return x
    m = max(up, down)
    taps = scipy.signal.firwin(2 * RESAMPLE_HALF_PERIODS * m + 1, 1.0 / m, window=("kaiser", 5.0))
    return scipy.signal.resample_poly(x, up, down, window=(taps * up).astype(np.float32)).astype(
        np.float32, copy=False)


def stft_sizes(*, window_s: float, hop_s: float) -> tuple[int, int]:
    """Window and hop in internal samples (1024 and 256 for the paper's 32 ms and 8 ms)."""
    if not (is_real(window_s) and np.isfinite(window_s) and window_s > 0):
        raise InvalidInputError(f"window_s must be > 0 seconds, got {window_s!r}")
    if not (is_real(hop_s) and np.isfinite(hop_s) and hop_s > 0):
        raise InvalidInputError(f"hop_s must be > 0 seconds, got {hop_s!r}")
    n_window = max(int(round(window_s * INTERNAL_SR)), 8)
    n_hop = max(int(round(hop_s * INTERNAL_SR)), 1)
    if n_hop > n_window:
        raise InvalidInputError(f"hop_s={hop_s!r} is longer than window_s={window_s!r}")
    return n_window, n_hop


def gaussian_window(n_window: int) -> np.ndarray:
    """Gaussian window (§4.1) of ``n_window`` samples, std = n/6, scaled to sum 1 (float32)."""
    w = scipy.signal.windows.gaussian(n_window, std=n_window * GAUSS_STD_FRACTION, sym=False)
    return (w / w.sum()).astype(np.float32)


def bin_frequencies(n_window: int) -> np.ndarray:
    """Centre frequency (Hz) of each rfft bin of an ``n_window``-sample frame at :data:`INTERNAL_SR`.

    For an odd input rate the effective rate differs by less than :data:`RATE_TOLERANCE`
    (a few ppm in practice), far below one bin: bands map to bins on this nominal grid.
    """
    return np.fft.rfftfreq(n_window, d=1.0 / INTERNAL_SR)


def band_bins(bands_hz, freqs_hz: np.ndarray) -> tuple[tuple[tuple[float, float], ...], list[slice]]:
    """Validate bands and map each ``(lo, hi)`` Hz to the bins with ``lo <= f < hi``.

    An empty ``bands_hz`` is one band over the whole spectrum (eq. 3 default).
    The top band edge includes the Nyquist bin when ``hi`` reaches it.

    Raises
    ------
    InvalidInputError
        A band that is not two finite numbers, is inverted or empty, or holds no bin.
    """
    nyquist = float(freqs_hz[-1])
    if bands_hz is None or len(bands_hz) == 0:
        return ((0.0, nyquist),), [slice(0, freqs_hz.size)]
    used, slices = [], []
    for band in bands_hz:
        try:
            lo, hi = (float(v) for v in band)
        except (TypeError, ValueError):
            raise InvalidInputError(f"a band must be (lo_hz, hi_hz), got {band!r}") from None
        if not (np.isfinite(lo) and np.isfinite(hi)) or lo < 0:
            raise InvalidInputError(f"band {band!r}: edges must be finite and >= 0 Hz")
        if hi <= lo:
            raise InvalidInputError(f"band {band!r} is empty or inverted (need lo < hi, Hz)")
        if lo >= nyquist:
            raise InvalidInputError(f"band {band!r} starts at or above {nyquist:g} Hz, the analysis Nyquist")
        i0 = int(np.searchsorted(freqs_hz, lo, side="left"))
        i1 = freqs_hz.size if hi >= nyquist else int(np.searchsorted(freqs_hz, hi, side="left"))
        if i1 <= i0:
            raise InvalidInputError(f"band {band!r} holds no spectral bin (bins are "
                                    f"{freqs_hz[1]:g} Hz apart): widen it")
        used.append((lo, min(hi, nyquist)))
        slices.append(slice(i0, i1))
    return tuple(used), slices


def _frames(x: np.ndarray, n_window: int, n_hop: int, scale: float = 1.0) -> np.ndarray:
    """Strided view (n_frames, n_window) of ``scale * x`` padded by half a window at both ends."""
    half = n_window // 2
    xp = np.zeros(x.size + n_window, np.float32)
    np.multiply(x, np.float32(scale), out=xp[half:half + x.size])
    return np.lib.stride_tricks.sliding_window_view(xp, n_window)[::n_hop]


def _power_block(frames: np.ndarray, window: np.ndarray) -> np.ndarray:
    """p(t, f) of a block of frames: |rfft(frame * window)|^2, float32 (n, n_bins)."""
    spec = scipy.fft.rfft(frames * window, axis=1)
    p = spec.real * spec.real
    p += spec.imag * spec.imag
    return p


def power_spectrogram(samples: np.ndarray, *, sr: float, window_s: float, hop_s: float):
    """Gaussian-window power spectrogram p(t, f) at the internal rate (for figures).

    Parameters
    ----------
    samples : np.ndarray [shape=(n,)]
        Mono samples.
    sr : float > 0
        Sample rate of ``samples`` (Hz).
    window_s, hop_s : float > 0
        Window length and hop (seconds).

    Returns
    -------
    p : np.ndarray [shape=(n_frames, n_bins), dtype=float32]
    freqs_hz : np.ndarray [shape=(n_bins,)]
    fps : float
        Frames per second.
    """
    n_window, n_hop = stft_sizes(window_s=window_s, hop_s=hop_s)
    x = to_internal_rate(np.asarray(samples, np.float32), sr=sr)
    frames = _frames(x, n_window, n_hop)
    window = gaussian_window(n_window)
    p = np.concatenate([_power_block(frames[i:i + BLOCK_FRAMES], window)
                        for i in range(0, frames.shape[0], BLOCK_FRAMES)])
    return p, bin_frequencies(n_window), internal_rate(sr) / n_hop


def onset_components(p: np.ndarray) -> np.ndarray:
    """d(t, f), the rise of spectral power over PrevPow (eqs. 1-2).

    ``PrevPow = max(p(t-1, f), p(t-1, f-1), p(t-1, f+1))`` (eq. 2; at the spectrum's
    edges only the neighbours that exist) and
    ``d = max(p(t, f), p(t+1, f)) - PrevPow`` where ``min(p(t, f), p(t+1, f)) >= PrevPow``,
    else 0 (eq. 1): the rise must hold over both t and t+1. The first and the
    last frame have no t-1 / t+1 and get d = 0.

    Parameters
    ----------
    p : np.ndarray [shape=(n_frames, n_bins)]
        Spectral power (any monotone compression of it works the same way).

    Returns
    -------
    d : np.ndarray [shape=(n_frames, n_bins)], same dtype as ``p``
    """
    p = np.asarray(p)
    d = np.zeros_like(p)
    if p.shape[0] >= 3:
        d[1:-1] = _rise(p)
    return d


def _rise(p: np.ndarray) -> np.ndarray:
    """Eqs. (1)-(2) for the frames 1 .. n-2 of ``p`` (n-2 rows)."""
    prev = p[:-2]
    prev_pow = prev.copy()  # eq. (2): max over f-1, f, f+1 at t-1
    if p.shape[1] > 1:
        np.maximum(prev_pow[:, 1:], prev[:, :-1], out=prev_pow[:, 1:])
        np.maximum(prev_pow[:, :-1], prev[:, 1:], out=prev_pow[:, :-1])
    cur, nxt = p[1:-1], p[2:]
    d = np.maximum(cur, nxt)
    d -= prev_pow  # eq. (1), first case
    d *= np.minimum(cur, nxt) >= prev_pow  # eq. (1): 0 unless the rise holds at t and t+1
    return d


def onset_bands(samples: np.ndarray, *, sr: float, window_s: float, hop_s: float, bands_hz=(),
                compression: float | None = None, progress=None, peak: float | None = None,
                chroma_weights=None, mel=None) -> OnsetBands:
    """Per-band onset components D(t) (eq. 3) of a mono signal, streamed in blocks.

    Parameters
    ----------
    samples : np.ndarray [shape=(n,)]
        Mono samples, finite.
    sr : float > 0
        Sample rate (Hz); the signal is resampled to :func:`internal_rate` (32 kHz for the usual
        rates; within :data:`RATE_TOLERANCE` of it for odd ones, and ``fps`` follows exactly).
    window_s, hop_s : float > 0
        Gaussian window length and hop (seconds); the paper's are 1024 and 256 samples at 32 kHz.
    bands_hz : sequence of (lo, hi)
        Bands in Hz summed by eq. (3); empty = the whole spectrum.
    compression : float > 0 or None
        ``None`` uses p(t, f) as printed; a number ``c`` uses ``log(1 + c * p)`` with ``p``
        of the peak-normalised signal (robust variant: quiet notes count too).
    progress : callable(float) or None
        Called with the fraction done (0..1) after each block.
    peak : float >= 0 or None
        With ``compression``: the peak |sample| (at the internal rate) to normalise by; None = this
        signal's own (a block of a longer piece passes the whole piece's, :mod:`.onset_blocks`).
    chroma_weights : np.ndarray [shape=(n_bins, k)] or None
        Also fold each frame's ``log(1 + c * p)`` (``c = compression``, 1 without) onto k classes
        with this matrix (:func:`.harmony.chroma_weights`), block by block: :attr:`OnsetBands.chroma`.
    mel : :class:`.mel.MelDb` or None
        Also compute eqs. (1)-(3) of the whole spectrum on the power (of the peak-normalised signal) in mel
        bands and decibels, block by block: :attr:`OnsetBands.mel_onset`.

    Returns
    -------
    OnsetBands
    """
    n_window, n_hop = stft_sizes(window_s=window_s, hop_s=hop_s)
    freqs = bin_frequencies(n_window)
    bands_used, slices = band_bins(bands_hz, freqs)
    x = to_internal_rate(np.asarray(samples, np.float32), sr=sr)
    scale = 1.0
    if compression is not None:
        if peak is None:
            peak = max(float(x.max(initial=0.0)), -float(x.min(initial=0.0)))
        scale = 1.0 / peak if peak > 0 else 1.0
    frames = _frames(x, n_window, n_hop, scale)
    del x
    n_frames = frames.shape[0]
    window = gaussian_window(n_window)
    out = np.zeros((len(slices), n_frames), np.float32)
    lo_bin = min(s.start for s in slices)
    hi_bin = max(s.stop for s in slices)
    chroma, c_rows = None, None
    if chroma_weights is not None:
        cw = np.asarray(chroma_weights, np.float32)
        c_rows = np.flatnonzero(cw.any(axis=1))
        c_rows = slice(int(c_rows[0]), int(c_rows[-1]) + 1) if c_rows.size else slice(0, 0)
        cw = cw[c_rows]
        chroma = np.zeros((cw.shape[1], -(-n_frames // CHROMA_STEP)), np.float32)
    mel_onset = np.zeros(n_frames, np.float32) if mel is not None else None

    def block(b0: int) -> int:
        b1 = min(b0 + BLOCK_FRAMES, n_frames - 1)  # d for frames b0 .. b1-1 needs p at b0-1 .. b1
        p = _power_block(frames[b0 - 1:b1 + 1], window)
        if mel_onset is not None:  # every bin, before the bands' slice and compression
            mel_onset[b0:b1] = _rise(mel(p)).sum(axis=1)
        # only the bins the bands use, plus one on each side for PrevPow's f +- 1 (eq. 2)
        e0, e1 = max(lo_bin - 1, 0), min(hi_bin + 1, p.shape[1])
        shared = chroma is not None and compression is not None and e0 <= c_rows.start and c_rows.stop <= e1
        if chroma is not None and not shared:  # the chroma's bins outside the bands' (or no compression)
            pc = p[1:-1, c_rows] * np.float32(compression or 1.0)
            fold_chroma(chroma, np.log1p(pc, out=pc), cw, b0)
        p = p[:, e0:e1]
        if compression is not None:
            p *= np.float32(compression)
            np.log1p(p, out=p)
        if shared:  # the same log-compressed power as the bands'
            fold_chroma(chroma, p[1:-1, c_rows.start - e0:c_rows.stop - e0], cw, b0)
        d = _rise(p)
        for k, sl in enumerate(slices):  # eq. (3): D(t) = sum over the band's bins
            out[k, b0:b1] = d[:, sl.start - e0:sl.stop - e0].sum(axis=1)
        return b1

    for b1 in in_threads(block, range(1, n_frames - 1, BLOCK_FRAMES), CHROMA_STEP == 1):
        if progress is not None:
            progress(b1 / n_frames)
    if chroma is not None:  # sums of up to CHROMA_STEP frames (1 .. n_frames - 2) -> means
        chroma /= np.maximum(np.bincount(np.arange(1, n_frames - 1) // CHROMA_STEP, minlength=chroma.shape[1]), 1)
    return OnsetBands(out, internal_rate(sr) / n_hop, bands_used, n_window, n_hop, chroma, mel_onset)

