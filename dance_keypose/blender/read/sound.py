"""Sound strip -> the music: which scene and strip hold it, and where its samples are (as Blender plays them).

A sound file is only checked here (:func:`read_strip_audio`); the run tracks it block by block, so its
memory does not grow with the music. A packed sound is decoded whole (its bytes are in memory anyway).

Blender 5.x keeps the edit in a separate Sequencer Scene (``context.sequencer_scene``): when the
armature's scene has no sound strip, the music is looked for there; the panel's *Music Scene*
(``Scene.dance_keypose.sound_scene``) names the scene when several hold music.
"""

from __future__ import annotations

import io
import os
import tempfile
from dataclasses import dataclass

import bpy
import numpy as np

from ...core.errors import AudioError, SceneError
from .. import timing


def music_scene(scene):
    """The scene whose sequencer holds the music of ``scene``'s take.

    The panel's *Music Scene* when set; else ``scene`` itself when it has a sound strip; else Blender
    5.x's Sequencer Scene (``context.sequencer_scene``) when that one has; else ``scene``.
    """
    chosen = getattr(getattr(scene, "dance_keypose", None), "sound_scene", None)
    if chosen is not None:
        return chosen
    if timing.sound_strips(scene):
        return scene
    other = getattr(bpy.context, "sequencer_scene", None)
    if other is not None and other != scene and timing.sound_strips(other):
        return other
    return scene


def music_strips(scene) -> list:
    """Every sound strip of :func:`music_scene` (inside meta strips too)."""
    return timing.sound_strips(music_scene(scene))


def scenes_with_music() -> list:
    """The scenes that hold a sound strip (the panel offers a *Music Scene* picker when several do)."""
    return [s for s in bpy.data.scenes if timing.sound_strips(s)]


def find_sound_strip(scene, name: str | None = None):
    """The sound strip holding the music.

    Parameters
    ----------
    scene : bpy.types.Scene
        The take's scene; the strips are those of :func:`music_scene`.
    name : str, optional
        Strip name. None = the only unmuted sound strip; unmuted Split pieces of one music
        (same sound and timing, :func:`timing.same_music`) count as one, the earliest returned.
        Strips inside meta strips count; a muted meta or channel mutes its strips.

    Raises
    ------
    SceneError
        None, several, or only muted sound strips; the message names them.
    """
    scene = music_scene(scene)
    strips = timing.sound_strips(scene)
    listed = ", ".join(f"{s.name!r}{' (muted)' if timing.strip_muted(s) else ''}" for s in strips)
    if name:
        for s in strips:
            if s.name == name:
                return s
        raise SceneError(f"scene {scene.name!r} has no sound strip {name!r}; sound strips: {listed or '(none)'}")
    if not strips:
        raise SceneError(f"scene {scene.name!r} has no sound strip; add the music in the Video Sequencer "
                         f"(Add > Sound) or give an audio file")
    unmuted = [s for s in strips if not timing.strip_muted(s)]
    if not unmuted:
        raise SceneError(f"every sound strip of scene {scene.name!r} is muted: {listed}; unmute the music "
                         f"or choose a strip by name")
    if all(timing.same_music(s, unmuted[0]) for s in unmuted[1:]):
        # one music cut into pieces (Split): the earliest piece stands for all of them
        return min(unmuted, key=lambda s: int(timing.strip_value(s, "frame_final_start")))
    raise SceneError(f"scene {scene.name!r} has several unmuted sound strips: "
                     f"{', '.join(repr(s.name) for s in unmuted)}; choose one by name (sound strip "
                     f"setting) or mute the others")


@dataclass(frozen=True)
class StripAudio:
    """A sound strip's sound, checked and ready to track.

    Attributes
    ----------
    sr : int
        Sample rate (Hz).
    path : str
        Absolute file path, or ``"<packed>name"`` for packed sounds.
    audible_s : (float, float)
        Audio times (s) that the strip makes heard (trims applied).
    file : str or None
        The file as libsndfile reads it: nothing of it is decoded here, the run tracks it block by block
        (:func:`dance_keypose.core.onset_blocks.track_file_beats`: memory bounded by the block, not the
        music's length). None when ``data`` holds the samples.
    data : np.ndarray [shape=(n, channels), dtype=float32] or None
        The whole sound, decoded here (time 0 = its first sample): a packed sound, or a file only
        Blender's ``aud`` decodes.
    """

    sr: int
    path: str
    audible_s: tuple[float, float]
    file: str | None = None
    data: np.ndarray | None = None

    @property
    def samples(self) -> np.ndarray:
        """The whole sound [shape=(n, channels), dtype=float32]: ``data``, else ``file`` decoded whole now, on
        every access (figures, tests; the run itself never reads it whole)."""
        if self.data is not None:
            return self.data
        import soundfile as sf

        return sf.read(self.file, dtype="float32", always_2d=True)[0]


