"""Defaults of every stage, in one place.

The operators' properties, the command-line options and the core functions
all read their defaults from these frozen dataclasses; a test checks they
agree. Times are seconds, speeds metres per second, lengths metres.
"""

from __future__ import annotations

from dataclasses import dataclass

#: Modes of the paper's comparisons (§4.2). ``paper`` is the full method.
#: The stop modes (:func:`dance_keypose.core.keyposes.detect_key_poses`); ``moves`` is
#: :func:`dance_keypose.core.moves.detect_moves`, and :func:`dance_keypose.core.detect.detect` runs either.
STOP_MODES = ("paper", "speed_only", "no_cm", "no_music")
MODES = (*STOP_MODES, "moves")


@dataclass(frozen=True)
class ModeTraits:
    """What a mode means, so that no layer tests the mode's name (``mode == "moves"``).

    uses_music : the mode needs beats (it cannot run without them)
    uses_stops : key poses are beats where the body stops (the stop modes), not move boundaries
    uses_cm : the centre of mass is one of the parts tested
    writes_moves : segments are moves that *start* at each boundary (mode ``moves``), not primitive
        motions that *end* at a key pose
    """

    uses_music: bool
    uses_stops: bool
    uses_cm: bool
    writes_moves: bool


#: The one table of mode traits (paper §4.2: speed only, no CM, no music; ``moves`` for dances that never stop).
MODE_TRAITS: dict[str, ModeTraits] = {
    "paper": ModeTraits(uses_music=True, uses_stops=True, uses_cm=True, writes_moves=False),
    "speed_only": ModeTraits(uses_music=False, uses_stops=True, uses_cm=False, writes_moves=False),
    "no_cm": ModeTraits(uses_music=True, uses_stops=True, uses_cm=False, writes_moves=False),
    "no_music": ModeTraits(uses_music=False, uses_stops=True, uses_cm=True, writes_moves=False),
    "moves": ModeTraits(uses_music=True, uses_stops=False, uses_cm=True, writes_moves=True),
}
assert tuple(MODE_TRAITS) == MODES


def mode_traits(mode: str) -> ModeTraits:
    """The :class:`ModeTraits` of ``mode``; :class:`KeyError` naming the modes for an unknown one."""
    try:
        return MODE_TRAITS[mode]
    except KeyError:
        raise KeyError(f"mode must be one of {MODES}, got {mode!r}") from None


#: Beat-tracker methods (:mod:`dance_keypose.core.beats`): the paper's as printed, or the robust default.
BEAT_METHODS = ("paper", "robust")
#: Tempo range any user setting must stay inside (BPM): the panel's fields, the CLI and the core.
TEMPO_LIMITS_BPM = (20.0, 400.0)
#: Beats per bar a user may force (the panel's field, ``--meter``, the core).
METER_LIMITS = (2, 12)

#: Where the stop thresholds come from (``KeyPoseParams.thresholds``): the take's own speed peaks,
#: or the paper's absolute m/s.
THRESHOLDS = ("take", "absolute")
#: Frames of the centre of mass (``KeyPoseParams.cm_frame``): relative to the dancer's path, or world.
CM_FRAMES = ("path", "world")

#: Roles every take must provide (waist centre, the hips for the waist axis, the end effectors).
REQUIRED_ROLES = ("waist", "hip_l", "hip_r", "hand_l", "hand_r", "foot_l", "foot_r")
#: Optional roles that refine the centre-of-mass estimate.
CM_ROLES = ("head", "neck", "chest", "shoulder_l", "shoulder_r", "elbow_l", "elbow_r",
            "knee_l", "knee_r", "toe_l", "toe_r")
ALL_ROLES = REQUIRED_ROLES + CM_ROLES

#: Body parts tested at every beat (§3.1).
PARTS = ("hand_l", "hand_r", "foot_l", "foot_r", "cm")


@dataclass(frozen=True)
class BeatParams:
    """Parameters of the beat tracker (paper §2).

    The paper's STFT is 1024 samples with a 256-sample hop at 32 kHz; here it
    is in seconds so it holds at any sample rate.
    """

    window_s: float = 1024 / 32000  # 32 ms Gaussian window (paper §4.1)
    hop_s: float = 256 / 32000  # 8 ms hop (paper §4.1)
    #: Frequency bands in Hz, ``((lo, hi), ...)``; empty = one band over the whole spectrum (eq. 3).
    bands_hz: tuple[tuple[float, float], ...] = ()
    tempo_min_bpm: float = 50.0
    tempo_max_bpm: float = 220.0
    #: Optional tempo hint; the interval search prefers tempi near it.
    tempo_hint_bpm: float | None = None
    #: Half-width of the §2.4 search window around previous beat + interval, as a fraction of the interval.
    search_fraction: float = 0.15
    #: ``"robust"`` (default: compressed power, tempo prior, path choice) or ``"paper"`` (as printed).
    method: str = "robust"
    #: Beats per bar (2 .. 12) forced by the user; None = from the music (:mod:`dance_keypose.core.meter`).
    meter: int | None = None


@dataclass(frozen=True)
class KeyPoseParams:
    """Parameters of the key-pose detector (paper §3)."""

    mode: str = "paper"
    #: Where the stop thresholds come from: ``"take"`` (each part's own speed peaks in this take,
    #: :mod:`dance_keypose.core.thresholds`) or ``"absolute"`` (the m/s below, as the paper).
    thresholds: str = "take"
    #: Frame of the centre of mass: ``"path"`` (relative to the dancer's slow drift across the
    #: floor, so a travelling dancer's hold is a stop) or ``"world"`` (the paper's, §3.2.1).
    cm_frame: str = "path"
    sigma_s: float = 0.05  # least Gaussian smoothing of positions/speeds (§3.2.1); raised on noisy roles
    min_speed_mps: float = 0.25  # absolute: a stop candidate's speed minimum must be below this (§3.2.2, 1)
    max_speed_mps: float = 0.6  # absolute: speed maximum required between two candidates (§3.2.2, 2)
    foot_length_m: float = 0.08  # absolute: distance a foot must move between rise and decay (§3.2.2)
    #: Half-width of the window around each beat, as a fraction of the beat interval (§3.2.3).
    window_fraction: float = 0.25
    #: ``no_music`` / ``speed_only``: candidates of the required parts must coincide within this.
    coincidence_window_s: float = 0.15
    #: Moving components (left hand, right hand, feet) that must stop with the CM (§3.2.3), 1..3.
    min_components: int = 2
