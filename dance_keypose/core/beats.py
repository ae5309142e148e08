"""Beat tracking (paper §2): interval by autocorrelation (eq. 4), start by pulse
cross-correlation (eq. 5), then local-maximum tracking (§2.4).

Two methods share that structure (``BeatParams.method``):

``"paper"``
    As printed: D(t) from the raw power (eqs. 1-3), the highest peak of the
    autocorrelation R_DD in the tempo range (integer lags, eq. 4), the phase
    with the highest R_DP over the whole piece (eq. 5), and each next beat the
    local maximum of D(t) in ``t_i + interval +- search_fraction * interval``
    (§2.4), forward to the end.
``"robust"`` (default)
    The same steps with measured improvements: log-compressed power
    ``log(1 + c p)`` so quiet notes count; a mean-removed, unbiased R_DD of a
    lightly smoothed D weighted by a log-normal tempo prior (120 BPM, 0.7
    octave; a hint re-centres and narrows it), which makes the octave choice,
    and a sub-frame interval; with the default band, a low band (20-250 Hz,
    drums and bass) added with equal weight for the phase and the tracking (a
    louder off-beat hi-hat does not win); phase candidates from R_DP over a
    few bars at the start, middle and end (a later one carried back to the
    music's start along its beats), each beat start tracked forward to the
    end and the best-scoring path kept; a mild preference for the predicted
    time inside the window, coasting over pauses on the predicted grid, a
    slowly adapting interval; tracking backwards from the beat start for beats
    it missed, and stopping where the music stops.

``start_s`` is always the beat the forward tracking started from (eq. 5's
t_st); ``n_before_start`` beats were added before it by backward tracking.

All times are seconds from the first sample.
"""

from __future__ import annotations

import warnings as _warnings
from dataclasses import dataclass

import numpy as np
import scipy.fft
import scipy.signal

from .audio import to_mono
from .errors import InvalidInputError
from .onsets import (INTERNAL_SR, band_bins, bin_frequencies, internal_rate, is_real, onset_bands, stft_sizes,
                     to_internal_rate)
from .params import BeatParams

METHODS = ("paper", "robust")
#: Tempo range any user setting must stay inside (BPM).
TEMPO_LIMITS_BPM = (20.0, 400.0)
#: Sample rates accepted (Hz): below 1 Hz there is no sound to speak of (and no resampler); above
#: 100 MHz the resampler's filter (6 taps per unit of the rate factor) would take gigabytes.
MIN_SR_HZ = 1.0
MAX_SR_HZ = 1.0e8
#: Robust: ``log(1 + c * p)`` with p of the peak-normalised signal (c = 1e4: knee ~40 dB below full scale).
ROBUST_COMPRESSION = 1.0e4
#: Robust: extra band (Hz) for the phase and the tracking when the user kept the default band
#: (left out, with a warning, when the window is too short to hold a bin in it).
LOW_BAND_HZ = (20.0, 250.0)
#: Robust: log-normal tempo prior, centre (BPM) and width (octaves); a hint narrows it to HINT_STD.
PRIOR_CENTER_BPM = 120.0
PRIOR_STD_OCTAVES = 0.7
HINT_STD_OCTAVES = 0.3
#: Robust: Gaussian smoothing (frames, sigma) of D before the autocorrelation.
TEMPO_SMOOTH_FRAMES = 2.0
#: Robust: R_DP is taken over PHASE_INTERVALS intervals in PHASE_SEGMENTS places (start, ..., end).
PHASE_INTERVALS = 8
PHASE_SEGMENTS = 3
#: Robust: number of phase candidates per place tracked in full.
N_PHASE_CANDIDATES = 3
#: Robust: a window whose maximum is below this fraction of the piece's level holds no onset (coast).
ONSET_FLOOR_FRACTION = 0.05
#: Robust: the music is "on" where D exceeds this fraction of its level (start / end of tracking).
ACTIVE_FRACTION = 0.05
#: Robust: weight of each new measured interval in the running interval, and its allowed swing.
INTERVAL_ADAPT = 0.1
INTERVAL_SWING = 0.05
#: Robust: width of the preference for the predicted time, in window half-widths.
PREDICTION_WIDTH = 0.7
#: d(t) of eq. (1) measures a rise that holds over frames t and t+1: the onset lies between
#: them, so a beat at frame t is reported at (t + 0.5) / fps (measured: removes a -4 ms bias).
ONSET_OFFSET_FRAMES = 0.5
#: Fewest onset peaks for a rhythm (a single hit is degenerate).
MIN_ONSETS = 3


