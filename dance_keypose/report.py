"""The run's JSON report: ONE function turns a :class:`~dance_keypose.run_result.RunResult` into it.

The document (schema 2, issue 10; schema 1 was issue 5's)::

    {"schema": 2, "scene", "armature", "fps", "mode", "params", "bones", "tempo_bpm",
     "meter", "meter_confidence", "beat_check",
     "beats": [{"frame", "audio_s", "strength", "marker", "key_pose", "stopped", "bar", "beat_in_bar"
                [, "reason"]}],
     "key_poses": [{"frame", "segment", "asset", "label", "pose_frame", "pose_s"}],
     "segments": [{"frames", "label", "similar_to", "distance" [, "parts"] [, "vocabulary"]}], "label_counts",
     "warnings" [, "vocabulary"]}

``segments[i].frames`` is the inclusive scene-frame range (schema 1's ``[start, end]`` pair),
``label`` the primitive motion it is (``"A"``, ``"B"``, ...: segments alike share one; None when
the run has no labels), ``similar_to`` the index of the nearest other segment and ``distance``
how far it is (``core.labels``); a compound (``"A+B"``: moves danced without a boundary between
them) has ``parts``, ``[{"frames", "label"}]`` of each move in order, on scene frames, covering
the segment's. ``label_counts``: label -> how many segments carry it. With a move vocabulary
(``RunOptions.vocabulary``) the labels are its entries' names, each move segment's ``vocabulary`` is
``{entry, distance, mirrored}`` and the top-level ``vocabulary`` ``{file, entries, added, segments_matched,
segments_added}`` (:class:`~dance_keypose.core.vocabulary.FileUse`: the entries it has now, those this take
added, its segments matched to an entry met before vs of a figure it added). A key
pose's ``label`` is the segment it ends in the stop modes (its ``segment``), the move it starts
in mode ``moves`` (the next segment). A key pose's ``frame`` is its beat's (its marker, the end of
its segment); ``pose_frame`` is where the pose held there is (its asset's pose: the stillest instant
of the beat's window, ``core.pose_times``), ``pose_s`` that instant in seconds from the take's first
frame, as the core found it (schema 2 still: added fields). ``beats[i].reason`` (mode ``moves`` only) is the core's
reason: novelty, dip depth, bar position and score. Schema-1 readers:
``core.labels.schema2_segments`` turns either layout's ``segments`` into schema-2 objects.

Each beat's ``bar`` (1 = the first downbeat's bar, 0 a pick-up before it; null when unknown) and
``beat_in_bar`` (1 = downbeat, 0 = unknown); ``meter`` (beats per bar, null when unknown);
``beat_check``: what the dancer's check of the grid said and corrected (null for a beats-only run;
``{"method": "none"}`` when it was off), see :mod:`dance_keypose.core.grid_decision`; after the Results'
*Use* (another grid of the run's, :mod:`dance_keypose.blender.run.grids`) it has ``decided_by: "you"``,
the grid used (``alternative``: tempo, meter, phase, level, score) and the run's own ``run_choice``;
plus ``"accuracy"`` (:func:`accuracy`) when the command line is given the true key poses.
The same document is kept on ``Scene.dance_keypose.report_json`` and written by ``--report``.
Pure Python: no Blender import, numpy only inside the functions (the command line's parser
reads :data:`MATCH_TOLERANCE_BEATS` without loading numpy).
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

from .core.params import mode_traits

if TYPE_CHECKING:
    from .run_result import RunResult

#: Version of the report's layout (2: labelled segments, issue 10).
SCHEMA = 2
#: A true and a detected key pose match within this fraction of the median beat interval
#: (a quarter beat, as in the evaluation of issue 3): the ``--truth`` score and the figure.
MATCH_TOLERANCE_BEATS = 0.25
#: The beat interval assumed for the match tolerance when the run has fewer than two beats (s).
FALLBACK_INTERVAL_S = 0.4


def report_dict(result: RunResult) -> dict:
    """The JSON report of one run (plain JSON types; NaN and infinities as None).

    Parameters
    ----------
    result : RunResult

    Returns
    -------
    dict in the layout of the module docstring (without ``accuracy``).
    """
    from .run_result import finite_or_none

    beats, clock = result.beats, result.clock
    written = result.written
    key_frames = result.key_pose_frames()
    key_segments = result.key_pose_segments()
    key_labels = result.key_pose_labels()
    pose_frames, pose_s = result.key_pose_pose_frames(), result.key_pose_pose_times_s()
    assets = written.assets if written is not None else ()
    beat_markers = written.beat_markers if written is not None else ()
    return {
        "schema": SCHEMA, "scene": result.scene, "armature": result.armature, "fps": float(clock.fps),
        "mode": result.mode, "params": _params(result), "bones": dict(result.bones),
        "tempo_bpm": None if beats is None else finite_or_none(beats.tempo_bpm),
        "meter": None if beats is None or beats.meter is None else int(beats.meter),
        "meter_confidence": None if beats is None else finite_or_none(beats.meter_confidence),
        "beat_check": None if beats is None else beats.check,
        "beats_reused": bool(result.beats_reused),
        "beats": _beat_rows(result, beat_markers),
        "key_poses": [{"frame": int(f), "segment": [int(seg[0]), int(seg[1])], "asset": a, "label": lab,
                       "pose_frame": int(pf), "pose_s": finite_or_none(ps)}
                      for f, seg, a, lab, pf, ps in zip(key_frames, key_segments, assets, key_labels, pose_frames,
                                                        pose_s)],
        "segments": _segment_rows(result),
        "label_counts": {} if result.labels is None else {k: int(v) for k, v in result.labels.counts.items()},
        "warnings": list(result.warnings),
    } | ({} if result.vocabulary is None else {"vocabulary": result.vocabulary.as_dict()})


def _segment_rows(result: RunResult) -> list[dict]:
    """``{frames, label, similar_to, distance}`` per segment, on scene frames (``parts`` for a compound)."""
    from .run_result import finite_or_none

    frames = result.segment_frames()
    labelled = result.labels.segments if result.labels is not None else ()
    if len(labelled) != len(frames):
        labelled = [None] * len(frames)
    f0 = result.clock.frame0
    rows = []
    for (a, b), s in zip(frames, labelled):
        rows.append({"frames": [a, b], "label": None if s is None else s.label,
                     "similar_to": None if s is None or s.similar_to is None else int(s.similar_to),
                     "distance": None if s is None else finite_or_none(s.distance)})
        if s is not None and s.parts:
            rows[-1]["parts"] = [{"frames": [int(f0 + pa), int(f0 + pb)], "label": lab} for (pa, pb), lab in s.parts]
        if s is not None and s.entry is not None:  # the move vocabulary's entry and the segment's distance to it
            rows[-1]["vocabulary"] = s.vocabulary_dict()
    return rows


def _params(result: RunResult) -> dict:
    """The request (options), the beats' provenance and what the run chose on its own."""
    options, beats, kp, take = result.options, result.beats, result.keyposes, result.take
    out = {
        "beat_source": options.beat_source, "beat_file": options.beat_file,
        "beat_marker_glob": options.beat_marker_glob,
        "sound_strip": beats.strip if beats is not None else options.sound_strip,
        "frame_range": list(options.frame_range) if options.frame_range else None,
        "beat": dataclasses.asdict(options.beat), "keypose": dataclasses.asdict(options.keypose),
        "beats_adjusted": beats.adjusted if beats is not None else "",
        "beat_names": options.beat_names, "beat_check": options.beat_check,
    }
    if kp is not None:
        out["thresholds"] = {k: float(v) for k, v in kp.thresholds.items()}
    if take is not None:
        out["read_method"], out["read_reason"] = take.method, take.reason
    if kp is not None:
        out["cm_method"] = kp.cm_method
    if take is not None:
        out["take_frames"] = [result.clock.frame0, result.clock.last_frame]
    return out


