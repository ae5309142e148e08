"""Checks of the key-pose detector's parameters and beats, with messages a user can act on."""

from __future__ import annotations

import numpy as np

from .candidates import COMPONENTS
from .errors import InvalidInputError
from .params import CM_FRAMES, MODE_TRAITS, STOP_MODES, THRESHOLDS, KeyPoseParams


def check_params(params: KeyPoseParams) -> None:
    """Raise :class:`InvalidInputError` naming the first out-of-range or mistyped field."""
    if params.mode in MODE_TRAITS and not MODE_TRAITS[params.mode].uses_stops:
        raise InvalidInputError("mode 'moves' cuts at changes of movement, not at stops: call "
                                "dance_keypose.core.detect.detect (or core.moves.detect_moves), not detect_key_poses")
    if params.mode not in STOP_MODES:
        raise InvalidInputError(f"mode must be one of {STOP_MODES}, got {params.mode!r}")
    if params.thresholds not in THRESHOLDS:
        raise InvalidInputError(f"thresholds must be one of {THRESHOLDS}, got {params.thresholds!r}")
    if params.cm_frame not in CM_FRAMES:
        raise InvalidInputError(f"cm_frame must be one of {CM_FRAMES}, got {params.cm_frame!r}")
    for name in ("sigma_s", "min_speed_mps", "max_speed_mps", "foot_length_m", "window_fraction",
                 "coincidence_window_s"):
        value = getattr(params, name)
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise InvalidInputError(f"KeyPoseParams.{name} must be a number, got {value!r}")
    mp = params.min_components
    if isinstance(mp, bool) or not isinstance(mp, (int, np.integer)):
        raise InvalidInputError(f"KeyPoseParams.min_components must be a whole number of moving components "
                                f"(1..{len(COMPONENTS)}: {', '.join(COMPONENTS)}), got {mp!r}")
    checks = (
        ("sigma_s", params.sigma_s, params.sigma_s >= 0),
        ("min_speed_mps", params.min_speed_mps, params.min_speed_mps > 0),
        ("max_speed_mps", params.max_speed_mps, params.max_speed_mps > 0),
        ("foot_length_m", params.foot_length_m, params.foot_length_m >= 0),
        ("window_fraction", params.window_fraction, 0 < params.window_fraction <= 0.5),
        ("coincidence_window_s", params.coincidence_window_s, params.coincidence_window_s > 0),
        ("min_components", mp, 1 <= mp <= len(COMPONENTS)),
    )
    for name, value, ok in checks:
        if not (np.isfinite(value) and ok):
            extra = f" (moving components: {', '.join(COMPONENTS)})" if name == "min_components" else ""
            raise InvalidInputError(f"KeyPoseParams.{name} is out of range: {value!r}{extra}")
    if params.max_speed_mps <= params.min_speed_mps:
        raise InvalidInputError(
            f"KeyPoseParams.max_speed_mps ({params.max_speed_mps}) must exceed min_speed_mps "
            f"({params.min_speed_mps}): a stop is a minimum below the low threshold between maxima above the high one")


def check_beats(beat_times_s) -> np.ndarray:
    """Beat times as a 1-D float array (s), finite and strictly increasing, or :class:`InvalidInputError`."""
    try:
        beats = np.asarray(beat_times_s, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidInputError(f"beat_times_s must be a 1-D array of seconds, got {beat_times_s!r:.80}") from None
    if beats.ndim != 1:
        raise InvalidInputError(f"beat_times_s must be 1-D (n_beats,), got shape {beats.shape}")
    if not np.all(np.isfinite(beats)):
        raise InvalidInputError("beat_times_s contains NaN or inf")
    if beats.size > 1 and np.any(np.diff(beats) <= 0):
        raise InvalidInputError("beat_times_s must be strictly increasing")
    return beats