def decode_aud(path: str) -> tuple[np.ndarray, int]:
    """``(samples (n, channels) float32, rate)`` of a file decoded whole by Blender's ``aud``.

    Raises
    ------
    Exception
        ``aud.error`` when no reader of aud's takes the file. Its ``specs`` are asked first: that opens a
        reader and raises in Python, where ``data()`` on a file no reader takes ends the whole process on
        Blender 4.5 (an uncaught ``aud::FileException``)."""
    import aud

    sound = aud.Sound(path)
    rate = int(sound.specs[0])
    data = np.asarray(sound.data(), dtype=np.float32)
    return data.reshape(data.shape[0], -1), rate


def _packed_samples(sound, strip) -> tuple[np.ndarray, int]:
    """A packed sound decoded whole: its bytes are in memory already (the .blend holds them) and a path is
    what the block-wise tracker reads, so it is not streamed; soundfile first, ``aud`` on a temporary file."""
    import soundfile as sf

    data = bytes(sound.packed_file.data)
    try:
        return sf.read(io.BytesIO(data), dtype="float32", always_2d=True)
    except Exception as err:  # libsndfile cannot read it: hand a temporary file to aud
        suffix = os.path.splitext(sound.filepath)[1] or ".bin"
        with tempfile.TemporaryDirectory(prefix="dkp-sound-") as tmp:
            tmp_path = os.path.join(tmp, "sound" + suffix)
            with open(tmp_path, "wb") as fh:
                fh.write(data)
            try:
                return decode_aud(tmp_path)
            except Exception as err2:
                raise AudioError(f"cannot decode the packed sound {sound.name!r} of strip "
                                 f"{strip.name!r}: {err}; aud: {err2}") from err2


def _file_sound(path: str, strip) -> tuple[str | None, np.ndarray | None, int, int]:
    """``(file, data, sr, n_frames)`` of a sound file: libsndfile's header only (the file is streamed later),
    else the whole sound decoded by ``aud`` (it has no block reading: ``file`` None)."""
    import soundfile as sf

    try:
        info = sf.info(path)
        return path, None, int(info.samplerate), int(info.frames)
    except Exception as err:
        try:
            samples, sr = decode_aud(path)
        except Exception as err2:
            raise AudioError(f"cannot decode {path!r} (strip {strip.name!r}): {err}; aud: {err2}") from err2
        return None, samples, sr, samples.shape[0]


def read_strip_audio(scene, strip) -> StripAudio:
    """Check a sound strip's sound (file or packed) and say where its samples are: a file libsndfile reads is
    not decoded here (:attr:`StripAudio.file`); a packed sound, or a file only Blender's ``aud`` decodes,
    is decoded whole (:attr:`StripAudio.data`).

    Raises
    ------
    AudioError
        No sound, missing file, undecodable data, no samples, a sample rate below
        :data:`dance_keypose.core.audio.MIN_FILE_SR_HZ`, a retimed strip; the message names the file.
    """
    from ...core.audio import MIN_FILE_SR_HZ  # (not at registration: tests/ui/test_startup.py)

    sound = getattr(strip, "sound", None)
    if sound is None:
        raise AudioError(f"strip {strip.name!r} has no sound data")
    if sound.packed_file is not None:
        label, file = f"<packed>{sound.name}", None
        data, sr = _packed_samples(sound, strip)
        n_frames = data.shape[0]
    else:
        label = bpy.path.abspath(sound.filepath, library=sound.library)
        if not os.path.isfile(label):
            raise AudioError(f"sound file of strip {strip.name!r} is missing: {label!r}")
        file, data, sr, n_frames = _file_sound(label, strip)
    if n_frames == 0 or (data is not None and data.size == 0):
        raise AudioError(f"sound of strip {strip.name!r} ({label}) has no samples")
    if sr < MIN_FILE_SR_HZ:  # as the beats command refuses such a file (core.audio.audio_info)
        raise AudioError(f"sound of strip {strip.name!r} ({label}) has a sample rate of {sr} Hz, below "
                         f"{MIN_FILE_SR_HZ} Hz: it is no music recording (check the file's header)")
    duration_s = n_frames / sr
    _check_not_retimed(scene, strip, duration_s)
    audible = timing.audible_time_range_s(scene, strip, duration_s=duration_s)
    return StripAudio(sr=int(sr), path=label, audible_s=audible, file=file,
                      data=None if data is None else np.ascontiguousarray(data, dtype=np.float32))


def _check_not_retimed(scene, strip, duration_s: float) -> None:
    retiming = getattr(strip, "retiming_keys", ())
    content_frames = float(timing.strip_value(strip, "frame_duration"))
    # more than the two end keys = a speed change inside the strip, whatever its total length
    if len(retiming) > 2:
        how = f"{len(retiming)} retiming keys change its speed"
    elif len(retiming) and abs(content_frames - duration_s * timing.fps_eff(scene)) > 1.0:
        how = f"it plays {content_frames:.0f} frames of a {duration_s:.2f} s sound"
    else:
        how = ""
    if how:
        raise AudioError(f"strip {strip.name!r} is retimed ({how}): audio time cannot be mapped to "
                         f"frames; reset its retiming (Strip > Retiming > Reset) or use the original file")