def _beat_rows(result: RunResult, markers) -> list[dict]:
    """One row per beat: its (float) frame, audio time, strength, marker and the core's decision."""
    from .run_result import finite_or_none

    beats = result.beats
    if beats is None:
        return []
    decisions = result.keyposes.beats if result.keyposes is not None else ()
    counts, bars, known = beats.counts(), beats.bars(), beats.meter is not None
    rows = []
    for i, frame in enumerate(beats.frames):
        d = decisions[i] if i < len(decisions) else None
        rows.append({
            "frame": float(frame),
            "audio_s": None if beats.audio_s is None else finite_or_none(beats.audio_s[i]),
            "strength": None if beats.strength is None else finite_or_none(beats.strength[i]),
            "marker": markers[i][0] if i < len(markers) else "",
            "key_pose": bool(d.key_pose) if d is not None else False,
            "stopped": list(d.stopped) if d is not None else [],
            "bar": int(bars[i]) if known and counts[i] > 0 else None,
            "beat_in_bar": int(counts[i]),
        })
        if mode_traits(result.mode).writes_moves and d is not None:
            rows[-1]["reason"] = d.reason
    return rows


def match_tolerance_s(result: RunResult) -> float:
    """:data:`MATCH_TOLERANCE_BEATS` of the median interval of the run's beats (s)."""
    import numpy as np

    frames = np.zeros(0) if result.beats is None else np.asarray(result.beats.frames, dtype=float)
    interval_s = float(np.median(np.diff(frames))) / result.clock.fps if frames.size > 1 else FALLBACK_INTERVAL_S
    return MATCH_TOLERANCE_BEATS * interval_s


def accuracy(result: RunResult, true_s, *, tolerance_s: float | None = None) -> dict:
    """Correct / undetected / mis-detected key poses against the truth (paper §4.2).

    The detected key poses are scored where the markers show them (their frames on the
    take clock), so the score and the timeline agree.

    Parameters
    ----------
    result : RunResult
    true_s : array-like [shape=(k,)], seconds on the take clock
    tolerance_s : float > 0, optional
        Match tolerance; default :func:`match_tolerance_s`.

    Returns
    -------
    dict ``{correct, undetected, mis_detected, tolerance_s, n_true, n_detected}``
    """
    import numpy as np

    from .core import evaluate

    found_s = result.key_pose_times_s()
    if tolerance_s is None:
        tolerance_s = match_tolerance_s(result)
    s = evaluate.score_key_poses(true_s, found_s, tolerance_s=tolerance_s)
    return {"correct": int(s.correct), "undetected": int(s.undetected), "mis_detected": int(s.mis_detected),
            "tolerance_s": float(tolerance_s), "n_true": int(np.size(true_s)), "n_detected": int(found_s.size)}
