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
    louder off-beat hi-hat does not win). The start and the tracking are one
    global choice instead of eq. (5) then §2.4 (measured: the walk kept a wrong
    phase through the first bars of the annotated waltz, F 0.84 against 0.96):
    the best-scoring beat sequence by dynamic programming over the whole piece
    (:mod:`.beat_dp`, Ellis 2007) at an interval settled on the period of its own
    beats, extended before its first and after its last
    beat by the §2.4 walk (a mild preference for the predicted time, coasting
    over pauses on the predicted grid, a slowly adapting interval, stopping
    where the music stops), then weak leading and trailing beats dropped (an
    intro without a pulse). When the programme finds nothing, the previous
    phase search (:func:`.beat_steps.robust_phase`) is used.

Then the grid decision and the count of each beat. ``robust`` scores the tracker's grid, the grids at
twice and half its tempo (not with a tempo hint: the user chose the level) and the grid shifted by half
a beat, each without a meter and in bars of 2, 3 and 4 at every phase, on the music's evidence (onset
accents, the low band, the harmonic change, a tempo prior: :mod:`.grid_choice`), and keeps the best;
the runner-ups are in ``BeatResult.alternatives``, a warning says when the grid is not the tracker's.
``paper`` counts the beats with :func:`.meter.estimate_meter` as before.

