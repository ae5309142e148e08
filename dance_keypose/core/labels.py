"""Primitive motions labelled by what repeats: segments compared with one another, in every mode.

The paper cuts a dance into primitive motions at its key poses (§3) to find which of them repeat.
Every segment (an inclusive ``(start, end)`` sample range, as ``KeyPoseResult.segments``) is
resampled to ``n_samples`` points -- in beat time when beats are given, so a move danced slower or
faster, or at a drifting tempo, is the same move -- of the body-local pose tracks of
:func:`.moves.pose_tracks` (every role relative to the waist in the body frame, and the waist's
velocity in that frame), each dimension standardised over the take, the hips left out, the lower
body and the upper body each weighted to ``lower_body_share`` and the rest of the squared distance
(:func:`_standard_tracks`). Two segments' distance is the
root-mean-square difference of their resampled tracks plus ``duration_weight * |log(d_i / d_j)|``
for their durations (beats, or seconds without beats). ``scipy.cluster.hierarchy`` clusters the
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
from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping, Sequence

import numpy as np
from scipy.spatial.distance import pdist, squareform

from . import body
from .bar_units import bar_spans, read_segments
from .clusters import choose_cut, cluster, silhouette
from .errors import InvalidInputError
from .motion_meter import MOTION_METERS
from .move_params import LabelParams
from .moves import _sample, analyse_moves, pose_tracks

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
    """

    frames: tuple
    label: str
    similar_to: int | None
    distance: float | None
    parts: tuple = ()

    def as_dict(self) -> dict:
        """Schema-2 report object ``{frames, label, similar_to, distance}``, and ``parts``
        (``[{frames, label}, ...]``) for a compound."""
        out = {"frames": [int(self.frames[0]), int(self.frames[1])], "label": self.label,
               "similar_to": self.similar_to, "distance": self.distance}
        if self.parts:
            out["parts"] = [{"frames": [int(a), int(b)], "label": lab} for (a, b), lab in self.parts]
        return out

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


def _check_segments(segments, n_frames: int) -> list:
    out = []
    for s in segments:
        try:
            a, b = (int(v) for v in s)
        except (TypeError, ValueError):
            raise InvalidInputError(f"each segment must be a (start, end) pair of sample indices, got {s!r}") from None
        if not 0 <= a <= b < n_frames:
            raise InvalidInputError(f"segment {s!r} is outside the take's samples 0..{n_frames - 1} or reversed")
        out.append((a, b))
    return out


def _resample_times(a: int, b: int, *, fps: float, beats: np.ndarray | None, n: int) -> tuple[np.ndarray, float]:
    """Sample times (s) of a segment, uniform in beat time when beats are given; its duration."""
    t0, t1 = a / fps, (b + 1) / fps
    if beats is None or beats.size < 2:
        return np.linspace(t0, t1, n, endpoint=False), t1 - t0
    idx = np.arange(beats.size, dtype=float)
    slope0, slope1 = 1 / (beats[1] - beats[0]), 1 / (beats[-1] - beats[-2])

    def to_beat(t):  # linear beyond the beats
        return np.where(t < beats[0], (t - beats[0]) * slope0,
                        np.where(t > beats[-1], idx[-1] + (t - beats[-1]) * slope1, np.interp(t, beats, idx)))

    def to_time(u):
        return np.where(u < 0, beats[0] + u / slope0,
                        np.where(u > idx[-1], beats[-1] + (u - idx[-1]) / slope1, np.interp(u, idx, beats)))

    u0, u1 = float(to_beat(t0)), float(to_beat(t1))
    return to_time(np.linspace(u0, u1, n, endpoint=False)), u1 - u0


def segment_distances(positions: Mapping[str, np.ndarray], *, fps: float, segments: Sequence,
                      beat_times_s=None, params: LabelParams = LabelParams()) -> np.ndarray:
    """Pairwise distances ``(n, n)`` of the segments (see the module docstring)."""
    return _distances(positions, fps=fps, segments=segments, beat_times_s=beat_times_s, params=params)[0]


#: Roles of the lower body (with the waist's travel); every other role but the hips and the waist is
#: of the upper body.
LOWER_ROLES = ("knee_l", "knee_r", "foot_l", "foot_r", "toe_l", "toe_r")


