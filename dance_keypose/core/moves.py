"""The ``moves`` mode: cut a dance that never stops into moves at beats, from motion and music.

The paper's key pose is a whole-body stop on a beat (§3.2.3); flowing dances (salsa, waltz) never
stop, so their moves are found where the movement *changes* instead, as music structure analysis
finds section boundaries (Foote 2000, "Automatic audio segmentation using a measure of audio
novelty"):

1. Beat-synchronous features: every role's position in the body-local frame of
   :func:`.body.body_frame` (and the waist's velocity in that frame, so stepping forward differs
   from stepping back), sampled at ``samples_per_beat`` phases of each beat, and the smoothed part
   speeds (:func:`.body.part_speeds`, each over its own median) at the same phases. Each
   dimension is standardised over the beats.
2. A self-similarity matrix of the beats, ``S = exp(-d^2 / (2 median(d)^2))``, and Foote's novelty:
   a Gaussian-tapered checkerboard kernel slid along its diagonal, at several half-widths
   (``kernel_beats``), each curve in robust z-units (median 0, 1.4826 MAD 1), averaged
   (:mod:`.novelty`); with ``structure_weight`` > 0, mixed with the structure-feature novelty (where the
   figures' repeats change: figures of distinct steps, which leave no block for Foote's kernel).
3. The dip of the whole-body speed at each beat relative to the beats around it
   (``dip_context_beats``), in robust z-units, weighted by ``dip_weight``.
4. A preference for bar lines: ``bar_weight`` times the bars' confidence is added at downbeats.
   The bars are the music's counts (``beat_in_bar``, with ``meter_confidence``, 1 by default) or,
   when they are not given or the motion is surer, the motion's own bar
   (:func:`.motion_meter.choose_bars`: moves start on bar lines, so the novelty's peaks keep a
   phase modulo the bar length; ``MoveParams.motion_bars``).

Boundaries are the peaks of the score (``scipy.signal.find_peaks``: height ``min_score``, at
least ``min_move_beats`` apart); a move longer than ``max_move_bars`` bars is cut at its best-scoring
beat (:func:`split_long_moves`). Each boundary is a key pose of a :class:`~.keyposes.KeyPoseResult`
with the reason per beat (novelty, dip, bar position). The analysis runs on beats, not frames.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter1d, uniform_filter1d
from scipy.signal import find_peaks
from scipy.spatial.distance import cdist, pdist

from . import body
from .errors import InvalidInputError
from .keyposes import BeatDecision, KeyPoseResult, segments_from_keys
from .motion_meter import MOTION_METERS, BarEstimate, choose_bars
from .move_params import MoveParams
from .novelty import foote_novelty, robust_z, sample_track, structure_novelty
from .params import PARTS
from .timebase import frame_index

MODE = "moves"


@dataclass(frozen=True)
class MoveAnalysis:
    """The evidence of :func:`analyse_moves`, per analysed beat (the beats inside the take).

    Attributes
    ----------
    beat_index : np.ndarray [shape=(n,), int], index of each analysed beat in the beats given
    beat_times_s : np.ndarray [shape=(n,)], seconds
    features : np.ndarray [shape=(n, d)], standardised beat-synchronous features
    ssm : np.ndarray [shape=(n, n)], self-similarity of the beats, 0..1
    novelty : np.ndarray [shape=(n,)], Foote novelty, robust z-units, averaged over the kernels
    dip : np.ndarray [shape=(n,)], relative dip of the whole-body speed (1 = still, 0 = as around)
    dip_z : np.ndarray [shape=(n,)], the dip in robust z-units
    bar_position : np.ndarray [shape=(n,), int], position in the bar of the chosen bars (0 when no bar is known)
    score : np.ndarray [shape=(n,)], novelty + dip_weight * dip_z + bar_weight * bar_confidence * downbeat
    boundaries : np.ndarray [int], positions (into the analysed beats) of the move boundaries
    """

    beat_index: np.ndarray
    beat_times_s: np.ndarray
    features: np.ndarray
    ssm: np.ndarray
    novelty: np.ndarray
    dip: np.ndarray
    dip_z: np.ndarray
    bar_position: np.ndarray
    score: np.ndarray
    boundaries: np.ndarray
    bar_source: str = "none"
    bar_confidence: float = 0.0

    @property
    def boundary_times_s(self) -> np.ndarray:
        return self.beat_times_s[self.boundaries]


def _phase_times(beats: np.ndarray, samples_per_beat: int) -> np.ndarray:
    """Times ``(n_beats, samples_per_beat)`` at the phases ``0, 1/s, ...`` of each beat (s)."""
    iv = np.diff(beats)
    iv = np.concatenate([iv, iv[-1:]]) if iv.size else np.ones(1)
    return beats[:, None] + iv[:, None] * (np.arange(samples_per_beat) / samples_per_beat)[None, :]


#: Rate (Hz) the pose tracks are analysed at (at most): the features are taken at beats, and the
#: smoothing (``sigma_s`` ~0.1 s) leaves nothing above a few hertz.
TRACK_RATE_HZ = 30.0
#: Cells of the beats' distance matrix computed at a time by :func:`beat_ssm` (memory, not the result).
SSM_BLOCK_CELLS = 1 << 22


def pose_tracks(arrays: Mapping[str, np.ndarray], *, fps: float, sigma_s: float) -> tuple[np.ndarray, float]:
    """Smoothed body-local positions of every role but the waist, and the waist's local velocity.

    The frames are box-averaged (odd width, centred) and decimated to at most
    :data:`TRACK_RATE_HZ` (every ``k``-th frame, so sample ``i`` is frame ``i * k``), then
    Gaussian-smoothed (``sigma_s``) there.

    Parameters
    ----------
    arrays : mapping role -> np.ndarray [shape=(n_frames, 3)], metres, z up (validated)
    fps : float, frames per second
    sigma_s : float, Gaussian smoothing (s)

    Returns
    -------
    tracks : np.ndarray [shape=(n_samples, 3 * n_roles)]: local positions (m) of the roles present
        except the waist (in :data:`.body.ALL_ROLES` order), then the waist's velocity (m/s) in the
        body frame
    rate_hz : float, samples per second of ``tracks`` (sample ``i`` at ``i / rate_hz`` s)
    """
    roles = [r for r in body.ALL_ROLES if r in arrays]
    rows = np.concatenate([arrays[r].T for r in roles], axis=0)  # (3R, T), time contiguous
    step = max(1, int(fps // TRACK_RATE_HZ))
    if step > 1:
        rows = uniform_filter1d(rows, size=2 * (step // 2) + 1, axis=1, mode="nearest")[:, ::step]
    rate = fps / step
    if sigma_s > 0:
        rows = gaussian_filter1d(rows, sigma_s * rate, axis=1, mode="nearest")
    sm = rows.reshape(len(roles), 3, -1)  # (R, 3, n)
    iw = roles.index("waist")
    waist = sm[iw].T
    rot = body.body_frame(waist, sm[roles.index("hip_l")].T, sm[roles.index("hip_r")].T)  # (n, 3, 3)
    others = [i for i in range(len(roles)) if i != iw]
    local = np.einsum("tji,rjt->tri", rot, sm[others] - sm[iw][None])  # (n, R-1, 3)
    vel = np.einsum("tji,tj->ti", rot, body.velocity(waist, fps=rate))  # world velocity in the body frame
    return np.concatenate([local.reshape(local.shape[0], -1), vel], axis=1), rate


def beat_features(tracks: np.ndarray, speeds: Mapping[str, np.ndarray], *, track_rate_hz: float, grid_rate_hz: float,
                  beats: np.ndarray, params: MoveParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Standardised beat-synchronous features, and the whole-body speed at each beat.

    Returns
    -------
    features : np.ndarray [shape=(n_beats, d)]
    pose_dims : int, how many of the first columns are pose features
    body_speed : np.ndarray [shape=(n_beats,)], mean over the parts of speed / median speed,
        averaged over the quarter beat around each beat
    """
    times = _phase_times(beats, params.samples_per_beat)
    pose = sample_track(tracks, times, track_rate_hz).reshape(beats.size, -1)
    sp = np.stack([speeds[p] / max(float(np.median(speeds[p])), 1e-6) for p in PARTS], axis=1)
    spd = sample_track(sp, times, grid_rate_hz).reshape(beats.size, -1)
    iv = np.diff(beats)
    iv = np.concatenate([iv, iv[-1:]])
    around = beats[:, None] + iv[:, None] * np.linspace(-0.125, 0.125, 5)[None, :]
    body_speed = sample_track(sp, around, grid_rate_hz).mean(axis=(1, 2))

    def standardise(x):
        sd = x.std(axis=0)
        return (x - x.mean(axis=0)) / np.where(sd > 1e-9, sd, 1.0) / np.sqrt(x.shape[1])

    feats = np.concatenate([standardise(pose), params.speed_weight * standardise(spd)], axis=1)
    return feats, pose.shape[1], body_speed


