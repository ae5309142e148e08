"""D(t) of an audio file in blocks (paper §2.2, eqs. 1-3), so that memory stays bounded by the block.

:func:`file_onset_bands` decodes the file a block at a time (:func:`.audio.mono_blocks`),
resamples each block to the internal rate with enough of its neighbours that the result equals the
whole-file resampling (:func:`resampled_blocks`), and runs :func:`.onsets.onset_bands` on each
block of frames with the frames around it, keeping only the frames whose window and whose
neighbours (eq. 1 needs t-1 and t+1) lie inside the block: the blockwise D(t) equals the
whole-file D(t) to float tolerance, whatever the block size (tested). The robust method's
compression normalises by the whole piece's peak, found in a first pass over the file.

:func:`track_file_beats` is :func:`.beats.track_beats` of a file: a file shorter than
:data:`STREAM_MIN_S` is read whole (as before, no slower), a longer one through
:func:`file_onset_bands` and :func:`.beats.track_beats_from_onsets`. Memory: about 60 MB for the
blocks plus 8 bytes per frame per band (125 frames/s: 11 MB per band for 3 hours), instead of
about 1 GB per hour of music.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np

from .audio import AudioInfo, audio_info, load_audio, mono_blocks
from .beat_result import BeatResult
from .beats import LOW_BAND_HZ, ROBUST_COMPRESSION, check_params, track_beats, track_beats_from_onsets
from .errors import InvalidInputError
from .harmony import CHROMA_STEP, chroma_weights
from .mel import MelDb
from .onsets import (
    INTERNAL_SR,
    RESAMPLE_HALF_PERIODS,
    OnsetBands,
    band_bins,
    bin_frequencies,
    internal_rate,
    onset_bands,
    resample_factors,
    stft_sizes,
    to_internal_rate,
)
from .params import BeatParams

#: Seconds of audio decoded at a time.
BLOCK_S = 30.0
#: Files up to this long (s) are read whole: a song is fast that way, and its memory small.
STREAM_MIN_S = 600.0


def resampled_blocks(blocks: Iterator[np.ndarray], *, sr: float) -> Iterator[np.ndarray]:
    """The mono ``blocks`` at :func:`.onsets.internal_rate` (sr): their concatenation equals
    :func:`.onsets.to_internal_rate` of the whole signal to float tolerance.

    Each piece is resampled with ``pad`` input samples of its neighbours on both sides (more than
    the anti-aliasing filter's half length), and every piece starts on a multiple of the
    decimation factor, so each kept output sample sees the same inputs and filter phase as in
    one whole-signal pass.
    """
    up, down = resample_factors(sr)
    if up == down:
        yield from blocks
        return
    half_in = RESAMPLE_HALF_PERIODS * max(up, down) // up + 8  # filter half-length in input samples, rounded up
    pad = down * -(-half_in // down)  # a multiple of down
    buf, buf_start, done = np.zeros(0, np.float32), 0, 0  # buf[0] is input sample buf_start; done: emitted up to
    for block in blocks:
        buf = np.concatenate([buf, block])
        end = ((buf_start + buf.size - pad) // down) * down
        if end <= done:
            continue
        yield _piece(buf, buf_start, done, end + pad, sr=sr, pad=pad, n_out=(end - done) * up // down)
        done = end
        drop = done - pad - buf_start
        if drop > 0:
            buf, buf_start = buf[drop:], buf_start + drop
    last = _piece(buf, buf_start, done, buf_start + buf.size, sr=sr, pad=pad, n_out=None)
    if last.size:
        yield last


def _piece(buf, buf_start: int, first: int, stop: int, *, sr: float, pad: int, n_out: int | None) -> np.ndarray:
    """Resampled output of input samples ``first`` .. (``stop`` - pad, or the end), from ``first - pad``."""
    up, down = resample_factors(sr)
    start = max(first - pad, 0)
    y = to_internal_rate(buf[start - buf_start:stop - buf_start], sr=sr)
    skip = (first - start) * up // down
    return y[skip:] if n_out is None else y[skip:skip + n_out]


def file_onset_bands(info: AudioInfo, *, window_s: float, hop_s: float, bands_hz=(),
                     compression: float | None = None, peak: float | None = None,
                     block_s: float = BLOCK_S, progress: Callable[[float], None] | None = None,
                     chroma_weights=None, mel=None) -> OnsetBands:
    """:func:`.onsets.onset_bands` of the file's mono mix, computed block by block.

    Parameters
    ----------
    info : AudioInfo
        The file (:func:`.audio.audio_info`).
    window_s, hop_s, bands_hz, compression, chroma_weights, mel
        As :func:`.onsets.onset_bands` (the chroma of every frame: ``CHROMA_STEP`` 1).
    peak : float or None
        With ``compression``: the piece's peak at the internal rate (:func:`scan`); None = found here.
    block_s : float > 0
        Seconds of audio per block (memory, not the result, depends on it).
    progress : callable(float) or None
        The file's fraction decoded, 0..1, after each block.

    Returns
    -------
    OnsetBands
        Equal to the whole-file ``onset_bands`` to float tolerance, its chroma and mel onsets too.
    """
    if chroma_weights is not None and CHROMA_STEP != 1:
        raise NotImplementedError("file_onset_bands joins the blocks' chroma frame by frame (CHROMA_STEP 1)")
    n_window, n_hop = stft_sizes(window_s=window_s, hop_s=hop_s)
    if compression is not None and peak is None:
        peak = scan(info, block_s=block_s)[0]
    rate = internal_rate(info.sr)
    x_blocks = resampled_blocks(_counted(mono_blocks(info, block_frames=_frames_of(block_s, info.sr)), info, progress),
                                sr=info.sr)
    margin = -(-n_window // n_hop) + 2  # frames whose window or whose eq. (1) neighbours reach past a block
    step = max(int(block_s * rate) // n_hop, 4 * margin)  # frames per block
    pieces, chroma, mels, buf, buf_start, t0 = [], [], [], np.zeros(0, np.float32), 0, 0
    exhausted = False
    while not exhausted:
        need = (t0 + step + margin) * n_hop + n_window  # the samples the next block of frames reads
        while buf_start + buf.size < need:
            block = next(x_blocks, None)
            if block is None:
                exhausted = True
                break
            buf = np.concatenate([buf, block])
        ta = max(t0 - margin, 0)
        seg = buf[ta * n_hop - buf_start:need - buf_start]
        ob = onset_bands(seg, sr=rate, window_s=window_s, hop_s=hop_s, bands_hz=bands_hz,
                         compression=compression, peak=peak, chroma_weights=chroma_weights, mel=mel)
        t1 = ta + ob.band_onsets.shape[1] if exhausted else t0 + step
        pieces.append(ob.band_onsets[:, t0 - ta:t1 - ta])
        if ob.chroma is not None:
            chroma.append(ob.chroma[:, t0 - ta:t1 - ta])
        if ob.mel_onset is not None:
            mels.append(ob.mel_onset[t0 - ta:t1 - ta])
        t0 = t1
        drop = max(t0 - margin, 0) * n_hop - buf_start
        buf, buf_start = buf[drop:], buf_start + drop
    return OnsetBands(np.concatenate(pieces, axis=1), rate / n_hop, ob.bands_hz, n_window, n_hop,
                      np.concatenate(chroma, axis=1) if chroma else None, np.concatenate(mels) if mels else None)


def _frames_of(seconds: float, sr: float) -> int:
    return max(int(seconds * sr), 1)


def _counted(blocks: Iterator[np.ndarray], info: AudioInfo, progress) -> Iterator[np.ndarray]:
    """``blocks`` as they are, ``progress`` told the fraction of the file's frames read after each."""
    done = 0
    for block in blocks:
        done += block.shape[0]
        if progress is not None:
            progress(min(done / max(info.n_frames, 1), 1.0))
        yield block


def scan(info: AudioInfo, *, block_s: float = BLOCK_S,
         progress: Callable[[float], None] | None = None) -> tuple[float, bool]:
    """One pass over the file: ``(peak at the internal rate, any sample not zero)``; ``progress`` as
    :func:`file_onset_bands`.

    Raises
    ------
    InvalidInputError
        NaN/inf samples (as :func:`.beats.track_beats` says it: their number and the first index).
    """
    seen = {"sound": False, "n_bad": 0, "first_bad": None, "at": 0}

    def checked(blocks):
        for mono in blocks:
            finite = np.isfinite(mono)
            if not finite.all():
                bad = np.flatnonzero(~finite)
                if seen["first_bad"] is None:
                    seen["first_bad"] = seen["at"] + int(bad[0])
                seen["n_bad"] += bad.size
                mono = np.where(finite, mono, np.float32(0))  # only for the peak; the run is refused below
            seen["sound"] = seen["sound"] or bool(np.any(mono))
            seen["at"] += mono.size
            yield mono

    peak = 0.0
    blocks = _counted(mono_blocks(info, block_frames=_frames_of(block_s, info.sr)), info, progress)
    for x in resampled_blocks(checked(blocks), sr=info.sr):
        if x.size:
            peak = max(peak, float(x.max()), -float(x.min()))
    if seen["n_bad"]:
        raise InvalidInputError(f"samples hold {seen['n_bad']} NaN/inf values (first at index {seen['first_bad']})")
    return peak, seen["sound"]


def track_file_beats(path, *, params: BeatParams = BeatParams(), first_downbeat_s: float | None = None,
                     progress: Callable[[float], None] | None = None) -> BeatResult:
    """:func:`.beats.track_beats` of an audio file, in bounded memory for a long one.

    Raises
    ------
    AudioError
        The file cannot be read (:func:`.audio.audio_info`).
    InvalidInputError
        As :func:`.beats.track_beats`.
    """
    info = audio_info(path)
    if info.duration_s <= STREAM_MIN_S:
        samples, sr = load_audio(path)
        return track_beats(samples, sr=sr, params=params, progress=progress, first_downbeat_s=first_downbeat_s)
    check_params(params)
    robust = params.method == "robust"
    user = tuple(params.bands_hz or ())
    n_window, _ = stft_sizes(window_s=params.window_s, hop_s=params.hop_s)
    extra, warns = (), ()
    if robust and not user:
        extra, warns = _low_band(params, n_window)
    bands = (((0.0, INTERNAL_SR / 2.0),) if extra else user) + extra
    compression = ROBUST_COMPRESSION if robust else None
    # progress: the scan 0-30 %, D(t) 30-80 %, the tracking the rest (the panel's bar never goes backwards)
    peak, sound = scan(info, progress=_scaled(progress, 0.0, 0.3))
    if not sound:
        return BeatResult.empty(warnings=(*warns, "the audio is silent: no beat"), method=params.method)
    ob = file_onset_bands(info, window_s=params.window_s, hop_s=params.hop_s, bands_hz=bands,
                          compression=compression, peak=peak, progress=_scaled(progress, 0.3, 0.8),
                          chroma_weights=chroma_weights(bin_frequencies(n_window)) if robust else None,
                          mel=MelDb(bin_frequencies(n_window)) if extra else None)
    n_user = ob.band_onsets.shape[0] - len(extra)
    result = track_beats_from_onsets(ob.band_onsets[:n_user], onset_fps=ob.fps, params=params,
                                     low_onset=ob.band_onsets[n_user] if extra else None,
                                     first_downbeat_s=first_downbeat_s, chroma=ob.chroma, mel_onset=ob.mel_onset)
    if progress is not None:
        progress(1.0)
    return result if not warns else _with_warnings(result, warns)


def _scaled(progress, lo: float, hi: float):
    return None if progress is None else (lambda f: progress(lo + (hi - lo) * f))


def _low_band(params: BeatParams, n_window: int) -> tuple[tuple, tuple[str, ...]]:
    """The robust low band for windows of ``n_window`` samples, or none and the warning
    :func:`.beats.track_beats` gives."""
    try:
        band_bins((LOW_BAND_HZ,), bin_frequencies(n_window))
    except InvalidInputError:
        return (), (f"window_s={params.window_s:g} s is too short to resolve the low band "
                    f"{LOW_BAND_HZ[0]:g}-{LOW_BAND_HZ[1]:g} Hz (drums, bass): tracked without it",)
    return (LOW_BAND_HZ,), ()


def _with_warnings(result: BeatResult, warns: tuple[str, ...]) -> BeatResult:
    import dataclasses

    return dataclasses.replace(result, warnings=(*warns, *result.warnings))
