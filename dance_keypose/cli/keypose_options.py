"""The options of ``detect`` and ``analyse`` about the key poses (paper §3) and the dancer's check of the beat
grid: defined once, read from :class:`~dance_keypose.core.params.KeyPoseParams` and
:class:`~dance_keypose.run_options.RunOptions` (``jobs.options_from_args`` turns them into a RunOptions).
"""

from __future__ import annotations

from ..core.params import CM_FRAMES, MODES, THRESHOLDS, KeyPoseParams
from ..run_options import BEAT_CHECKS, RunOptions
from . import validators as v

_KEY = KeyPoseParams()
_RUN = RunOptions()


def add_beat_check_option(group) -> None:
    """``--beat-check`` on a parser or an argument group."""
    group.add_argument("--beat-check", choices=BEAT_CHECKS, default=_RUN.beat_check,
                        help="modes on beats (paper, no_cm, moves): 'motion' checks the music's beat grid against "
                             "the dancer's own tempo and phase (stops; steps in moves) and corrects it (twice/half "
                             "the tempo, half a beat off; the report's beat_check says what and why), 'none' keeps "
                             "the grid (default: %(default)s)")


def add_keypose_options(group) -> None:
    """``--mode``, ``--thresholds``, the stop thresholds and the smoothing on a parser or an argument group."""
    group.add_argument("--mode", choices=MODES, default=_KEY.mode,
                       help="full method or one of the §4.2 comparisons (default: %(default)s)")
    group.add_argument("--thresholds", choices=THRESHOLDS, default=None,
                       help="stop thresholds from each part's own speed peaks in the take, or the absolute "
                            f"m/s below (default: {_KEY.thresholds}; absolute when any of them is given)")
    group.add_argument("--cm-frame", choices=CM_FRAMES, default=_KEY.cm_frame,
                       help="centre of mass relative to the dancer's path, or in world space as the paper "
                            "(default: %(default)s)")
    group.add_argument("--min-speed", type=v.POSITIVE_SPEED, default=None, metavar="M_PER_S",
                       help=v.ranged_help(f"absolute: a stop's speed minimum must be below this, m/s, below "
                                          f"--max-speed (default: {_KEY.min_speed_mps})", v.POSITIVE_SPEED))
    group.add_argument("--max-speed", type=v.POSITIVE_SPEED, default=None, metavar="M_PER_S",
                       help=v.ranged_help(f"absolute: speed maximum required between two stops, m/s "
                                          f"(default: {_KEY.max_speed_mps})", v.POSITIVE_SPEED))
    group.add_argument("--foot-length", type=v.NON_NEGATIVE_METRES, default=None, metavar="M",
                       help=v.ranged_help(f"absolute: distance a foot must travel between two stops, m "
                                          f"(default: {_KEY.foot_length_m})", v.NON_NEGATIVE_METRES))
    group.add_argument("--sigma", type=v.NON_NEGATIVE_SECONDS, default=_KEY.sigma_s, metavar="S",
                       help=v.ranged_help("Gaussian smoothing of positions and speeds, s (0 = none; raised "
                                          "for noisy capture)", v.NON_NEGATIVE_SECONDS))
    group.add_argument("--window", type=v.BEAT_FRACTION, default=_KEY.window_fraction, metavar="BEAT_FRACTION",
                       help=v.ranged_help("half-width of the window around each beat, fraction of the beat "
                                          "interval", v.BEAT_FRACTION))
    group.add_argument("--coincidence-window", type=v.POSITIVE_SECONDS, default=_KEY.coincidence_window_s,
                       metavar="S", help=v.ranged_help("no_music/speed_only: candidates must coincide within "
                                                       "this, s", v.POSITIVE_SECONDS))
    group.add_argument("--min-components", type=v.MIN_COMPONENTS, default=_KEY.min_components, metavar="N",
                       help=v.ranged_help("moving components (left hand, right hand, feet) that must stop "
                                          "with the CM", v.MIN_COMPONENTS))
