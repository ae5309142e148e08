"""What a segment looks like, and how far two segments are: the labels' and the vocabulary's distance.

A segment (inclusive ``(start, end)`` samples) is resampled to ``n_samples`` points -- in beat
time when beats are given, so a figure danced slower or faster, or at a drifting tempo, is the same
figure -- of the body-local pose tracks of :func:`.moves.pose_tracks` (every role relative to the
waist in the body frame, which turns with the dancer, so travel and facing round the room leave it
alike; and the waist's velocity in that frame), each dimension standardised over the take, the hips
left out, the lower and the upper body each weighted to ``lower_body_share`` and the rest of the
squared distance (:func:`standard_tracks`). A segment's *vector* is that resampled track, over the
square root of its size, so that two vectors' Euclidean distance is the root-mean-square difference.

**Mirrored figures**: the same figure danced left-right swapped (the left foot's steps on the right)
is its *mirror*: every left role exchanged with its right one and the sideways coordinate (body x)
negated in the standardised tracks (so the mirror of a mirrored take is the take). :func:`segment_vectors` returns
both, and
:func:`pair_distances` takes, for every pair, the smaller of the plain and the mirrored distance
(when ``LabelParams.mirror``), plus ``duration_weight * |log(d_i / d_j)|`` of their durations
(beats, or seconds without beats).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.distance import cdist, pdist, squareform

from . import body
from .errors import InvalidInputError
from .move_params import LabelParams
from .moves import pose_tracks
from .novelty import sample_track

#: Roles of the lower body (with the waist's travel); every other role but the hips and the waist is
#: of the upper body.
LOWER_ROLES = ("knee_l", "knee_r", "foot_l", "foot_r", "toe_l", "toe_r")


@dataclass(frozen=True)
class Tracks:
    """Standardised, weighted pose tracks of a take and their mirror.

    Attributes
    ----------
    values, mirrored : np.ndarray [shape=(n_samples, d)], the tracks and the left-right mirrored tracks
    rate_hz : float, samples per second
    dims : tuple of str, ``"role.x"`` ... per column (``"waist_velocity.x"`` for the travel)
    """

    values: np.ndarray
    mirrored: np.ndarray
    rate_hz: float
    dims: tuple


def _mirror_role(role: str) -> str:
    return role[:-2] + ("_r" if role.endswith("_l") else "_l") if role.endswith(("_l", "_r")) else role


def standard_tracks(arrays, *, fps: float, params: LabelParams = LabelParams()) -> Tracks:
    """:func:`.moves.pose_tracks`, standardised and weighted by body half, with their mirror.

    Every dimension is standardised over the take; the hips are left out (they define the body
    frame, so their local positions are constant: standardised they would be noise); the lower
    body's dimensions (:data:`LOWER_ROLES` and the waist's velocity) share ``lower_body_share`` of
    the squared distance, the upper body's the rest, so that neither half weighs by how many joints
    the skeleton gives it (the Kinect has nine above the hips and four below)."""
    tracks, rate = pose_tracks(arrays, fps=float(fps), sigma_s=params.sigma_s)
    roles = [r for r in body.ALL_ROLES if r in arrays and r != "waist"]  # pose_tracks' column order
    role_of = [r for r in roles for _ in range(3)] + ["waist"] * 3
    if len(role_of) != tracks.shape[1]:
        raise AssertionError("pose_tracks' columns are not three per role and the waist's velocity")
    axis_of = ["xyz"[i % 3] for i in range(len(role_of))]
    col = {(r, a): i for i, (r, a) in enumerate(zip(role_of, axis_of))}
    perm = np.array([col.get((_mirror_role(r), a), i) for i, (r, a) in enumerate(zip(role_of, axis_of))])
    sign = np.array([-1.0 if a == "x" else 1.0 for a in axis_of])
    lower = np.array([r in LOWER_ROLES or r == "waist" for r in role_of])
    keep = np.array([not r.startswith("hip_") for r in role_of])
    mean, sd = tracks.mean(axis=0), tracks.std(axis=0)
    sd = np.where(sd > 1e-9, sd, 1.0)
    share = float(params.lower_body_share)
    n_low, n_up = int((keep & lower).sum()), int((keep & ~lower).sum())
    weight = np.sqrt(np.where(lower, share / max(n_low, 1), (1.0 - share) / max(n_up, 1)) * (n_low + n_up))
    z = (tracks - mean) / sd * weight
    values, mirrored = z[:, keep], (z[:, perm] * sign)[:, keep]  # the mirror of the standardised tracks
    dims = tuple(("waist_velocity" if r == "waist" else r) + "." + a for r, a, k in zip(role_of, axis_of, keep) if k)
    return Tracks(values, mirrored, rate, dims)


def resample_times(a: int, b: int, *, fps: float, beats: np.ndarray | None, n: int) -> tuple[np.ndarray, float]:
    """Sample times (s) of a segment, uniform in beat time when beats are given; its duration
    (beats, linear beyond the beats; seconds without beats)."""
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


def check_segments(segments, n_frames: int) -> list:
    """The segments as ``(start, end)`` int pairs inside ``0 .. n_frames - 1``, or InvalidInputError."""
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


def segment_vectors(tracks: Tracks, segments, *, fps: float, n_frames: int, beat_times_s=None,
                    n_samples: int = 32) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per segment its vector, its mirror's and its duration (see the module docstring).

    Returns
    -------
    vectors, mirrored : np.ndarray [shape=(n_segments, n_samples * d)]
    durations : np.ndarray [shape=(n_segments,)], beats (seconds without beats), > 0
    """
    beats = None if beat_times_s is None else np.asarray(beat_times_s, dtype=float)
    vecs, mirs, durs = [], [], []
    for a, b in segments:
        times, dur = resample_times(a, b, fps=float(fps), beats=beats, n=int(n_samples))
        times = np.clip(times, 0, (n_frames - 1) / fps)
        vecs.append(sample_track(tracks.values, times, tracks.rate_hz).ravel())
        mirs.append(sample_track(tracks.mirrored, times, tracks.rate_hz).ravel())
        durs.append(max(dur, 1e-6))
    d = max(int(n_samples) * tracks.values.shape[1], 1)
    shape = (len(vecs), d)
    return (np.asarray(vecs).reshape(shape) / np.sqrt(d), np.asarray(mirs).reshape(shape) / np.sqrt(d),
            np.asarray(durs, dtype=float))