def _frozen(a, dtype=np.float64) -> np.ndarray:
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

    def __post_init__(self):
        for name in ("beat_times_s", "strength", "onset", "band_onsets"):
            object.__setattr__(self, name, _frozen(getattr(self, name),
                                                   np.float32 if "onset" in name else np.float64))
        object.__setattr__(self, "warnings", tuple(self.warnings))

    @property
    def n_beats(self) -> int:
        return int(self.beat_times_s.size)

    @classmethod
    def empty(cls, *, warnings=(), onset=None, onset_fps: float = 0.0, band_onsets=None,
              bands_hz=(), method: str = "robust") -> "BeatResult":
        """A result with no beat (degenerate input); ``warnings`` says why."""
        onset = np.zeros(0, np.float32) if onset is None else onset
        if band_onsets is None:
            band_onsets = np.zeros((0, np.size(onset)), np.float32)
        return cls(np.zeros(0), None, None, None, np.zeros(0), onset, float(onset_fps), band_onsets,
                   tuple(bands_hz), tuple(warnings), method)


# ----------------------------------------------------------------------------- validation

def _real(name: str, value) -> float:
    """``value`` as a float, or :class:`InvalidInputError` naming it (bools and strings are refused)."""
    if not (is_real(value) and np.isfinite(value)):
        raise InvalidInputError(f"{name}={value!r} must be a finite number")
    return float(value)


def check_params(params: BeatParams) -> None:
    """Raise :class:`InvalidInputError` naming the first bad field of ``params``."""
    if params.method not in METHODS:
        raise InvalidInputError(f"method must be one of {METHODS}, got {params.method!r}")
    lo_lim, hi_lim = TEMPO_LIMITS_BPM
    for name in ("tempo_min_bpm", "tempo_max_bpm"):
        v = getattr(params, name)
        if not (is_real(v) and np.isfinite(v) and lo_lim <= v <= hi_lim):
            raise InvalidInputError(f"{name}={v!r} is outside {lo_lim:g}-{hi_lim:g} BPM")
    if params.tempo_min_bpm >= params.tempo_max_bpm:
        raise InvalidInputError(f"tempo range {params.tempo_min_bpm:g}-{params.tempo_max_bpm:g} BPM "
                                "is empty or inverted (need tempo_min_bpm < tempo_max_bpm)")
    hint = params.tempo_hint_bpm
    if hint is not None:
        _real("tempo_hint_bpm", hint)
        if not params.tempo_min_bpm <= hint <= params.tempo_max_bpm:
            raise InvalidInputError(f"tempo_hint_bpm={hint!r} is outside the tempo range "
                                    f"{params.tempo_min_bpm:g}-{params.tempo_max_bpm:g} BPM")
    n_window, _ = stft_sizes(window_s=params.window_s, hop_s=params.hop_s)
    band_bins(params.bands_hz, bin_frequencies(n_window))  # raises on empty / inverted bands
    sf = _real("search_fraction", params.search_fraction)
    if not 0 < sf <= 0.5:
        raise InvalidInputError(f"search_fraction={params.search_fraction!r} must be in (0, 0.5] "
                                "(fraction of the interval)")


def _check_sr(sr) -> float:
    if not is_real(sr):
        raise InvalidInputError(f"sr must be a number of Hz, got {sr!r}")
    if not (np.isfinite(sr) and sr >= MIN_SR_HZ):
        raise InvalidInputError(f"sr must be >= {MIN_SR_HZ:g} Hz, got {sr!r}")
    if sr > MAX_SR_HZ:
        raise InvalidInputError(f"sr must be <= {MAX_SR_HZ:g} Hz, got {sr!r}")
    return float(sr)


def _low_band(n_window: int) -> tuple[tuple[float, float], ...]:
    """The robust low band, or nothing when a window of ``n_window`` samples has no bin in it."""
    try:
        band_bins((LOW_BAND_HZ,), bin_frequencies(n_window))
    except InvalidInputError:
        return ()
    return (LOW_BAND_HZ,)


