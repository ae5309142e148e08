"""Audio in: read a file through soundfile (whole, or in blocks of bounded size), mix to mono.

Pure numpy + soundfile; no Blender. Times are seconds, rates in Hz. A file is checked before
it is decoded (:func:`audio_info`): a rate below :data:`MIN_FILE_SR_HZ` is no music (a 21 kB
WAV at 1 Hz would decode to hours of noise at the internal 32 kHz).
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Iterator

import numpy as np

from .errors import AudioError, InvalidInputError

#: More channels than this means the array was probably passed as (channels, n).
MAX_CHANNELS = 64
#: Lowest sample rate of an audio file (Hz): telephone speech; music is recorded far above it.
MIN_FILE_SR_HZ = 8000


@dataclasses.dataclass(frozen=True)
class AudioInfo:
    """What a file holds before it is decoded: ``n_frames`` samples per channel at ``sr`` Hz."""

    path: str
    sr: int
    n_frames: int
    channels: int

    @property
    def duration_s(self) -> float:
        return self.n_frames / self.sr


def _soundfile(path: str):
    try:
        import soundfile
    except ImportError as exc:  # pragma: no cover - soundfile ships with the extension
        raise AudioError(f"cannot read {path!r}: the soundfile package is missing ({exc})") from exc
    return soundfile


def _first_line(exc: BaseException) -> str:
    return str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__


def audio_info(path) -> AudioInfo:
    """Check an audio file and say what it holds, without decoding it.

    Raises
    ------
    AudioError
        Missing, not a regular file, not decodable by libsndfile, or a rate below :data:`MIN_FILE_SR_HZ`.
    """
    path = os.fspath(path)
    if not os.path.exists(path):
        raise AudioError(f"audio file not found: {path!r}")
    if not os.path.isfile(path):
        raise AudioError(f"audio path is not a file: {path!r}")
    soundfile = _soundfile(path)
    try:
        info = soundfile.info(path)
    except Exception as exc:  # soundfile raises LibsndfileError / RuntimeError / TypeError
        raise AudioError(f"cannot read audio file {path!r}: {_first_line(exc)}") from exc
    if info.samplerate < MIN_FILE_SR_HZ:
        raise AudioError(f"audio file {path!r} has a sample rate of {info.samplerate} Hz, below "
                         f"{MIN_FILE_SR_HZ} Hz: it is no music recording (check the file's header)")
    return AudioInfo(path=path, sr=int(info.samplerate), n_frames=int(info.frames), channels=int(info.channels))


def mono_blocks(info: AudioInfo, *, block_frames: int) -> Iterator[np.ndarray]:
    """The file's samples mixed to mono (:func:`to_mono`), ``block_frames`` at a time, in order.

    Their concatenation equals ``to_mono(load_audio(path)[0])``: the same decoder, the same mix.

    Raises
    ------
    AudioError
        The file cannot be decoded (also part-way).
    """
    soundfile = _soundfile(info.path)
    try:
        with soundfile.SoundFile(info.path) as f:
            while True:
                block = f.read(block_frames, dtype="float32", always_2d=False)
                if block.shape[0] == 0:
                    return
                yield to_mono(block)
    except AudioError:
        raise
    except Exception as exc:
        raise AudioError(f"cannot read audio file {info.path!r}: {_first_line(exc)}") from exc


def load_audio(path) -> tuple[np.ndarray, int]:
    """Read an audio file (WAV, FLAC, OGG, MP3, whatever libsndfile reads).

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    samples : np.ndarray [shape=(n,) or (n, channels), dtype=float32]
        Samples in -1..1, channels as read.
    sr : int > 0
        Sample rate of the file (Hz).

    Raises
    ------
    AudioError
        The file is missing, is not a file, libsndfile cannot decode it, or its rate is below
        :data:`MIN_FILE_SR_HZ` (:func:`audio_info`).
    """
    path = audio_info(path).path
    soundfile = _soundfile(path)
    try:
        samples, sr = soundfile.read(path, dtype="float32", always_2d=False)
    except Exception as exc:  # soundfile raises LibsndfileError / RuntimeError / TypeError
        raise AudioError(f"cannot read audio file {path!r}: {_first_line(exc)}") from exc
    if samples.size == 0:
        raise AudioError(f"audio file {path!r} holds no samples")
    return np.ascontiguousarray(samples, dtype=np.float32), int(sr)


def to_mono(samples) -> np.ndarray:
    """Mix to one channel.

    Parameters
    ----------
    samples : array_like [shape=(n,) or (n, channels)]
        Signed integers are scaled to -1..1 by their type's range; unsigned integers
        (8-bit WAV) are centred on their mid-scale first (uint8: 128 -> 0, 0 -> -1,
        255 -> 127/128); floats are kept.

    Returns
    -------
    mono : np.ndarray [shape=(n,), dtype=float32]
        The mean over channels.

    Raises
    ------
    InvalidInputError
        Not numeric, more than two dimensions, or no samples.
    """
    x = np.asarray(samples)
    if x.dtype == bool or not (np.issubdtype(x.dtype, np.integer) or np.issubdtype(x.dtype, np.floating)):
        raise InvalidInputError(f"samples must be int or float numbers, got dtype {x.dtype}")
    if x.ndim not in (1, 2):
        raise InvalidInputError(f"samples must have shape (n,) or (n, channels), got shape {x.shape}")
    if x.size == 0:
        raise InvalidInputError(f"samples are empty (shape {x.shape})")
    if x.ndim == 2 and x.shape[1] > MAX_CHANNELS:
        raise InvalidInputError(f"samples of shape {x.shape} have more than {MAX_CHANNELS} channels: "
                                "pass (n, channels), not (channels, n)")
    if np.issubdtype(x.dtype, np.unsignedinteger):  # e.g. 8-bit WAV: 0..255, silence at 128
        mid = (int(np.iinfo(x.dtype).max) + 1) // 2
        x = x.astype(np.float32)
        x -= np.float32(mid)  # centred first, so silence is 0 (no DC offset)
        x *= np.float32(1.0 / mid)
    elif np.issubdtype(x.dtype, np.integer):
        info = np.iinfo(x.dtype)
        scale = np.float32(1.0 / max(abs(int(info.min)), int(info.max)))
        x = x.astype(np.float32) * scale
    if x.ndim == 2:
        if x.shape[1] == 1:
            x = x[:, 0]
        else:  # column by column: much faster than a mean over a short last axis
            mono = x[:, 0].astype(np.float32)
            for c in range(1, x.shape[1]):
                mono += x[:, c]
            mono *= np.float32(1.0 / x.shape[1])
            return mono
    return np.ascontiguousarray(x, dtype=np.float32)
