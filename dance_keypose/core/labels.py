"""Primitive motions labelled by what repeats: segments compared with one another, in every mode.

The paper cuts a dance into primitive motions at its key poses (§3) to find which of them repeat.
Every segment (an inclusive ``(start, end)`` sample range, as ``KeyPoseResult.segments``) is
compared with every other as :mod:`.segment_features` says: resampled in beat time (tempo), in the
body frame (travel, facing), the smaller of the plain and the mirrored distance (a figure danced
left-right swapped), plus a term for their durations. ``scipy.cluster.hierarchy`` clusters the
segments (``linkage``); the cut is chosen from the take: the widest gap between successive merge
heights whose middle lies inside ``cut_range`` times the median distance between segments of
comparable length (within 25 %). Labels are ``"A"``, ``"B"``, ...
in order of first appearance.

With beats, the take is labelled through its **bars** when it has them (``LabelParams.bar_units``),
so that a boundary missed or added does not change what a move is called: the bars are the
music's counts (``beat_in_bar``) or the motion's own (:func:`.moves.analyse_moves`,
:mod:`.motion_meter`; used when its confidence is at least ``min_bar_confidence``), and only when
the segments are at least ``min_segment_bars`` bars long (median), as the moves mode's are (the
stop modes' segments between key poses are often shorter than a bar: they keep the segment
units). The bars are compared and clustered exactly as segments are; a segment's *word* is the
sequence of its bars' classes, one-class runs counted once (:mod:`.bar_units`). Segments with the
same word share a label; a segment whose word no other segment has and that splits into the words
of other segments is a **compound**: two or more moves danced without a boundary between them,
labelled ``"A+B"``, its ``parts`` saying which samples are which move; two neighbouring segments
that together are a move seen whole in two other segments are its halves and take its label; any
other word is a move of its own.

Report (planned, wired by the integrator): ``segments[]`` become objects ``{frames, label,
similar_to, distance}`` with ``"schema": 2``; :func:`schema2_segments` turns a schema-1 list of
``[start, end]`` pairs into such objects (``label``, ``similar_to`` and ``distance`` None) so
readers handle both.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from . import body
from .bar_units import bar_spans, read_segments
from .clusters import choose_cut, cluster, silhouette
from .errors import InvalidInputError
from .motion_meter import MOTION_METERS
from .move_params import LabelParams
from .moves import MoveAnalysis, analyse_moves
from .segment_features import check_segments, pair_distances, standard_tracks

#: Version of the report's ``segments[]`` with labels.
SEGMENTS_SCHEMA = 2


@dataclass(frozen=True)
class LabelledSegment:
    """One segment and its label.

    Attributes
    ----------
    frames : tuple (start, end), inclusive sample indices
    label : str, ``"A"``, ``"B"``, ... (segments sharing it are the same primitive motion);
        ``"A+B"`` for a compound (moves A then B without a boundary between them)
    similar_to : int or None, index of the nearest other segment
    distance : float or None, distance to it (standardised units, see the module docstring)
    parts : tuple of ((start, end), label), the moves of a compound in order, inclusive samples
        covering ``frames``; empty for a single move
    entry : str or None, the move vocabulary's entry (:mod:`.vocabulary`; None without one, or a compound)
    entry_distance : float or None, the segment's distance to the nearest other example of that entry (an
        earlier take's, or another segment of this take; None: the only one; the mirror's when nearer)
    entry_mirrored : bool, the segment is the entry's figure danced mirrored
    """

    frames: tuple
    label: str
    similar_to: int | None
    distance: float | None
    parts: tuple = ()
    entry: str | None = None
    entry_distance: float | None = None
    entry_mirrored: bool = False

    def as_dict(self) -> dict:
        """Schema-2 report object ``{frames, label, similar_to, distance}``, and ``parts``
        (``[{frames, label}, ...]``) for a compound."""
        out = {"frames": [int(self.frames[0]), int(self.frames[1])], "label": self.label,
               "similar_to": self.similar_to, "distance": self.distance}
        if self.parts:
            out["parts"] = [{"frames": [int(a), int(b)], "label": lab} for (a, b), lab in self.parts]
        if self.entry is not None:
            out["vocabulary"] = self.vocabulary_dict()
        return out

    def vocabulary_dict(self) -> dict | None:
        """``{entry, distance, mirrored}`` of the move vocabulary, or None without one."""
        if self.entry is None:
            return None
        return {"entry": self.entry, "distance": self.entry_distance, "mirrored": bool(self.entry_mirrored)}

    def spans(self) -> tuple:
        """``((start, end), label)`` of every move in the segment: its parts, or itself."""
        return self.parts or ((self.frames, self.label),)


@dataclass(frozen=True)
class SegmentLabels:
    """Labels of every segment of a take.

    Attributes
    ----------
    segments : tuple[LabelledSegment, ...]
    counts : mapping label -> how many segments carry it (a compound's label counts as one)
    cut_distance : float, the linkage height the clusters (of the units) were cut at (nan with < 3 units)
    distances : np.ndarray [shape=(n, n)], pairwise distances of the segments (read-only)
    units : str, ``"bars"`` (labelled through the bars) or ``"segments"``
    bar_source : str, where the bars came from (``"music"``, ``"motion"``; ``"none"`` with segment units)
    """

    segments: tuple
    counts: Mapping[str, int]
    cut_distance: float
    distances: np.ndarray
    units: str = "segments"
    bar_source: str = "none"

    def __post_init__(self):
        d = np.array(self.distances, dtype=np.float64)
        d.setflags(write=False)
        object.__setattr__(self, "distances", d)
        object.__setattr__(self, "counts", MappingProxyType(dict(self.counts)))

    @property
    def labels(self) -> tuple:
        return tuple(s.label for s in self.segments)


def label_name(k: int) -> str:
    """``0 -> "A"``, ``25 -> "Z"``, ``26 -> "AA"``, ... (spreadsheet column names)."""
    name = ""
    k += 1
    while k > 0:
        k, r = divmod(k - 1, 26)
        name = chr(ord("A") + r) + name
    return name


def _distances(positions, *, fps, segments, beat_times_s, params, tracks=None) -> tuple[np.ndarray, np.ndarray]:
    """Pairwise distances and the pairwise ``|log(d_i / d_j)|`` of the durations (``tracks``:
    :func:`.segment_features.standard_tracks`, computed when not given)."""
    arrays, n_frames = body.validate_positions(positions, fps=fps)
    segs = check_segments(segments, n_frames)
    tracks = standard_tracks(arrays, fps=fps, params=params) if tracks is None else tracks
    return pair_distances(tracks, segs, fps=float(fps), n_frames=n_frames, beat_times_s=beat_times_s, params=params)


def segment_distances(positions: Mapping[str, np.ndarray], *, fps: float, segments: Sequence,
                      beat_times_s=None, params: LabelParams = LabelParams()) -> np.ndarray:
    """Pairwise distances ``(n, n)`` of the segments (see the module docstring)."""
    return _distances(positions, fps=fps, segments=segments, beat_times_s=beat_times_s, params=params)[0]


def _bar_classes(arrays, *, fps, bars, beats, params, tracks) -> tuple[np.ndarray, float]:
    """Class of every bar, and the cut: the whole bars (within 25 % of the median bar) are clustered;
    every other (the lead-in, the rest, a bar the counts make short) joins the cluster it is
    nearest to on average, its length left out of the distance."""
    dist, log_ratio = _distances(arrays, fps=fps, segments=bars, beat_times_s=beats, params=params, tracks=tracks)
    whole = np.abs(log_ratio[np.argsort(log_ratio.sum(axis=1))[0]]) <= np.log(1.25)  # around the most typical bar
    idx = np.flatnonzero(whole)
    classes = np.zeros(len(bars), dtype=int)
    sub, cut = cluster(dist[np.ix_(idx, idx)], log_ratio[np.ix_(idx, idx)], params, bars=True)
    classes[idx] = sub
    shape = dist - params.duration_weight * log_ratio
    ids = np.unique(sub)
    for i in np.flatnonzero(~whole):
        classes[i] = ids[int(np.argmin([shape[i, idx[sub == c]].mean() for c in ids]))] if idx.size else 0
    return classes, cut


def _bars(arrays, *, fps, n_frames, segs, beats, beat_in_bar, meter_confidence, params, moves=None) -> tuple:
    """The bars to label on, ``(spans, source)``, or ``(None, "none")`` (see the module docstring)."""
    if not params.bar_units or beats is None or beats.size < 8 or len(segs) < 2:
        return None, "none"
    beat_s = float(np.median(np.diff(beats)))
    if np.median([(b + 1 - a) / fps for a, b in segs]) < params.min_segment_bars * min(MOTION_METERS) * beat_s:
        return None, "none"  # shorter than any bar could make them: no need to look for the bars
    an = moves if moves is not None else analyse_moves(arrays, fps=fps, beat_times_s=beats, beat_in_bar=beat_in_bar,
                                                        meter_confidence=meter_confidence)
    downs = an.beat_times_s[an.bar_position == 1]
    if an.bar_source == "none" or an.bar_confidence < params.min_bar_confidence or downs.size < 3:
        return None, "none"
    bar_s = float(np.median(np.diff(downs)))
    seg_s = float(np.median([(b + 1 - a) / fps for a, b in segs]))
    if seg_s < params.min_segment_bars * bar_s:
        return None, "none"
    return bar_spans(downs, fps=fps, n_frames=n_frames), an.bar_source


def label_segments(positions: Mapping[str, np.ndarray], *, fps: float, segments: Sequence, beat_times_s=None,
                   beat_in_bar=None, meter_confidence: float = 1.0, params: LabelParams = LabelParams(),
                   moves: MoveAnalysis | None = None) -> SegmentLabels:
    """Label the segments of a take so that repeated primitive motions share a label.

    Parameters
    ----------
    positions : mapping role -> np.ndarray [shape=(n_frames, 3)], metres, z up
    fps : float, frames per second
    segments : sequence of (start, end), inclusive sample indices, in order (e.g. ``KeyPoseResult.segments``)
    beat_times_s : array-like, optional, seconds: segments are then compared in beat time, and
        labelled through the bars when there are bars (see the module docstring)
    beat_in_bar : array-like [shape=(n_beats,), int], optional, the music's counts (1 = downbeat)
    meter_confidence : float, 0..1, how sure the music is of them (1: the user's, a file's)
    params : LabelParams
    moves : MoveAnalysis, optional, :func:`.moves.analyse_moves` of these beats and counts when the caller has
        it (mode ``moves``: :func:`.moves.detect_moves_analysed`'s), so that it is not computed again

    Returns
    -------
    SegmentLabels

    Raises
    ------
    InvalidInputError
        A segment outside the take or reversed, or the errors of :func:`.body.validate_positions`.
    """
    if params.linkage not in ("single", "complete", "average", "weighted"):
        raise InvalidInputError(
            f"LabelParams.linkage must be single, complete, average or weighted, got {params.linkage!r}"
        )
    if params.cut not in ("auto", "gap", "silhouette"):
        raise InvalidInputError(f"LabelParams.cut must be auto, gap or silhouette, got {params.cut!r}")
    arrays, n_frames = body.validate_positions(positions, fps=fps)
    tracks = standard_tracks(arrays, fps=fps, params=params)
    dist, log_ratio = _distances(arrays, fps=fps, segments=segments, beat_times_s=beat_times_s, params=params,
                                 tracks=tracks)
    segs = [(int(a), int(b)) for a, b in segments]  # checked by _distances
    n = len(segs)
    if n == 0:
        return SegmentLabels((), {}, float("nan"), np.zeros((0, 0)))
    beats = None if beat_times_s is None else np.asarray(beat_times_s, dtype=float)
    bars, source = _bars(arrays, fps=float(fps), n_frames=n_frames, segs=segs, beats=beats, beat_in_bar=beat_in_bar,
                         meter_confidence=meter_confidence, params=params, moves=moves)
    names: dict = {}
    if bars is None:
        clusters, cut = cluster(dist, log_ratio, params)
        labels = [names.setdefault(int(c), label_name(len(names))) for c in clusters]
        parts = [()] * n
    else:
        bar_class, cut = _bar_classes(arrays, fps=fps, bars=bars, beats=beats, params=params, tracks=tracks)
        readings = read_segments(segs, bars, bar_class)
        labels, parts = [], []
        for r in readings:
            pieces = [names.setdefault(p, label_name(len(names))) for p in r.pieces]
            labels.append("+".join(pieces))
            parts.append(tuple(zip(r.spans, pieces)) if r.compound else ())
    out = []
    for i, (a, b) in enumerate(segs):
        if n > 1:
            row = dist[i].copy()
            row[i] = np.inf
            j = int(np.argmin(row))
            out.append(LabelledSegment((a, b), labels[i], j, float(row[j]), parts[i]))
        else:
            out.append(LabelledSegment((a, b), labels[i], None, None))
    return SegmentLabels(tuple(out), dict(Counter(labels)), cut, dist, "segments" if bars is None else "bars", source)


def schema2_segments(segments: Sequence) -> list:
    """Report ``segments`` of either schema as schema-2 objects ``{frames, label, similar_to, distance}``.

    A schema-1 entry ``[start, end]`` becomes ``{"frames": [start, end], "label": None,
    "similar_to": None, "distance": None}``; a schema-2 object is returned as a copy (with its
    ``parts`` when it has them).
    """
    out = []
    for s in segments:
        if isinstance(s, Mapping):
            out.append({"frames": [int(v) for v in s["frames"]], "label": s.get("label"),
                        "similar_to": s.get("similar_to"), "distance": s.get("distance")})
            if s.get("parts"):
                out[-1]["parts"] = [{"frames": [int(v) for v in p["frames"]], "label": p["label"]} for p in s["parts"]]
        else:
            a, b = s
            out.append({"frames": [int(a), int(b)], "label": None, "similar_to": None, "distance": None})
    return out


__all__ = ["label_segments", "segment_distances", "choose_cut", "silhouette", "schema2_segments", "LabelledSegment",
           "SegmentLabels", "label_name", "SEGMENTS_SCHEMA"]