def _mono_checked(samples) -> np.ndarray:
    x = to_mono(samples)
    if not np.isfinite(np.sum(x, dtype=np.float64)) and not np.isfinite(x).all():
        bad = np.flatnonzero(~np.isfinite(x))
        raise InvalidInputError(f"samples hold {bad.size} NaN/inf values (first at index {int(bad[0])})")
    return x


# ----------------------------------------------------------------------------- eq. (4)

def autocorrelation(d: np.ndarray, max_lag: int) -> np.ndarray:
    """R_DD(tau) = 1/T sum_t D(t) D(t + tau) for tau = 0 .. max_lag (eq. 4), by FFT."""
    n = d.size
    n_fft = scipy.fft.next_fast_len(n + max_lag + 1, real=True)
    spec = scipy.fft.rfft(d.astype(np.float64), n_fft)
    r = scipy.fft.irfft(spec.real ** 2 + spec.imag ** 2, n_fft)[:max_lag + 1]
    return r / n


def _parabolic(y: np.ndarray, i: int) -> float:
    """Sub-sample position of the peak of ``y`` at ``i`` (parabola through i-1, i, i+1)."""
    if 0 < i < y.size - 1:
        a, b, c = y[i - 1], y[i], y[i + 1]
        den = a - 2 * b + c
        if den < 0:
            return i + float(np.clip(0.5 * (a - c) / den, -0.5, 0.5))
    return float(i)


def _interval_paper(d: np.ndarray, lag_lo: int, lag_hi: int) -> float:
    """Eq. (4) as printed: the highest peak of R_DD inside the lag range (integer frames)."""
    r = autocorrelation(d, lag_hi + 1)
    peaks, _ = scipy.signal.find_peaks(r[:lag_hi + 2])
    peaks = peaks[(peaks >= lag_lo) & (peaks <= lag_hi)]
    if peaks.size == 0:
        return float(lag_lo + np.argmax(r[lag_lo:lag_hi + 1]))
    return float(peaks[np.argmax(r[peaks])])


def _prior(lags: np.ndarray, fps: float, center_bpm: float, std_oct: float) -> np.ndarray:
    bpm = 60.0 * fps / np.maximum(lags, 1e-9)
    return np.exp(-0.5 * (np.log2(bpm / center_bpm) / std_oct) ** 2)


def _interval_robust(d: np.ndarray, lag_lo: int, lag_hi: int, fps: float,
                     hint_bpm: float | None) -> float:
    """Eq. (4) with a mean-removed, unbiased R_DD weighted by a log-normal tempo prior (octave choice)."""
    n = d.size
    dc = d - d.mean()
    r = autocorrelation(dc, lag_hi + 1) * n
    r /= (n - np.arange(r.size))  # unbiased: each lag averages its own overlap
    center, std = (hint_bpm, HINT_STD_OCTAVES) if hint_bpm else (PRIOR_CENTER_BPM, PRIOR_STD_OCTAVES)
    peaks, _ = scipy.signal.find_peaks(r[:lag_hi + 2])
    peaks = peaks[(peaks >= lag_lo) & (peaks <= lag_hi) & (r[np.minimum(peaks, r.size - 1)] > 0)]
    if peaks.size == 0:
        return float(lag_lo + np.argmax(r[lag_lo:lag_hi + 1]))
    score = r[peaks] * _prior(peaks.astype(float), fps, center, std)
    best = int(peaks[np.argmax(score)])
    return _parabolic(r, best)


# ----------------------------------------------------------------------------- eq. (5)

def pulse_correlation(d: np.ndarray, interval: float, *, start: int = 0, stop: int | None = None) -> np.ndarray:
    """R_DP(phi) for phi = 0 .. ceil(interval)-1 (eq. 5): mean of D at ``start + phi + k * interval``.

    The paper's P(t) is a pulse train of period ``interval``; a phase ``phi``
    scores the D(t) its pulses fall on. Returned as a function of the first
    pulse's offset from ``start`` (frames).
    """
    stop = d.size if stop is None else min(stop, d.size)
    n_phase = max(int(np.ceil(interval)), 1)
    k = np.arange(int(np.ceil((stop - start) / interval)) + 1)
    pos = start + np.arange(n_phase)[:, None] + np.round(k * interval).astype(int)[None, :]
    valid = pos < stop
    vals = np.where(valid, d[np.minimum(pos, d.size - 1)], 0.0)
    return vals.sum(axis=1) / max(d.size, 1)