``start_s`` is the first beat of the global sequence (``"paper"``: eq. 5's t_st);
``n_before_start`` beats were added before it by backward tracking.

All times are seconds from the first sample.
"""

from __future__ import annotations

import numpy as np
import scipy.ndimage
import scipy.signal

from .audio import to_mono
from .beat_paths import mel_beats, robust_path, tempo_change_warning
from .beat_result import BeatResult
from .beat_steps import (
    TEMPO_SMOOTH_FRAMES,
    gaussian_smooth,
    interval_paper,
    interval_robust,
    pulse_correlation,
    track_paper,
)
from .errors import InvalidInputError
from .grid_choice import MusicEvidence
from .harmony import CHROMA_STEP, chroma_weights
from .mel import MelDb
from .meter import check_meter, estimate_meter, renumber_from_downbeat
from .music_grid import decide_music_grid
from .onsets import (
    INTERNAL_SR,
    band_bins,
    bin_frequencies,
    internal_rate,
    is_real,
    onset_bands,
    stft_sizes,
    to_internal_rate,
)
from .params import BEAT_METHODS as METHODS
from .params import TEMPO_LIMITS_BPM, BeatParams
from .tempo_sections import tempo_sections

#: Sample rates accepted (Hz): below 1 Hz there is no sound to speak of (and no resampler); above
#: 100 MHz the resampler's filter (6 taps per unit of the rate factor) would take gigabytes.
MIN_SR_HZ = 1.0
MAX_SR_HZ = 1.0e8
#: Robust: ``log(1 + c * p)`` with p of the peak-normalised signal (c = 1e4: knee ~40 dB below full scale).
ROBUST_COMPRESSION = 1.0e4
#: Robust: extra band (Hz) for the phase and the tracking when the user kept the default band
#: (left out, with a warning, when the window is too short to hold a bin in it).
LOW_BAND_HZ = (20.0, 250.0)
#: d(t) of eq. (1) measures a rise that holds over frames t and t+1: the onset lies between
#: them, so a beat at frame t is reported at (t + 0.5) / fps (measured: removes a -4 ms bias).
ONSET_OFFSET_FRAMES = 0.5
#: Fewest onset peaks for a rhythm (a single hit is degenerate).
MIN_ONSETS = 3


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
    if params.meter is not None:
        check_meter(params.meter)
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


# ----------------------------------------------------------------------------- public

def track_beats(samples, *, sr, params: BeatParams = BeatParams(), progress=None,
                first_downbeat_s: float | None = None) -> BeatResult:
    """Beats of a piece of music (paper §2), with its meter and the count of each beat.

    Parameters
    ----------
    samples : array_like [shape=(n,) or (n, channels)], int or float
        The music; channels are averaged, integers scaled to -1..1.
    sr : float, 1 Hz <= sr <= 100 MHz
        Sample rate (Hz), keyword-only. Results do not depend on it (resampled to 32 kHz; an odd
        rate to within a few ppm of it, with the frame rate following exactly).
    params : BeatParams
        Window/hop (s), bands (Hz), tempo range and hint (BPM), search window, method, meter.
    progress : callable(float) or None
        Called with the fraction done, 0..1.
    first_downbeat_s : float, optional
        A time (s) on the beat the user hears as "one": the counts are renumbered from it
        (:func:`dance_keypose.core.meter.renumber_from_downbeat`).

    Returns
    -------
    BeatResult
        Empty, with a warning in ``warnings`` (the one channel: no Python warning is raised), for
        silence, a single hit or music shorter than two beat intervals.

    Raises
    ------
    InvalidInputError
        NaN/inf or empty samples, ``sr`` outside 1 Hz - 100 MHz, empty or inverted bands, a tempo range outside
        20-400 BPM or inverted, a bad method, search fraction or meter; the message names the value.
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
    if not np.any(x):
        return BeatResult.empty(warnings=(*warns, "the audio is silent: no beat"), method=params.method)
    x = to_internal_rate(x, sr=sr)  # rebinding frees the mono mix early (memory)
    sub = None if progress is None else (lambda f: progress(0.8 * f))
    # x is at internal_rate(sr) already: onset_bands does not resample it again
    n_window, _ = stft_sizes(window_s=params.window_s, hop_s=params.hop_s)
    ob = onset_bands(x, sr=internal_rate(sr), window_s=params.window_s, hop_s=params.hop_s,
                     bands_hz=user_bands_req + extra, compression=ROBUST_COMPRESSION if robust else None,
                     progress=sub, chroma_weights=chroma_weights(bin_frequencies(n_window)) if robust else None,
                     mel=MelDb(bin_frequencies(n_window)) if extra else None)
    low = ob.band_onsets[n_user] if extra else None
    result = _track(ob.band_onsets[:n_user], ob.fps, params, warns, low_onset=low, bands_hz=ob.bands_hz[:n_user],
                    first_downbeat_s=first_downbeat_s, chroma=ob.chroma, mel_onset=ob.mel_onset)
    if progress is not None:
        progress(1.0)
    return result


def track_beats_from_onsets(onset, *, onset_fps: float, params: BeatParams = BeatParams(), low_onset=None,
                            first_downbeat_s: float | None = None, chroma=None, mel_onset=None) -> BeatResult:
    """Beats of an onset component computed elsewhere (librosa's ``beat_track(onset_envelope=...)``).

    Parameters
    ----------
    onset : array_like [shape=(n_frames,) or (n_bands, n_frames)], >= 0
        D(t) (eq. 3), or one D(t) per band (summed); frame t is at ``t / onset_fps`` s.
    onset_fps : float > 0
        Frames per second of ``onset``, keyword-only.
    params : BeatParams
        Tempo range and hint, search window, method, meter (the STFT fields are not used).
    low_onset : array_like [shape=(n_frames,)], optional
        D(t) of a low band (drums, bass): ``"robust"`` adds it for the phase, the tracking and the meter.
    first_downbeat_s : float, optional
        As in :func:`track_beats`.
    chroma : array_like [shape=(12, n_frames)], optional
        The chroma of every onset frame (:attr:`.onsets.OnsetBands.chroma`): ``"robust"`` reads the harmonic
        change from it for the grid decision (:mod:`.grid_choice`); without it, the accents only.
    mel_onset : array_like [shape=(n_frames,)], optional
        D(t) on the power in mel bands and decibels (:attr:`.onsets.OnsetBands.mel_onset`): ``"robust"`` tracks
        its beats too and puts their grids among the grid decision's candidates (:mod:`.mel`).

    Returns
    -------
    BeatResult
        Beat times are ``(t + 0.5) / onset_fps`` for a beat at frame t (:data:`ONSET_OFFSET_FRAMES`).

    Raises
    ------
    InvalidInputError
        A bad rate, NaN/inf or negative onsets, a ``low_onset`` of another length, bad params.
    """
    check_params(params)
    fps = _real("onset_fps", onset_fps)
    if fps <= 0:
        raise InvalidInputError(f"onset_fps={onset_fps!r} must be > 0 frames per second")
    bands = np.atleast_2d(np.asarray(onset, dtype=np.float64))
    if bands.ndim != 2 or bands.shape[1] == 0:
        raise InvalidInputError(f"onset must have shape (n_frames,) or (n_bands, n_frames), got {np.shape(onset)}")
    if not np.isfinite(bands).all() or (bands < 0).any():
        raise InvalidInputError("onset must hold finite values >= 0")
    low, mel = (_second_onset(name, x, bands.shape[1]) for name, x in (("low_onset", low_onset),
                                                                          ("mel_onset", mel_onset)))
    if chroma is not None:
        chroma = np.asarray(chroma, dtype=np.float32)
        if chroma.ndim != 2 or chroma.shape[1] != -(-bands.shape[1] // CHROMA_STEP) or not np.isfinite(chroma).all():
            raise InvalidInputError(f"chroma must have shape (12, {-(-bands.shape[1] // CHROMA_STEP)}) and finite "
                                    f"values, got {np.shape(chroma)}")
    return _track(bands, fps, params, [], low_onset=low, bands_hz=(), first_downbeat_s=first_downbeat_s,
                  chroma=chroma, mel_onset=mel)


def _second_onset(name: str, x, n: int) -> np.ndarray | None:
    """``x`` as n float64 values, or None; a wrong length or a non-finite value is an error naming ``name``."""
    if x is None:
        return None
    out = np.asarray(x, dtype=np.float64).ravel()
    if out.size != n or not np.isfinite(out).all():
        raise InvalidInputError(f"{name} must hold {n} finite values, got {out.size}")
    return out


def _track(band_onsets: np.ndarray, fps: float, params: BeatParams, warns: list[str], *, low_onset, bands_hz,
           first_downbeat_s, chroma=None, mel_onset=None) -> BeatResult:
    """Eqs. (4), (5), §2.4 and the meter on per-band onsets ``(n_bands, n_frames)`` at ``fps``."""
    robust = params.method == "robust"
    d = band_onsets.sum(axis=0)  # eq. (3), bands summed
    n = d.size

    def empty(msg):
        return BeatResult.empty(warnings=(*warns, msg), onset=d, onset_fps=fps, band_onsets=band_onsets,
                                bands_hz=bands_hz, method=params.method)

    level = float(d.max())
    if level <= 0:
        return empty("no onset in the audio (no rise of spectral power): no beat")
    lag_lo = max(int(np.floor(fps * 60.0 / params.tempo_max_bpm)), 1)
    lag_hi = int(np.ceil(fps * 60.0 / params.tempo_min_bpm))
    if n < 2 * lag_lo + 3:
        return empty(f"the audio ({n / fps:.2f} s) is shorter than two beat intervals at "
                     f"{params.tempo_max_bpm:g} BPM: no beat")
    lag_hi = min(lag_hi, (n - 3) // 2)
    onset_peaks, _ = scipy.signal.find_peaks(d, height=0.1 * level, distance=max(lag_lo // 2, 1))
    if onset_peaks.size < MIN_ONSETS:
        return empty(f"only {onset_peaks.size} onset(s) in the audio: no rhythm to track")
    if robust:
        dt = d / d.mean()
        if low_onset is not None and low_onset.mean() > 0:
            dt = dt + low_onset / low_onset.mean()
        # tempo from the whole-spectrum D, lightly smoothed (timing jitter blurs R_DD's peaks)
        smooth = gaussian_smooth(d / d.mean(), TEMPO_SMOOTH_FRAMES)
        interval = interval_robust(smooth, lag_lo, lag_hi, fps, params.tempo_hint_bpm)
        sections = tempo_sections(smooth, interval, lag_lo, lag_hi, fps, params.tempo_hint_bpm)
    else:
        dt = d
        interval = interval_paper(d, lag_lo, lag_hi)
    half = max(int(round(params.search_fraction * interval)), 1)
    if robust:
        interval, half, start, frames, n_back, coasted, seams = robust_path(dt, smooth, interval, sections, lag_lo,
                                                                            lag_hi, fps, params)
        if seams:
            warns.append(tempo_change_warning(frames, seams, n, fps))
        if coasted:
            warns.append(f"{coasted} beat(s) fell where the music has no onset (a pause?): "
                         "kept on the predicted grid")
    else:
        r = pulse_correlation(d, interval)  # eq. (5)
        start = int(np.argmax(r))
        frames, n_back = track_paper(d, start, interval, half), 0  # forward only, as printed
    frames_arr = np.asarray(frames, dtype=int)
    inside = (frames_arr >= 0) & (frames_arr < n)
    n_back = int(np.count_nonzero(inside[:n_back]))
    frames_arr = frames_arr[inside]
    if frames_arr.size < 2:
        return empty("fewer than two beats could be tracked")
    interval_s = interval / fps
    start_s = (start + ONSET_OFFSET_FRAMES) / fps
    times = (frames_arr + ONSET_OFFSET_FRAMES) / fps
    grid = {"alternatives": (), "grid_why": "", "candidates": ()}
    if robust:
        ev = MusicEvidence(onset=d, fps=fps, low=low_onset, chroma=chroma, offset_frames=ONSET_OFFSET_FRAMES,
                          chroma_step=CHROMA_STEP)
        times, counts, meter, conf, interval_s, grid = decide_music_grid(
            ev, frames_arr, interval_s, params, warns, more=mel_beats(mel_onset, lag_lo, lag_hi, fps, params))
        frames_arr = np.clip(np.round(times * fps - ONSET_OFFSET_FRAMES).astype(int), 0, n - 1)
        n_back = int(np.count_nonzero(times < start_s - 1e-9))
        start_s = float(times[min(n_back, times.size - 1)])
    else:
        m = estimate_meter(frames_arr, onset=d, low_onset=low_onset, meter=params.meter)
        counts, meter, conf = m.beat_in_bar, m.meter, m.confidence
    tempo = 60.0 / interval_s
    if tempo <= params.tempo_min_bpm * 1.02 or tempo >= params.tempo_max_bpm * 0.98:
        warns.append(f"tempo {tempo:.1f} BPM is at the edge of the range "
                     f"{params.tempo_min_bpm:g}-{params.tempo_max_bpm:g} BPM: widen it or give a hint")
    strength = d[frames_arr] / level  # D(t) at the beat / the piece's maximum (issue 2)
    if first_downbeat_s is not None:
        if meter is None:
            warns.append("first_downbeat_s needs a meter: the music's is unclear, give one (meter=3, --meter 3)")
        else:
            counts, conf = renumber_from_downbeat(times, meter=meter, downbeat_s=first_downbeat_s), 1.0
    elif params.meter is not None and conf == 0.0:
        warns.append(f"the music does not mark the bars of {meter}: counted from the first beat; mark the first "
                     "downbeat by hand (Adjust Beats: Downbeat Here, or --first-downbeat)")
    return BeatResult(beat_times_s=times, interval_s=float(interval_s), tempo_bpm=float(tempo),
                      start_s=start_s, strength=np.clip(strength, 0.0, 1.0),
                      onset=d, onset_fps=fps, band_onsets=band_onsets, bands_hz=bands_hz, warnings=tuple(warns),
                      method=params.method, n_before_start=n_back, beat_in_bar=counts, meter=meter,
                      meter_confidence=conf, **grid)
