"""Sound strip -> the music: which scene and strip hold it, and its samples (read as Blender plays them).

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
    """Samples of a sound strip's sound.

    Attributes
    ----------
    samples : np.ndarray [shape=(n, channels), dtype=float32]
        The whole sound file (time 0 = its first sample).
    sr : int
        Sample rate (Hz).
    path : str
        Absolute file path, or ``"<packed>name"`` for packed sounds.
    audible_s : (float, float)
        Audio times (s) that the strip makes heard (trims applied).
    """

    samples: np.ndarray
    sr: int
    path: str
    audible_s: tuple[float, float]


def _decode_aud(path: str) -> tuple[np.ndarray, int]:
    import aud

    sound = aud.Sound(path)
    data = np.asarray(sound.data(), dtype=np.float32)
    return data.reshape(data.shape[0], -1), int(sound.specs[0])


def read_strip_audio(scene, strip) -> StripAudio:
    """Decode a sound strip's sound (file or packed) with soundfile, Blender's ``aud`` as fallback.

    Raises
    ------
    AudioError
        No sound, missing file, or undecodable data; the message names the file.
    """
    import soundfile as sf

    sound = getattr(strip, "sound", None)
    if sound is None:
        raise AudioError(f"strip {strip.name!r} has no sound data")
    packed = sound.packed_file
    if packed is not None:
        data = bytes(packed.data)
        label = f"<packed>{sound.name}"
        try:
            samples, sr = sf.read(io.BytesIO(data), dtype="float32", always_2d=True)
        except Exception as err:  # libsndfile cannot read it: hand a temporary file to aud
            suffix = os.path.splitext(sound.filepath)[1] or ".bin"
            with tempfile.TemporaryDirectory(prefix="dkp-sound-") as tmp:
                tmp_path = os.path.join(tmp, "sound" + suffix)
                with open(tmp_path, "wb") as fh:
                    fh.write(data)
                try:
                    samples, sr = _decode_aud(tmp_path)
                except Exception as err2:
                    raise AudioError(f"cannot decode the packed sound {sound.name!r} of strip "
                                     f"{strip.name!r}: {err}; aud: {err2}") from err2
    else:
        label = bpy.path.abspath(sound.filepath, library=sound.library)
        if not os.path.isfile(label):
            raise AudioError(f"sound file of strip {strip.name!r} is missing: {label!r}")
        try:
            samples, sr = sf.read(label, dtype="float32", always_2d=True)
        except Exception as err:
            try:
                samples, sr = _decode_aud(label)
            except Exception as err2:
                raise AudioError(f"cannot decode {label!r} (strip {strip.name!r}): {err}; aud: {err2}") from err2
    if samples.size == 0:
        raise AudioError(f"sound of strip {strip.name!r} ({label}) has no samples")
    duration_s = samples.shape[0] / sr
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
    audible = timing.audible_time_range_s(scene, strip, duration_s=duration_s)
    return StripAudio(samples=np.ascontiguousarray(samples, dtype=np.float32), sr=int(sr), path=label,
                      audible_s=audible)
