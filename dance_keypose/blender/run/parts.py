"""Pieces shared by the beats-only run (:mod:`.runs`) and the key-pose run (:mod:`.key_pose_run`): the
core's options of a run, the source's warnings, the names of what is written."""

from __future__ import annotations

from ...core import beat_grid
from ...core.errors import DanceKeyposeError, InvalidInputError
from ...run_options import RunOptions
from ...run_result import Beats, RunResult, TakeClock
from .. import write
from .beats import read_source


def given(source) -> Beats | None:
    """The beats a source hands in (markers, a file), or None (the audio: tracked by the analysis)."""
    return None if source is None else source.beats


def marked(warnings: list[str], options: RunOptions) -> list[str]:
    """The source's warnings, without those asking to mark the first downbeat once the user has
    (``--first-downbeat``; the analysis drops its own)."""
    return list(warnings if options.first_downbeat is None else beat_grid.without_downbeat_hint(warnings))


def source_warnings(source) -> tuple:
    return () if source is None or source.beats is None else tuple(source.beats.warnings)


def fetch_source(scene, options: RunOptions, clock: TakeClock, warnings: list[str], progress):
    """The beats' source of ``options``; for a mode that does not use the music, None (and a warning)
    when it fails."""
    from ...core.params import mode_traits

    if mode_traits(options.keypose.mode).uses_music:
        return read_source(scene, options, clock, progress)
    try:
        return read_source(scene, options, clock, progress)
    except DanceKeyposeError as err:
        warnings.append(f"mode {options.keypose.mode!r} does not use the music; beats not reported: {err}")
        return None


def key_pose_specs(result: RunResult) -> list:
    """What to write per key pose: number, frame, segment (the one it ends), label and its count,
    and the frame of the pose held there (where its asset is sampled).

    The label is the segment the key pose ends in the stop modes and the move it starts in
    ``moves`` (:meth:`RunResult.key_pose_labels`).
    """
    counts = dict(result.labels.counts) if result.labels is not None else {}
    labels = result.key_pose_labels()
    return [write.KeyPoseSpec(number=n + 1, frame=int(frame), segment=segment, label=label,
                              label_count=int(counts.get(label, 0)) if label else 0, pose_frame=int(held))
            for n, (frame, segment, label, held) in enumerate(zip(result.key_pose_frames(), result.key_pose_segments(),
                                                                  labels, result.key_pose_pose_frames()))]


def beat_names(beats: Beats, options: RunOptions) -> list[str]:
    """Our beat markers' names in the style ``options.beat_names`` asks for (:mod:`..write.beat_markers`)."""
    return write.beat_marker_names(beats.frames.size, counts=beats.counts(), bars=beats.bars(), meter=beats.meter,
                                   style=options.beat_names)


def check_names(options: RunOptions) -> None:
    """The beat-marker style named by ``options`` is known (else nothing is run)."""
    from ...run_options import BEAT_NAMES

    if options.beat_names not in BEAT_NAMES:
        raise InvalidInputError(f"beat names must be one of {BEAT_NAMES}, got {options.beat_names!r}")


def take_name(armature) -> str:
    ad = armature.animation_data
    if ad is not None and ad.action is not None:
        return ad.action.name
    return armature.name
