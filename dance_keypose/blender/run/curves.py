"""The analysis curves a run writes, on scene frames: D(t) of the music and the parts' speeds."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ...core.errors import SceneError
from ...run_result import Beats
from .. import read, timing, write
from .state import settings

#: Tooltip of each analysis curve (the F-curve's name -> what it shows).
CURVE_HELP = {
    "onset_D": "Onset component D(t) of the music (eq. 3), scaled to 0..1",
    "speed_hand_l": "Speed of the left hand relative to the body (m/s)",
    "speed_hand_r": "Speed of the right hand relative to the body (m/s)",
    "speed_foot_l": "Speed of the left foot (m/s)",
    "speed_foot_r": "Speed of the right foot (m/s)",
    "speed_cm": "Speed of the centre of mass (m/s)",
}


def onset_at_frames(scene, beats: Beats, frames: np.ndarray, fps: float) -> np.ndarray | None:
    """D(t) (eq. 3) at scene frames, the maximum over each frame's span, scaled to 0..1.

    Beats kept from the last run (reused or adjusted, no audio read) carry over its curve.
    """
    result = beats.result
    if result is None and beats.strip is not None:
        return write.analysis_curve_at(scene, settings(scene).analysis_object, "onset_D", frames)
    if result is None or beats.strip is None or not getattr(result, "onset_fps", 0):
        return None
    from scipy.ndimage import maximum_filter1d

    onset = np.asarray(result.onset, dtype=float)
    if onset.size == 0 or not np.max(onset) > 0:
        return None
    strip = read.find_sound_strip(scene, beats.strip)
    t_audio = np.asarray(timing.frame_to_audio_time(scene, strip, frames), dtype=float)
    span = max(1, int(round(result.onset_fps / fps)))  # onset frames per scene frame
    peak = maximum_filter1d(onset, size=span, mode="nearest")
    t_onset = np.arange(onset.size) / result.onset_fps
    return np.interp(t_audio, t_onset, peak, left=0.0, right=0.0) / float(np.max(onset))


def speed_curves(speeds: Mapping[str, np.ndarray], n_frames: int) -> dict[str, np.ndarray]:
    """``speed_<part>`` curves, one value per take frame (resampled when a part's differs)."""
    curves = {}
    for part, speed in speeds.items():
        speed = np.asarray(speed, dtype=float)
        if speed.size != n_frames:
            speed = np.interp(np.linspace(0, 1, n_frames), np.linspace(0, 1, speed.size), speed)
        curves[f"speed_{part}"] = speed
    return curves


def audio_t0_s(scene, beats: Beats | None, frame0: float) -> float | None:
    """The audio time that plays at scene frame ``frame0`` (None without a strip's audio times)."""
    if beats is None or beats.strip is None or beats.audio_s is None:
        return None
    try:
        strip = read.find_sound_strip(scene, beats.strip)
    except SceneError:
        return None
    return float(timing.frame_to_audio_time(scene, strip, frame0))