# ----------------------------------------------------------------------------- §2.4

def _track_paper(d: np.ndarray, start: int, interval: float, half: int) -> list[int]:
    """§2.4 as printed: each next beat is the local maximum of D around previous + interval."""
    beats = [start]
    n = d.size
    while True:
        pred = int(round(beats[-1] + interval))
        if pred >= n:
            break
        lo, hi = max(pred - half, beats[-1] + 1), min(pred + half + 1, n)
        win = d[lo:hi]
        beats.append(lo + int(np.argmax(win)) if win.size and win.max() > 0 else pred)
    return beats


def _walk(d: np.ndarray, t0: int, direction: int, interval: float, half: int, floor: float,
          first: int, last: int) -> tuple[list[int], int]:
    """§2.4 from beat frame ``t0``, forward (``direction=+1``) to the music's end or backward (-1)
    to its start: each next beat is the maximum of D, mildly weighted towards the predicted time,
    inside ``predicted +- half``; a window with no onset (max below ``floor``) keeps the predicted
    time (coasting over a pause). Returns the beats in walking order and how many were coasted."""
    n = d.size
    offsets = np.arange(-half, half + 1)
    pref = np.exp(-0.5 * (offsets / (PREDICTION_WIDTH * max(half, 1))) ** 2)
    out, t, ival, coasted = [], float(t0), interval, 0
    while True:
        pred = t + direction * ival
        p = int(round(pred))
        if (direction > 0 and p > last + half) or (direction < 0 and p < first - half) or not 0 <= p < n:
            break
        lo, hi = max(p - half, 0), min(p + half + 1, n)
        win = d[lo:hi]
        if hi <= lo or win.max() < floor:
            new, coasted = pred, coasted + 1
        else:
            new = float(lo + int(np.argmax(win * pref[lo - p + half:hi - p + half])))
            step = abs(new - t)
            ival = (1 - INTERVAL_ADAPT) * ival + INTERVAL_ADAPT * step  # clipped to +- INTERVAL_SWING
            ival = min(max(ival, (1 - INTERVAL_SWING) * interval), (1 + INTERVAL_SWING) * interval)
        if direction * (new - t) < 0.5 * ival:  # never fold back onto the previous beat
            new = pred
        out.append(int(round(new)))
        t = new
    return out, coasted


def _track_robust(d: np.ndarray, start: int, interval: float, half: int, floor: float,
                  first: int, last: int) -> tuple[list[int], int, int]:
    """§2.4 forward from the beat start ``start`` to the music's end, then backward from it to
    the music's start for beats the start missed.

    Returns the beat frames (increasing), how many of them come from the backward
    tracking (they precede ``start``) and how many were coasted.
    """
    fwd, c_fwd = _walk(d, start, +1, interval, half, floor, first, last)
    bwd, c_bwd = _walk(d, start, -1, interval, half, floor, first, last)
    return bwd[::-1] + [start] + fwd, len(bwd), c_fwd + c_bwd


def _active_range(d: np.ndarray, level: float) -> tuple[int, int]:
    on = np.flatnonzero(d >= ACTIVE_FRACTION * level)
    return (int(on[0]), int(on[-1])) if on.size else (0, d.size - 1)