def _standard_tracks(arrays, *, fps, params) -> tuple[np.ndarray, float]:
    """:func:`.moves.pose_tracks`, standardised and weighted by body half, and their rate.

    Every dimension is standardised over the take; the hips are left out (they define the body
    frame, so their local positions are constant: standardised they would be noise); the lower
    body's dimensions (:data:`LOWER_ROLES` and the waist's velocity) share ``lower_body_share`` of
    the squared distance, the upper body's the rest, so that neither half weighs by how many joints
    the skeleton gives it (the Kinect has nine above the hips and four below). The total variance
    stays the number of dimensions kept, as with plain standardisation."""
    tracks, rate = pose_tracks(arrays, fps=float(fps), sigma_s=params.sigma_s)
    roles = [r for r in body.ALL_ROLES if r in arrays and r != "waist"]  # pose_tracks' column order
    role_of = [r for r in roles for _ in range(3)] + ["waist"] * 3
    if len(role_of) != tracks.shape[1]:
        raise AssertionError("pose_tracks' columns are not three per role and the waist's velocity")
    lower = np.array([r in LOWER_ROLES or r == "waist" for r in role_of])
    keep = np.array([not r.startswith("hip_") for r in role_of])
    sd = tracks.std(axis=0)
    z = (tracks - tracks.mean(axis=0)) / np.where(sd > 1e-9, sd, 1.0)
    share = float(params.lower_body_share)
    n_low, n_up = int((keep & lower).sum()), int((keep & ~lower).sum())
    weight = np.where(lower, share / max(n_low, 1), (1.0 - share) / max(n_up, 1)) * (n_low + n_up)
    return (z * np.sqrt(weight))[:, keep], rate


def _distances(positions, *, fps, segments, beat_times_s, params, tracks=None) -> tuple[np.ndarray, np.ndarray]:
    """Pairwise distances and the pairwise ``|log(d_i / d_j)|`` of the durations (``tracks``:
    :func:`_standard_tracks`, computed when not given)."""
    arrays, n_frames = body.validate_positions(positions, fps=fps)
    segs = _check_segments(segments, n_frames)
    beats = None if beat_times_s is None else np.asarray(beat_times_s, dtype=float)
    tracks, rate = _standard_tracks(arrays, fps=fps, params=params) if tracks is None else tracks
    vecs, durs = [], []
    for a, b in segs:
        times, dur = _resample_times(a, b, fps=float(fps), beats=beats, n=int(params.n_samples))
        vecs.append(_sample(tracks, np.clip(times, 0, (n_frames - 1) / fps), rate).ravel())
        durs.append(max(dur, 1e-6))
    if len(segs) < 2:
        return np.zeros((len(segs), len(segs))), np.zeros((len(segs), len(segs)))
    vecs = np.asarray(vecs) / np.sqrt(len(vecs[0]))
    log_ratio = squareform(pdist(np.log(np.asarray(durs))[:, None], "cityblock"))
    return squareform(pdist(vecs)) + params.duration_weight * log_ratio, log_ratio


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


def _bars(arrays, *, fps, n_frames, segs, beats, beat_in_bar, meter_confidence, params) -> tuple:
    """The bars to label on, ``(spans, source)``, or ``(None, "none")`` (see the module docstring)."""
    if not params.bar_units or beats is None or beats.size < 8 or len(segs) < 2:
        return None, "none"
    beat_s = float(np.median(np.diff(beats)))
    if np.median([(b + 1 - a) / fps for a, b in segs]) < params.min_segment_bars * min(MOTION_METERS) * beat_s:
        return None, "none"  # shorter than any bar could make them: no need to look for the bars
    an = analyse_moves(arrays, fps=fps, beat_times_s=beats, beat_in_bar=beat_in_bar, meter_confidence=meter_confidence)
    downs = an.beat_times_s[an.bar_position == 1]
    if an.bar_source == "none" or an.bar_confidence < params.min_bar_confidence or downs.size < 3:
        return None, "none"
    bar_s = float(np.median(np.diff(downs)))
    seg_s = float(np.median([(b + 1 - a) / fps for a, b in segs]))
    if seg_s < params.min_segment_bars * bar_s:
        return None, "none"
    return bar_spans(downs, fps=fps, n_frames=n_frames), an.bar_source


def label_segments(positions: Mapping[str, np.ndarray], *, fps: float, segments: Sequence, beat_times_s=None,
                   beat_in_bar=None, meter_confidence: float = 1.0, params: LabelParams = LabelParams()) -> SegmentLabels:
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

    Returns
    -------
    SegmentLabels

    Raises
    ------
    InvalidInputError
        A segment outside the take or reversed, or the errors of :func:`.body.validate_positions`.
    """
    if params.linkage not in ("single", "complete", "average", "weighted"):
        raise InvalidInputError(f"LabelParams.linkage must be single, complete, average or weighted, got {params.linkage!r}")
    if params.cut not in ("auto", "gap", "silhouette"):
        raise InvalidInputError(f"LabelParams.cut must be auto, gap or silhouette, got {params.cut!r}")
    arrays, n_frames = body.validate_positions(positions, fps=fps)
    tracks = _standard_tracks(arrays, fps=fps, params=params)
    dist, log_ratio = _distances(arrays, fps=fps, segments=segments, beat_times_s=beat_times_s, params=params,
                                 tracks=tracks)
    segs = [(int(a), int(b)) for a, b in segments]  # checked by _distances
    n = len(segs)
    if n == 0:
        return SegmentLabels((), {}, float("nan"), np.zeros((0, 0)))
    beats = None if beat_times_s is None else np.asarray(beat_times_s, dtype=float)
    bars, source = _bars(arrays, fps=float(fps), n_frames=n_frames, segs=segs, beats=beats, beat_in_bar=beat_in_bar,
                         meter_confidence=meter_confidence, params=params)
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