def cross_distances(a_vecs, a_durs, b_vecs, b_mirs, b_durs, *, params: LabelParams) -> tuple[np.ndarray, np.ndarray]:
    """Distances ``(n_a, n_b)`` of segments ``a`` to segments ``b`` (the mirror of ``b`` too when
    ``params.mirror``: the smaller), plus the duration term; and whether the mirror was the nearer."""
    plain = cdist(a_vecs, b_vecs) if len(a_vecs) and len(b_vecs) else np.zeros((len(a_vecs), len(b_vecs)))
    mirrored = np.zeros_like(plain, dtype=bool)
    if params.mirror and plain.size:
        mir = cdist(a_vecs, b_mirs)
        mirrored = mir < plain
        plain = np.minimum(plain, mir)
    log_ratio = np.abs(np.log(np.asarray(a_durs))[:, None] - np.log(np.asarray(b_durs))[None, :])
    return plain + params.duration_weight * log_ratio, mirrored


def pair_distances(tracks: Tracks, segments, *, fps: float, n_frames: int, beat_times_s=None,
                   params: LabelParams = LabelParams()) -> tuple[np.ndarray, np.ndarray]:
    """Pairwise distances ``(n, n)`` of the segments and the pairwise ``|log(d_i / d_j)|``."""
    vecs, mirs, durs = segment_vectors(tracks, segments, fps=fps, n_frames=n_frames, beat_times_s=beat_times_s,
                                       n_samples=params.n_samples)
    n = len(vecs)
    if n < 2:
        return np.zeros((n, n)), np.zeros((n, n))
    log_ratio = squareform(pdist(np.log(durs)[:, None], "cityblock"))
    dist = squareform(pdist(vecs))
    if params.mirror:
        mir = cdist(vecs, mirs)  # |v_i - m_j| = |m_i - v_j|: the transpose is the other way round
        dist = np.minimum(dist, np.minimum(mir, mir.T))
        np.fill_diagonal(dist, 0.0)
    return dist + params.duration_weight * log_ratio, log_ratio


__all__ = ["Tracks", "standard_tracks", "resample_times", "check_segments", "segment_vectors", "cross_distances",
           "pair_distances", "LOWER_ROLES"]