def beat_ssm(feats: np.ndarray) -> np.ndarray:
    """The beats' self-similarity ``exp(-d^2 / 2 s^2)`` (n, n), ``d`` the features' distances and ``s`` their
    median, with one (n, n) array alive: the median from the condensed distances, the matrix a block of rows at
    a time (a 60-minute take has 7 000 beats: 0.4 GB a matrix, 1.2 GB when the distances were kept whole)."""
    n = feats.shape[0]
    scale = max(float(np.median(pdist(feats))), 1e-12) if n > 1 else 1e-12
    ssm = np.empty((n, n))
    step = max(1, SSM_BLOCK_CELLS // max(n, 1))
    for i in range(0, n, step):
        d = cdist(feats[i:i + step], feats)
        d /= scale
        np.square(d, out=d)
        d *= -0.5
        np.exp(d, out=ssm[i:i + step])
    return ssm


def speed_dip(body_speed: np.ndarray, context_beats: int) -> np.ndarray:
    """Relative dip of the speed at each beat: ``1 - speed / median(speed of the beats around)``."""
    n = body_speed.size
    out = np.zeros(n)
    for b in range(n):
        around = np.r_[body_speed[max(0, b - context_beats):b], body_speed[b + 1:b + 1 + context_beats]]
        if around.size:
            ref = float(np.median(around))
            out[b] = 1.0 - body_speed[b] / ref if ref > 1e-9 else 0.0
    return out


def split_long_moves(score: np.ndarray, peaks: np.ndarray, *, longest: int, shortest: int) -> np.ndarray:
    """Boundaries with every move between two of them at most ``longest`` beats: a longer one is cut at
    its best-scoring beat at least ``shortest`` beats from either end, again until none is longer (the
    take's start and end are not boundaries: the lead-in and the rest are left whole)."""
    out = sorted(int(p) for p in peaks)
    while True:
        gaps = [(b - a, a, b) for a, b in zip(out[:-1], out[1:]) if b - a > longest]
        if not gaps:
            return np.asarray(out, dtype=int)
        _, a, b = max(gaps)
        inner = np.arange(a + shortest, b - shortest + 1)
        out = sorted(out + [int(inner[np.argmax(score[inner])])])


def _check(params: MoveParams, beats, beat_in_bar, meter_confidence=1.0):
    if beats is None:
        raise InvalidInputError("mode 'moves' cuts the dance at beats and needs beat_times_s")
    beats = np.asarray(beats, dtype=np.float64)
    if beats.ndim != 1 or not np.all(np.isfinite(beats)) or (beats.size > 1 and np.any(np.diff(beats) <= 0)):
        raise InvalidInputError("beat_times_s must be a 1-D, finite, strictly increasing array of seconds")
    if beat_in_bar is not None:
        beat_in_bar = np.asarray(beat_in_bar)
        if beat_in_bar.shape != beats.shape:
            raise InvalidInputError(
                f"beat_in_bar must have one entry per beat ({beats.size}), got shape {beat_in_bar.shape}"
            )
        if not np.all(np.isfinite(beat_in_bar.astype(float))) or np.any(beat_in_bar < 1):
            raise InvalidInputError("beat_in_bar must hold positions in the bar >= 1 (1 = downbeat)")
    if not (np.isfinite(float(meter_confidence)) and 0.0 <= float(meter_confidence) <= 1.0):
        raise InvalidInputError(f"meter_confidence must be a number from 0 to 1, got {meter_confidence!r}")
    if int(params.samples_per_beat) < 1 or not params.kernel_beats or min(params.kernel_beats) < 1:
        raise InvalidInputError("MoveParams.samples_per_beat and every kernel_beats must be >= 1")
    if params.min_move_beats < 1 or params.dip_context_beats < 1:
        raise InvalidInputError("MoveParams.min_move_beats and dip_context_beats must be >= 1")
    return beats, beat_in_bar


def analyse_moves(positions: Mapping[str, np.ndarray], *, fps: float, beat_times_s, beat_in_bar=None,
                  meter_confidence: float = 1.0, params: MoveParams = MoveParams(), _speeds=None) -> MoveAnalysis:
    """Self-similarity, novelty, dips and boundaries of a take's beats (see the module docstring).

    Parameters
    ----------
    positions : mapping role -> np.ndarray [shape=(n_frames, 3)], metres, z up
    fps : float, frames per second
    beat_times_s : array-like [shape=(n_beats,)], seconds, increasing
    beat_in_bar : array-like [shape=(n_beats,), int], optional, 1 = downbeat
    meter_confidence : float, 0..1, how sure the music is of ``beat_in_bar`` (1: the user's, a file's)
    params : MoveParams

    Returns
    -------
    MoveAnalysis (over the beats inside the take; fewer than 4 of them give no boundary)
    """
    beats_all, bib = _check(params, beat_times_s, beat_in_bar, meter_confidence)
    arrays, n_frames = body.validate_positions(positions, fps=fps)
    fps = float(fps)
    last_s = (n_frames - 1) / fps
    inside = np.flatnonzero((beats_all >= 0) & (beats_all <= last_s))
    beats = beats_all[inside]
    music_bar = None if bib is None else np.asarray(bib)[inside].astype(int)
    bar = np.zeros(beats.size, dtype=int) if music_bar is None else music_bar
    if _speeds is None:
        _speeds = body.part_speeds(arrays, fps=fps, sigma_s=params.sigma_s)[:2]
    speeds, grid_s = _speeds
    if beats.size < 4:
        z = np.zeros(beats.size)
        return MoveAnalysis(inside, beats, np.zeros((beats.size, 0)), np.ones((beats.size, beats.size)),
                            z, z, z, bar, z, np.zeros(0, dtype=int))
    tracks, track_rate = pose_tracks(arrays, fps=fps, sigma_s=params.sigma_s)
    feats, _pose_dims, body_speed = beat_features(
        tracks, speeds, track_rate_hz=track_rate, grid_rate_hz=1.0 / (grid_s[1] - grid_s[0]), beats=beats, params=params
    )
    ssm = beat_ssm(feats)
    meter = int(music_bar.max()) if music_bar is not None and music_bar.size and params.kernel_bars else 0
    kernels = [int(b) * meter for b in params.kernel_bars] if meter >= 2 else [int(k) for k in params.kernel_beats]
    curves = [robust_z(foote_novelty(ssm, k)) for k in kernels]
    if params.structure_weight > 0:
        k = max(2, int(round(params.structure_neighbours * beats.size)))
        st = np.mean(
            [
                robust_z(
                    structure_novelty(ssm, neighbours=k, half_width=int(h), min_lag=params.structure_min_lag_beats)
                )
                for h in params.structure_beats
            ],
            axis=0,
        )
        novelty = robust_z((1 - params.structure_weight) * np.mean(curves, axis=0) + params.structure_weight * st)
    else:
        novelty = np.mean(curves, axis=0)
    novelty[0] = min(novelty[0], 0.0)
    dip = speed_dip(body_speed, int(params.dip_context_beats))
    dip_z = robust_z(dip)
    if params.motion_bars:
        bars = choose_bars(novelty, music_bar, meter_confidence=meter_confidence)
    else:
        bars = BarEstimate(music_bar, None, 0.0 if music_bar is None else 1.0, "none" if music_bar is None else "music")
    if bars.beat_in_bar is not None:
        bar = bars.beat_in_bar
    score = novelty + params.dip_weight * dip_z + params.bar_weight * bars.confidence * (bar == 1)
    peaks, _ = find_peaks(score, height=params.min_score, distance=int(params.min_move_beats))
    longest = int(params.max_move_bars) * (int(bars.meter) if bars.meter else max(MOTION_METERS))
    if params.max_move_bars > 0:
        peaks = split_long_moves(score, peaks, longest=longest, shortest=int(params.min_move_beats))
    return MoveAnalysis(inside, beats, feats, ssm, novelty, dip, dip_z, bar, score, peaks.astype(int),
                        bars.source, float(bars.confidence))


def detect_moves(positions: Mapping[str, np.ndarray], *, fps: float, beat_times_s, beat_in_bar=None,
                 meter_confidence: float = 1.0, params: MoveParams = MoveParams()) -> KeyPoseResult:
    """Move boundaries as key poses (mode ``"moves"``): :func:`detect_moves_analysed` without its analysis."""
    return detect_moves_analysed(positions, fps=fps, beat_times_s=beat_times_s, beat_in_bar=beat_in_bar,
                                 meter_confidence=meter_confidence, params=params)[0]


def detect_moves_analysed(positions: Mapping[str, np.ndarray], *, fps: float, beat_times_s, beat_in_bar=None,
                          meter_confidence: float = 1.0,
                          params: MoveParams = MoveParams()) -> tuple[KeyPoseResult, MoveAnalysis]:
    """Move boundaries as key poses (mode ``"moves"``), with the reason at every beat, and the
    :class:`MoveAnalysis` they came from (the labels' bars: :func:`.labels.label_segments` ``moves=``).

    Parameters are those of :func:`analyse_moves`. The result's ``speeds`` are the smoothed part
    speeds at the frames (as every mode's), ``candidates`` the boundary times under
    ``"moves"``, ``thresholds`` the parameters that decided.

    Raises
    ------
    InvalidInputError
        No beats, beats not increasing, ``beat_in_bar`` of another length or below 1,
        ``meter_confidence`` outside 0..1, or the errors of :func:`.body.validate_positions`.
    """
    beats_all, _ = _check(params, beat_times_s, beat_in_bar, meter_confidence)
    arrays, n_frames = body.validate_positions(positions, fps=fps)
    fps = float(fps)
    grid_speeds, grid_s, cm_method = body.part_speeds(arrays, fps=fps, sigma_s=params.sigma_s)
    an = analyse_moves(arrays, fps=fps, beat_times_s=beats_all, beat_in_bar=beat_in_bar,
                       meter_confidence=meter_confidence, params=params, _speeds=(grid_speeds, grid_s))
    key_times = an.boundary_times_s
    warnings = []
    if an.beat_times_s.size < 4:
        warnings.append(f"only {an.beat_times_s.size} beat(s) inside the take: no moves can be told apart")
    elif key_times.size == 0:
        warnings.append("no move boundaries: the movement does not change enough between beats")
    position = {int(i): k for k, i in enumerate(an.beat_index)}
    boundary_set = set(int(b) for b in an.boundaries)
    decisions = []
    for i, t in enumerate(beats_all):
        k = position.get(i)
        if k is None:
            reason = f"the beat lies outside the take (0..{(n_frames - 1) / fps:.3f} s)"
            decisions.append(BeatDecision(time_s=float(t), key_pose=False, stopped=(), not_stopped=(), reason=reason))
            continue
        src = "" if an.bar_source == "music" else f", bars from the motion, confidence {an.bar_confidence:.2f}"
        bar = f"bar position {an.bar_position[k]}" + (" (downbeat" + src + ")" if an.bar_position[k] == 1 else "") \
            if an.bar_position[k] else "meter unknown"
        reason = (f"novelty {an.novelty[k]:.2f}, dip depth {an.dip[k]:.2f}, {bar}; score {an.score[k]:.2f}"
                  + (" -> move boundary" if k in boundary_set else f" (boundary needs a peak >= {params.min_score:g})"))
        decisions.append(BeatDecision(time_s=float(t), key_pose=k in boundary_set, stopped=(), not_stopped=(),
                                      reason=reason))
    key_idx = frame_index(key_times, fps=fps, n_frames=n_frames)  # the one rounding rule (core/timebase.py)
    key_idx, first = np.unique(key_idx, return_index=True)
    thresholds = {"analysis_rate_hz": float(1.0 / (grid_s[1] - grid_s[0])), "min_score": float(params.min_score),
                  "min_move_beats": float(params.min_move_beats), "dip_weight": float(params.dip_weight),
                  "bar_weight": float(params.bar_weight), "bar_confidence": float(an.bar_confidence)}
    return KeyPoseResult(
        key_pose_times_s=key_times[first],
        key_pose_indices=key_idx,
        segments=segments_from_keys(key_idx, n_frames),
        beats=tuple(decisions),
        speeds={p: body.at_frames(grid_speeds[p], grid_s, n_frames=n_frames, fps=fps) for p in PARTS},
        candidates={"moves": key_times},
        thresholds=thresholds,
        fps=fps,
        mode=MODE,
        cm_method=cm_method,
        warnings=tuple(warnings),
    ), an


__all__ = [
    "detect_moves",
    "detect_moves_analysed",
    "analyse_moves",
    "MoveAnalysis",
    "foote_novelty",
    "speed_dip",
    "MODE",
]