def _robust_phase(dt: np.ndarray, interval: float, half: int, floor: float,
                  first: int, last: int) -> tuple[int, list[int], int, int]:
    """Beat start (eq. 5) and the tracked path (§2.4) with the best score.

    Phase candidates come from R_DP over a few bars at the start, middle and end of
    the music. A candidate from the first bars is a beat start as eq. (5) defines it;
    one found later is carried back to the music's start along the beats (tracking
    backwards, so tempo drift is followed), and the earliest beat reached is its
    beat start. Each beat start is tracked forward to the end and backward for beats
    it missed; the path with the highest mean D wins.

    Returns ``(start, frames, n_before_start, coasted)``.
    """
    seg = int(PHASE_INTERVALS * interval) + 1
    smooth = _smooth(dt, max(half / 3.0, 1.0))
    span = max(last - first - seg, 0)
    starts = sorted({first + int(round(j * span / max(PHASE_SEGMENTS - 1, 1))) for j in range(PHASE_SEGMENTS)})
    best, tracked = None, {}
    for s0 in starts:
        r = pulse_correlation(smooth, interval, start=s0, stop=min(s0 + seg, dt.size))
        circ = np.concatenate([r[-1:], r, r[:1]])
        peaks = scipy.signal.find_peaks(circ)[0] - 1
        peaks = peaks[(peaks >= 0) & (peaks < r.size)]
        if peaks.size == 0:
            peaks = np.array([int(np.argmax(r))])
        for phi in peaks[np.argsort(r[peaks])[::-1][:N_PHASE_CANDIDATES]]:
            anchor = s0 + int(phi)
            lo, hi = max(anchor - half, 0), min(anchor + half + 1, dt.size)
            start = lo + int(np.argmax(dt[lo:hi]))  # snap the phase onto its onset
            if s0 != first:  # carry a later phase back to the music's start
                back, _ = _walk(dt, start, -1, interval, half, floor, first, last)
                start = back[-1] if back else start
            if start not in tracked:  # phases that meet at one start share one path
                path, n_back, coasted = _track_robust(dt, start, interval, half, floor, first, last)
                tracked[start] = (float(dt[path].mean()), start, path, n_back, coasted)
            if best is None or tracked[start][0] > best[0]:
                best = tracked[start]
    return best[1], best[2], best[3], best[4]


def _smooth(d: np.ndarray, sigma: float) -> np.ndarray:
    radius = int(np.ceil(3 * sigma))
    k = np.exp(-0.5 * (np.arange(-radius, radius + 1) / sigma) ** 2)
    return np.convolve(d, k / k.sum(), mode="same")


# ----------------------------------------------------------------------------- public

