"""Key poses and primitive motions from part speeds and beats (paper §3.2, §4.2): the pipeline.

positions -> gaps, outliers, smoothing chosen from the noise (:mod:`.cleaning`) -> smoothed speeds
on a fixed time grid (:mod:`.body`) -> thresholds per part (:mod:`.thresholds`) -> candidates per
part (:mod:`.candidates`, §3.2.2) -> refinement at each beat (§3.2.3) -> key poses -> segments.
The paper's comparisons (§4.2) are modes of the same function (``KeyPoseParams.mode``):

=============  =====================================  ============================================
mode           parts                                  rule
=============  =====================================  ============================================
``paper``      hands, feet, CM, beats                 a CM candidate AND >= ``min_components``
                                                      moving components stopped in the beat's window
``no_cm``      hands, feet, beats (§4.2.2)            >= ``min_components`` components stopped
``no_music``   hands, feet, CM (§4.2.3)               candidates coinciding within
                                                      ``coincidence_window_s``: CM AND >= ``min_components``
``speed_only`` hands, feet (§4.2.1)                   coinciding candidates: >= ``min_components``
=============  =====================================  ============================================

Moving components (§3.2.3, "L.Hand-R.Hand, L.Hand-Feet etc."): :data:`COMPONENTS` = left hand,
right hand and the feet; the feet component is stopped when BOTH feet are stopped. The per-part
verdicts are kept in :class:`BeatDecision`.

Thresholds (``KeyPoseParams.thresholds``): ``"take"`` (default) from each part's speed peaks in
this take, ``"absolute"`` the paper's m/s. Centre of mass (``KeyPoseParams.cm_frame``): ``"path"``
(default) also relative to the dancer's path: the CM speed is the lower of its world speed and
its speed relative to its drift (:func:`.body.path_drift`: the running median, over
:data:`PATH_BEATS` beat intervals or :data:`PATH_S` in the modes without music, of the CM velocity
while the hands are still), so that a dancer travelling across the floor who holds a pose stops there, and the
feet likewise (a planted foot gliding with the travel is planted); ``"world"`` the paper's world-space CM and feet.
With take thresholds, these rules adapt §3.2.2-3 to dancers unlike the paper's (movements of very
different sizes, slow approaches, long holds of the body's centre): criterion 2 also separates two
stops when the speed between them rises more than ``min_speed`` above both, or when the body moved
between them (a hand or foot above its ``max_speed``; stops then sharing one run below ``min_speed``
each take their share of it); a candidate sits at the centre of the stillness of its stop; a hand
or the CM is stopped at a beat when a candidate lies in the beat's window, or when a stop of it
reaches the window of the beat nearest to its candidate (a stop lasting past its beat is not also
the next beat's: a slow start after a hold is no new stop); and in the music modes the body must rest
as a whole at one instant of the window (the paper's "stop at the same time": the CM and
``min_components`` components each in one of their stops at the same sample,
:func:`.candidates.body_stopped`), not each part at its own moment; and a dip of the CM at a walking
step is no stop of it: when, during the dip or the beat's window centred on it, one foot lands
while the other is planted and the CM travels on over the window (its displacement there, in the
world or relative to its support, the stiller foot, above ``min_speed`` per second:
:meth:`.travel.CmFrames.net_speed`; in the modes without music, over ``coincidence_window_s``), so
that a dancer who walks between holds, slowing at each step, has no key pose there. The key
pose's time stays the beat; the pose held there is at the window's stillest instant
(``pose_times_s``, :mod:`.pose_times`).
The paper's absolute thresholds keep the rules as printed.
Gaps (untracked frames) are never a stop nor motion: there the speed is held between the part's
two thresholds, feet are not planted, rise/decay points at a gap's edge do not count, and a beat
in a gap is never a key pose.

Frame rate: every take is analysed on the same fixed grid of :data:`body.ANALYSIS_RATE_HZ`
(positions interpolated onto it), so candidates and decisions do not depend on the frame rate;
speeds are reported at the take's frames.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import replace

import numpy as np
from scipy.ndimage import binary_dilation

from . import body, cleaning
from .candidates import (
    COMPONENTS,
    FEET,
    body_stopped,
    coincidences,
    foot_events,
    held_runs,
    held_within,
    stop_candidates,
    stopped_at,
    stopped_components,
    stops_reaching,
)
from .cleaning import Cleaning
from .errors import InvalidInputError
from .keypose_result import BeatDecision, KeyPoseResult
from .params import MODE_TRAITS, PARTS, STOP_MODES, KeyPoseParams
from .pose_times import body_stillness, held_pose_times
from .thresholds import part_thresholds
from .timebase import frame_index
from .validate import check_beats, check_params

MOVING_PARTS = ("hand_l", "hand_r", "foot_l", "foot_r")
_HAND_LIKE = ("hand_l", "hand_r", "cm")
MUSIC_MODES = tuple(m for m in STOP_MODES if MODE_TRAITS[m].uses_music)
#: ``cm_frame="path"``: window of the dancer's drift (:func:`.body.path_drift`), in beat
#: intervals (two 4-beat bars), and in seconds in the modes without music (or without beats).
PATH_BEATS = 8.0
PATH_S = 4.0


# ----------------------------------------------------------------------------------- the API
def detect_key_poses(positions: Mapping[str, np.ndarray], *, fps: float, beat_times_s=None,
                     params: KeyPoseParams = KeyPoseParams(),
                     progress: Callable[[float], None] | None = None) -> KeyPoseResult:
    """Detect key poses (stops of the whole body on the beat) and segment the take (§3.2).

    Parameters
    ----------
    positions : mapping role -> np.ndarray [shape=(n_frames, 3)]
        World positions in metres, z up, time 0 at frame 0; NaN or an exact ``(0, 0, 0)`` marks an
        untracked frame (a gap). Required roles :data:`dance_keypose.core.body.REQUIRED_ROLES`;
        optional :data:`~.body.CM_ROLES` refine the centre of mass.
    fps : float >= :data:`dance_keypose.core.body.MIN_FPS`
        Frame rate of ``positions``.
    beat_times_s : array-like [shape=(n_beats,)], optional
        Beat times in seconds; required by the ``paper`` and ``no_cm`` modes, reported on (but not
        used for the decision) by ``no_music`` and ``speed_only``.
    params : KeyPoseParams
    progress : callable(fraction), optional
        Called with 0..1 as the stages finish.

    Returns
    -------
    KeyPoseResult

    Raises
    ------
    InvalidInputError
        inf, fewer than two frames, fewer than two tracked frames, a missing role, ``fps`` below
        ``body.MIN_FPS``, contradicting or non-numeric parameters, a music mode without beats,
        beats not 1-D or not increasing.
    """
    check_params(params)
    arrays, n_frames = body.validate_positions(positions, fps=fps)
    fps = float(fps)
    mode = params.mode
    if mode in MUSIC_MODES and beat_times_s is None:
        raise InvalidInputError(f"mode {mode!r} refines with the music and needs beat_times_s; "
                                f"use mode 'no_music' or 'speed_only' without beats")
    beats = np.zeros(0) if beat_times_s is None else check_beats(beat_times_s)
    cleaned, cleaned_by = cleaning.clean(arrays, fps=fps, required=body.REQUIRED_ROLES,
                                         base_sigma_s=float(params.sigma_s))
    if (~cleaned_by.gap_frames).sum() < 2:
        raise InvalidInputError(f"the body is tracked in {int((~cleaned_by.gap_frames).sum())} of {n_frames} "
                                "frames (NaN or (0, 0, 0) positions of a required role): nothing to analyse")
    warnings = cleaning.notes(cleaned_by)
    path_s = None
    if params.cm_frame == "path":
        path_s = (PATH_BEATS * float(np.median(np.diff(beats)))
                        if beats.size >= 2 and mode in MUSIC_MODES else PATH_S)

    # §3.2.1 on the fixed analysis grid: the same samples whatever the take's frame rate
    grid_speeds, grid_s, cm_method, cm_frames = body.part_speeds(cleaned, fps=fps, sigma_s=cleaned_by.sigma_s,
                                                                 path_s=path_s, with_frames=True)
    rate = 1.0 / (grid_s[1] - grid_s[0])  # samples per second of the grid
    speeds = {p: body.at_frames(grid_speeds[p], grid_s, n_frames=n_frames, fps=fps) for p in PARTS}
    valid = _valid_on_grid(cleaned_by, grid_s, fps=fps, rate=rate)
    if progress:
        progress(0.5)
    thr = part_thresholds(params, grid_speeds, valid, rate_hz=rate)
    thr.update({"analysis_rate_hz": float(rate), "coincidence_window_s": params.coincidence_window_s,
                "window_fraction": params.window_fraction, "gap_frames": float(cleaned_by.gap_frames.sum()),
                "outliers": float(sum(cleaned_by.outliers.values()))})
    thr.update({f"sigma_s/{r}": s for r, s in cleaned_by.sigma_s.items()})
    if path_s is not None:
        thr["path_s"] = path_s
    lo = {p: thr[f"min_speed_mps/{p}"] for p in PARTS}
    hi = {p: thr[f"max_speed_mps/{p}"] for p in PARTS}
    # in a gap the speed sits between the thresholds: neither a stop nor a maximum between stops
    analysed = {p: np.where(valid, grid_speeds[p], 0.5 * (lo[p] + hi[p])) for p in PARTS}

    # beat windows (§3.2.3): a fraction of the local beat interval
    if beats.size >= 2:
        iv = np.diff(beats)
        local_iv = np.concatenate([[iv[0]], 0.5 * (iv[:-1] + iv[1:]), [iv[-1]]])
        half_s = params.window_fraction * local_iv
        thr["window_s"] = float(np.median(half_s))
    else:
        half_s = np.full(beats.size, params.coincidence_window_s)
        thr["window_s"] = float(params.coincidence_window_s)
        if beats.size == 1:
            warnings.append("only one beat: the beat window falls back to coincidence_window_s")
    # §3.2.2 candidates
    candidates: dict[str, np.ndarray] = {}
    planted: dict[str, np.ndarray] = {}
    near_gap = binary_dilation(~valid, iterations=2)
    take = params.thresholds == "take"
    extents = {}  # take thresholds: each stop's candidate, first and last time (s)
    # take thresholds, criterion 2: minima with a movement of the body between them are two stops
    moved = np.any([analysed[p] > hi[p] for p in MOVING_PARTS], axis=0) if take else None
    landings = {}  # each foot's decay points: where a step of it ends
    for part in FEET:
        rises, landings[part], planted[part] = foot_events(analysed[part], fps=rate, min_speed_mps=lo[part],
                                                           foot_length_m=thr["foot_length_m"])
        planted[part] &= valid
        events = np.sort(np.concatenate([rises, landings[part]]))
        candidates[part] = grid_s[events[~near_gap[events]]]
    for part in _HAND_LIKE:
        rise = thr.get(f"min_rise_mps/{part}")  # take thresholds (see .thresholds)
        idx, a, b = stop_candidates(analysed[part], min_speed_mps=lo[part], max_speed_mps=hi[part],
                                    min_rise_mps=rise, centre="run" if rise is None else "stillness",
                                    moved=moved, extents=True)
        if take and part == "cm":  # a dip of the CM at a walking step is no stop
            on_beats = mode in MUSIC_MODES and beats.size > 0  # else the no-music window
            step = _walking_steps(cm_frames, idx, a, b, beats if on_beats else np.zeros(1),
                                  half_s if on_beats else np.full(1, params.coincidence_window_s),
                                  landings, planted, rate=rate, min_speed_mps=lo["cm"])
            idx, a, b = idx[~step], a[~step], b[~step]
        candidates[part] = grid_s[idx]
        extents[part] = (grid_s[idx], a / rate, (b - 1) / rate)

    # take thresholds: a hand or the CM is stopped at a beat when one of its stops (the run below
    # min_speed holding a candidate) overlaps the window, each stop serving only the beat nearest its
    # candidate; and the body must rest as a whole at one instant of the window: the CM and the
    # components each in one of their stops (hands: runs holding a candidate) there
    held = ({p: held_runs(analysed[p], np.rint(candidates[p] * rate).astype(np.int64), min_speed_mps=lo[p])
             for p in _HAND_LIKE} if take else None)
    stopped_at_beat = stopped_at(beats, half_s, candidates, planted, grid_s)
    for part in _HAND_LIKE if take else ():  # a lasting stop (hand or CM), on its own beat
        stopped_at_beat[part] |= stops_reaching(beats, half_s, *extents[part])

    still = body_stillness(analysed, hi)  # the held pose: the stillest instant of the window (.pose_times)
    if mode in MUSIC_MODES:
        beat_idx = np.clip(np.rint(beats * rate).astype(int), 0, valid.size - 1)
        rest = (body_stopped(held, planted, min_components=params.min_components, with_cm=MODE_TRAITS[mode].uses_cm)
                & valid if take else valid)
        key_times, decisions = _refine_with_beats(beats, stopped_at_beat, mode, params.min_components,
                                                  (n_frames - 1) / fps, ~valid[beat_idx],
                                                  held_within(rest, grid_s, beats, half_s) if take else None)
        on_beat = np.array([d.key_pose for d in decisions], dtype=bool)
        pose_times = held_pose_times(key_times, half_s[on_beat], still, grid_s, rest)
    else:
        key_times = coincidences(candidates, planted, grid_s, MODE_TRAITS[mode].uses_cm, params.min_components,
                                 params.coincidence_window_s)
        decisions = _report_beats(beats, half_s, stopped_at_beat, key_times, mode)
        pose_times = held_pose_times(key_times, params.coincidence_window_s, still, grid_s, valid)
    if progress:
        progress(0.9)

    if beats.size == 0 and mode in MUSIC_MODES:
        warnings.append("no beats given: no key poses can be placed")
    if all(float(np.max(grid_speeds[p][valid])) <= hi[p] for p in PARTS):  # stillness is no stop (§3.2.2, criterion 2)
        key_times = pose_times = np.zeros(0)
        decisions = tuple(replace(d, key_pose=False, reason="the body never moves faster than max_speed_mps")
                          for d in decisions)
        warnings.append(f"the body never moves faster than max_speed_mps={thr['max_speed_mps']:.3g} m/s: "
                        "no key poses")
    elif key_times.size == 0:
        warnings.append("no key poses: the body never stops as a whole"
                        + (" on a beat" if mode in MUSIC_MODES else ""))
    key_idx = frame_index(key_times, fps=fps, n_frames=n_frames)  # the one rounding rule (core/timebase.py)
    key_idx, first = np.unique(key_idx, return_index=True)
    key_times, pose_times = key_times[first], pose_times[first]
    if progress:
        progress(1.0)
    return KeyPoseResult(
        key_pose_times_s=key_times, key_pose_indices=key_idx, segments=segments_from_keys(key_idx, n_frames),
        beats=decisions, speeds=speeds, candidates=candidates, thresholds=thr, fps=fps, mode=mode,
        cm_method=cm_method, warnings=tuple(warnings), cleaning=cleaned_by, pose_times_s=pose_times)


def _valid_on_grid(cleaned_by: Cleaning, grid_s: np.ndarray, *, fps: float, rate: float) -> np.ndarray:
    """``(n_grid,)`` False on grid samples touched by a gap, widened by two smoothing sigmas."""
    gap = cleaned_by.gap_frames
    if not gap.any():
        return np.ones(grid_s.size, dtype=bool)
    touched = np.interp(grid_s, np.arange(gap.size) / fps, gap.astype(float)) > 0
    widen = int(np.ceil(2.0 * max(cleaned_by.sigma_s.values(), default=0.0) * rate))
    return ~(binary_dilation(touched, iterations=widen) if widen > 0 else touched)


def _walking_steps(frames, idx, start, stop, beats, half_s, landings, planted, *, rate,
                   min_speed_mps) -> np.ndarray:
    """``(n_stops,)`` bool: the CM's stops (candidates ``idx``, runs ``[start, stop)``, grid samples)
    that are a walking step: during the stop or the window centred on it (the half-width of the
    nearest beats' windows; ``beats``, ``half_s`` of one value each: one width everywhere) one foot
    lands (a decay point) while the other is planted, and the CM travels on -- its displacement over
    the window, in the world or relative to its support (:meth:`.travel.CmFrames.net_speed`), is
    above ``min_speed_mps`` per second."""
    if idx.size == 0:
        return np.zeros(0, dtype=bool)
    half = np.interp(idx / rate, beats, half_s)
    h = np.maximum(np.rint(half * rate).astype(np.int64), 1)
    n = frames.world.shape[0]
    lo, hi = np.clip(idx - h, 0, n), np.clip(idx + h + 1, 0, n)
    spans = list(zip(np.minimum(lo, start), np.maximum(hi, stop)))
    lands = {f: np.array([np.any((d >= a) & (d < b)) for a, b in spans]) for f, d in landings.items()}
    onto = np.zeros(idx.size, dtype=bool)  # exactly one foot lands, the other down when it does
    for f, g in (FEET, FEET[::-1]):
        d = landings[f]
        down = np.array([np.any(planted[g][d[(d >= a) & (d < b)]]) for a, b in spans])
        onto |= lands[f] & ~lands[g] & down
    return onto & (frames.net_speed(lo, hi, rate) > min_speed_mps)


def _refine_with_beats(beats, stopped_at_beat, mode, min_components, last_s, untracked, at_rest=None):
    """§3.2.3: a beat is a key pose when the CM stops AND >= ``min_components`` moving components stop
    (given ``at_rest``, ``(n_beats,)`` bool, take thresholds: and they rest at one instant of the window)."""
    decisions = []
    keys = []
    use_cm = MODE_TRAITS[mode].uses_cm
    tested = MOVING_PARTS + (("cm",) if use_cm else ())
    comp = stopped_components(stopped_at_beat)
    for i, t in enumerate(beats):
        stopped = tuple(p for p in tested if stopped_at_beat[p][i])
        not_stopped = tuple(p for p in tested if not stopped_at_beat[p][i])
        comps = tuple(c for c in COMPONENTS if comp[c][i])
        if not 0.0 <= t <= last_s:
            ok, reason = False, f"the beat lies outside the take (0..{last_s:.3f} s)"
        elif untracked[i]:
            ok, reason = False, "the body is untracked at this beat (a gap in the capture)"
        elif use_cm and "cm" not in stopped:
            ok, reason = False, "the centre of mass did not stop"
        elif len(comps) < min_components:
            ok = False
            reason = (f"{len(comps)} moving component(s) stopped"
                      + (f" ({', '.join(comps)})" if comps else "") + f", {min_components} needed")
        elif at_rest is not None and not at_rest[i]:
            ok, reason = False, (("the CM and " if use_cm else "") + f"{len(comps)} moving components stopped "
                                 f"({', '.join(comps)}), but never at one instant of the window")
        else:
            ok = True
            reason = ("CM and " if use_cm else "") + f"{len(comps)} moving components stopped ({', '.join(comps)})"
        if ok:
            keys.append(t)
        decisions.append(BeatDecision(time_s=float(t), key_pose=ok, stopped=stopped,
                                      not_stopped=not_stopped, reason=reason, components=comps))
    return np.asarray(keys, dtype=float), tuple(decisions)


def _report_beats(beats, half_s, stopped_at_beat, key_times, mode):
    """Per-beat report for the modes that do not use the music (the decision is not the beat's)."""
    decisions = []
    comp = stopped_components(stopped_at_beat)
    for i, t in enumerate(beats):
        near = key_times.size and np.min(np.abs(key_times - t)) <= half_s[i]
        stopped = tuple(p for p in PARTS if stopped_at_beat[p][i])
        not_stopped = tuple(p for p in PARTS if not stopped_at_beat[p][i])
        reason = (f"mode {mode!r} ignores the music; "
                  + ("a key pose lies within the window" if near else "no key pose within the window"))
        decisions.append(BeatDecision(time_s=float(t), key_pose=bool(near), stopped=stopped,
                                      not_stopped=not_stopped, reason=reason,
                                      components=tuple(c for c in COMPONENTS if comp[c][i])))
    return tuple(decisions)


def segments_from_keys(key_indices: np.ndarray, n_frames: int) -> tuple:
    """Inclusive ``(start, end)`` sample ranges covering ``0..n_frames-1``, ending at each key pose.

    >>> segments_from_keys(np.array([3, 7]), 10)
    ((0, 3), (4, 7), (8, 9))
    """
    bounds = [int(k) for k in np.unique(key_indices) if 0 <= k < n_frames]
    segs = []
    start = 0
    for k in bounds:
        segs.append((start, k))
        start = k + 1
    if start <= n_frames - 1:
        segs.append((start, n_frames - 1))
    return tuple(segs)


__all__ = ["detect_key_poses", "KeyPoseResult", "BeatDecision", "stop_candidates", "foot_events",
           "segments_from_keys", "MOVING_PARTS", "COMPONENTS", "MUSIC_MODES", "PATH_BEATS"]
