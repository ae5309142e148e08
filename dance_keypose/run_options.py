"""What one "Detect Key Poses" run is asked to do, shared by the operators and the command line.

Pure Python (no Blender import): the panel's properties, the bpy-module CLI and
``blender --command`` all build a :class:`RunOptions` and hand it to
``dance_keypose.blender.run``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .core.params import BeatParams, KeyPoseParams

#: Where the beats come from: the sound strip's audio, the user's timeline markers, or a file of times.
BEAT_SOURCES = ("audio", "markers", "file")
#: How beat markers are named: ``count`` (``dkp 12.1``, bar and beat), ``downbeats`` (only the downbeats
#: named, the other beats' markers unnamed), ``plain`` (``dkp_beat_001``, as before issue 11).
BEAT_NAMES = ("count", "downbeats", "plain")
#: The dancer checks the music's beat grid (``motion``) in the modes of Detect Key Poses on beats (the music
#: modes and ``moves``), or not (``none``).
BEAT_CHECKS = ("motion", "none")


@dataclass(frozen=True)
class RunOptions:
    """One run's request. Every field has the default the UI and the CLI show."""

    armature: str | None = None  # object name; None = the active object
    sound_strip: str | None = None  # strip name; None = the only unmuted sound strip
    beat_source: str = "audio"  # one of BEAT_SOURCES
    beat_file: str | None = None  # with beat_source == "file": one time (s) per line, or `beats --json`
    beat_marker_glob: str = "*"  # with beat_source == "markers": fnmatch pattern over marker names
    bones: tuple[tuple[str, str], ...] = ()  # role -> bone overrides, e.g. (("hand_l", "LeftHand"),)
    frame_range: tuple[int, int] | None = None  # inclusive scene frames; None = the whole take
    beat: BeatParams = field(default_factory=BeatParams)
    keypose: KeyPoseParams = field(default_factory=KeyPoseParams)
    #: Also add the segments as clips: one NLA strip each (the take's Action over the segment's
    #: frames, named with its label) on a new muted NLA track of the armature.
    write_clips: bool = False
    beat_names: str = "count"  # one of BEAT_NAMES: how beat markers are named
    beat_check: str = "motion"  # one of BEAT_CHECKS: the dancer's check of the beat grid (modes on beats)
    #: A downbeat the user marks: "120" (scene frame) or "4.5s" (music time); the counts are renumbered
    #: from the beat nearest it (core.meter.parse_downbeat). None: the counts found.
    first_downbeat: str | None = None
    #: A move vocabulary file (JSON, core/vocabulary.py): read (made when absent), the labels named after
    #: its entries, written back with the figures it had not seen. None: the take's own labels.
    vocabulary: str | None = None


def analysis_options(options: RunOptions, clock):
    """The core's :class:`~dance_keypose.core.analyse.AnalysisOptions` of a run on ``clock`` (a
    :class:`~dance_keypose.run_result.TakeClock`): the Blender runs' and the command line's ``analyse``."""
    from .core.analyse import AnalysisOptions, Downbeat
    from .core.meter import parse_downbeat

    down = None
    if options.first_downbeat is not None:
        unit, value = parse_downbeat(options.first_downbeat)
        down = Downbeat(on="times", at=float(clock.seconds(value)), text=options.first_downbeat) if unit == "frame" \
            else Downbeat(on="audio", at=value, text=options.first_downbeat)
    return AnalysisOptions(keypose=options.keypose, beat=options.beat, check=options.beat_check, first_downbeat=down,
                           within_take=options.frame_range is not None, frame0=clock.frame0)