def track_beats(samples, *, sr, params: BeatParams = BeatParams(), progress=None) -> BeatResult:
    """Beats of a piece of music (paper §2).

    Parameters
    ----------
    samples : array_like [shape=(n,) or (n, channels)], int or float
        The music; channels are averaged, integers scaled to -1..1.
    sr : float, 1 Hz <= sr <= 100 MHz
        Sample rate (Hz), keyword-only. Results do not depend on it (resampled to 32 kHz; an odd
        rate to within a few ppm of it, with the frame rate following exactly).
    params : BeatParams
        Window/hop (s), bands (Hz), tempo range and hint (BPM), search window, method.
    progress : callable(float) or None
        Called with the fraction done, 0..1.

    Returns
    -------
    BeatResult
        Empty, with a warning, for silence, a single hit or music shorter than two beat intervals.

    Raises
    ------
    InvalidInputError
        NaN/inf or empty samples, ``sr`` outside 1 Hz - 100 MHz, empty or inverted bands, a tempo range outside
        20-400 BPM or inverted, a bad method or search fraction; the message names the value.
    """
    sr = _check_sr(sr)
    check_params(params)
    x = _mono_checked(samples)
    robust = params.method == "robust"
    user_bands = tuple(params.bands_hz or ())
    warns: list[str] = []
    extra = ()
    if robust and not user_bands:
        n_window, _ = stft_sizes(window_s=params.window_s, hop_s=params.hop_s)
        extra = _low_band(n_window)  # our own band: never an error, at most a warning
        if not extra:
            warns.append(f"window_s={params.window_s:g} s is too short to resolve the low band "
                         f"{LOW_BAND_HZ[0]:g}-{LOW_BAND_HZ[1]:g} Hz (drums, bass): tracked without it")
    # with the robust low band added, the default whole-spectrum band must be spelt out
    user_bands_req = ((0.0, INTERNAL_SR / 2.0),) if extra else user_bands
    n_user = max(len(user_bands_req), 1)

    def empty(msg, ob=None):
        _warnings.warn(msg, RuntimeWarning, stacklevel=3)
        if ob is None:
            return BeatResult.empty(warnings=(*warns, msg), method=params.method)
        bo = ob.band_onsets[:n_user]
        return BeatResult.empty(warnings=(*warns, msg), onset=bo.sum(axis=0), onset_fps=ob.fps, band_onsets=bo,
                                bands_hz=ob.bands_hz[:n_user], method=params.method)

    if not np.any(x):
        return empty("the audio is silent: no beat")
    duration_s = x.size / sr
    x = to_internal_rate(x, sr=sr)  # rebinding frees the mono mix early (memory)
    sub = None if progress is None else (lambda f: progress(0.8 * f))
    # x is at internal_rate(sr) already: onset_bands does not resample it again
    ob = onset_bands(x, sr=internal_rate(sr), window_s=params.window_s, hop_s=params.hop_s,
                     bands_hz=user_bands_req + extra, compression=ROBUST_COMPRESSION if robust else None,
                     progress=sub)
    fps = ob.fps
    band_onsets = ob.band_onsets[:n_user]
    d = band_onsets.sum(axis=0)  # eq. (3), bands summed
    n = d.size
    level = float(d.max())
    if level <= 0:
        return empty("no onset in the audio (no rise of spectral power): no beat", ob)
    lag_lo = max(int(np.floor(fps * 60.0 / params.tempo_max_bpm)), 1)
    lag_hi = int(np.ceil(fps * 60.0 / params.tempo_min_bpm))
    if n < 2 * lag_lo + 3:
        return empty(f"the audio ({duration_s:.2f} s) is shorter than two beat intervals at "
                     f"{params.tempo_max_bpm:g} BPM: no beat", ob)
    lag_hi = min(lag_hi, (n - 3) // 2)
    onset_peaks, _ = scipy.signal.find_peaks(d, height=0.1 * level, distance=max(lag_lo // 2, 1))
    if onset_peaks.size < MIN_ONSETS:
        return empty(f"only {onset_peaks.size} onset(s) in the audio: no rhythm to track", ob)

    if robust:
        dt = d / d.mean()
        if extra:
            low = ob.band_onsets[n_user]
            if low.mean() > 0:
                dt = dt + low / low.mean()
        # tempo from the whole-spectrum D, lightly smoothed (timing jitter blurs R_DD's peaks)
        interval = _interval_robust(_smooth(d / d.mean(), TEMPO_SMOOTH_FRAMES), lag_lo, lag_hi, fps,
                                    params.tempo_hint_bpm)
    else:
        dt = d
        interval = _interval_paper(d, lag_lo, lag_hi)
    half = max(int(round(params.search_fraction * interval)), 1)
    if robust:
        dlevel = float(np.percentile(dt[dt > 0], 99)) if np.any(dt > 0) else float(dt.max())
        first, last = _active_range(dt, dlevel)
        start, frames, n_back, coasted = _robust_phase(dt, interval, half, ONSET_FLOOR_FRACTION * dlevel,
                                                       first, last)
        if coasted:
            warns.append(f"{coasted} beat(s) fell where the music has no onset (a pause?): "
                         "kept on the predicted grid")
    else:
        r = pulse_correlation(d, interval)  # eq. (5)
        start = int(np.argmax(r))
        frames, n_back = _track_paper(d, start, interval, half), 0  # forward only, as printed
    frames_arr = np.asarray(frames, dtype=int)
    inside = (frames_arr >= 0) & (frames_arr < n)
    n_back = int(np.count_nonzero(inside[:n_back]))
    frames_arr = frames_arr[inside]
    if frames_arr.size < 2:
        return empty("fewer than two beats could be tracked", ob)
    strength = d[frames_arr] / level  # D(t) at the beat / the piece's maximum (issue 2)
    interval_s = interval / fps
    tempo = 60.0 / interval_s
    if tempo <= params.tempo_min_bpm * 1.02 or tempo >= params.tempo_max_bpm * 0.98:
        warns.append(f"tempo {tempo:.1f} BPM is at the edge of the range "
                     f"{params.tempo_min_bpm:g}-{params.tempo_max_bpm:g} BPM: widen it or give a hint")
    if progress is not None:
        progress(1.0)
    return BeatResult((frames_arr + ONSET_OFFSET_FRAMES) / fps, float(interval_s), float(tempo),
                      (start + ONSET_OFFSET_FRAMES) / fps,
                      np.clip(strength, 0.0, 1.0), d, fps, band_onsets, ob.bands_hz[:n_user],
                      tuple(warns), params.method, n_back)
