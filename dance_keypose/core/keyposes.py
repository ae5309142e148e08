"""Key poses and primitive motions from part speeds and beats (paper §3.2.2-§3.2.3, §4.2).

Pipeline: positions -> smoothed speeds on a fixed time grid (:mod:`.body`) -> candidates per part
(§3.2.2) -> refinement at each beat (§3.2.3) -> key poses -> segments. The paper's comparisons
(§4.2) are modes of the same function (``KeyPoseParams.mode``):

=============  =====================================  ============================================
mode           parts                                  rule
=============  =====================================  ============================================
``paper``      hands, feet, CM, beats                 a CM candidate AND >= ``min_parts`` moving
                                                      components stopped within the beat's window
``no_cm``      hands, feet, beats (§4.2.2)            >= ``min_parts`` moving components stopped
``no_music``   hands, feet, CM (§4.2.3)               candidates coinciding within
                                                      ``coincidence_window_s``: CM AND >= ``min_parts``
``speed_only`` hands, feet (§4.2.1)                   coinciding candidates: >= ``min_parts``
=============  =====================================  ============================================

Moving components (§3.2.3, "L.Hand-R.Hand, L.Hand-Feet etc."): :data:`COMPONENTS` = left hand,
right hand and the feet; the feet component is stopped when BOTH feet are stopped. The per-part
verdicts are kept in :class:`BeatDecision` (``stopped`` / ``not_stopped`` list parts,
``components`` the stopped components).

Candidates of hands and CM (§3.2.2, Fig. 5): criterion 1, local speed minima below
``min_speed_mps``; criterion 2, successive candidates must have a speed maximum above
``max_speed_mps`` between them -- minima without such a maximum between them belong to one stop and
are merged into one candidate. Placement rule: a stop's candidate is the middle of the run of
samples below ``min_speed_mps`` that holds the stop's deepest minimum (in a held pose, noise makes
many minima; the run below the threshold is the hold, and its middle is the hold's centre).
A hand or the CM is stopped at a beat when one of its candidates lies within the beat's window
(``|candidate - beat| <= half-window``, §3.2.3); a dip below ``min_speed_mps`` that criterion 2
merged into an earlier stop is NOT a stop.

Candidates of a foot (§3.2.2, Fig. 6): the rise and decay points of its speed (crossing
``min_speed_mps`` up and down) whose area between them -- the distance moved -- exceeds
``foot_length_m``. A foot is stopped at a beat when it is planted at the beat (after a decay and
before the next rise, including a foot planted for the whole take) or has a rise or decay point
within the beat's window.

Without music (``no_music``, ``speed_only``) the candidates of every part the mode uses (hands,
the feet's rise/decay points, and the CM in ``no_music``) are clustered: a cluster starts at the
earliest unused candidate and takes every candidate up to ``coincidence_window_s`` later; its time
is the median of its candidates. A hand (or the CM) is stopped in a cluster when one of its
candidates is in it; the feet when both feet are stopped at the cluster's time (planted there, or a
rise/decay point within ``coincidence_window_s``). A cluster is a key pose when >= ``min_parts``
components (and, in ``no_music``, the CM) are stopped.

Frame rate: every take is analysed on the same fixed grid of :data:`body.ANALYSIS_RATE_HZ`
(positions interpolated onto it), so candidates and decisions do not depend on the frame rate;
speeds are reported at the take's frames. ``KeyPoseParams.auto_thresholds`` scales each part's
speed thresholds (and the foot length) by the 75th percentile of that part's speed over
:data:`REFERENCE_P75_MPS`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Callable, Mapping

import numpy as np
from scipy.signal import find_peaks

from . import body
from .errors import InvalidInputError
from .params import MODES, PARTS, KeyPoseParams

MOVING_PARTS = ("hand_l", "hand_r", "foot_l", "foot_r")
#: Moving body components of the §3.2.3 rule; ``feet`` stands for both feet together.
COMPONENTS = ("hand_l", "hand_r", "feet")
_HAND_LIKE = ("hand_l", "hand_r", "cm")
_FEET = ("foot_l", "foot_r")
MUSIC_MODES = ("paper", "no_cm")

#: ``auto_thresholds``: 75th percentile of each part's speed (m/s) in a take that the default
#: thresholds suit (the synthetic folk dancer, ``clean`` scenario, seeds 0-2, rounded).
REFERENCE_P75_MPS = {"hand_l": 1.0, "hand_r": 1.0, "foot_l": 1.05, "foot_r": 1.05, "cm": 0.97}
#: ``auto_thresholds``: bounds of the scale factor applied to the speed and length thresholds.
AUTO_SCALE_RANGE = (0.2, 5.0)


def _frozen(arr, dtype) -> np.ndarray:
    out = np.array(arr, dtype=dtype)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class BeatDecision:
    """The refinement's verdict at one beat (§3.2.3).

    ``stopped`` / ``not_stopped`` list the parts tested (:data:`~.params.PARTS`); ``components``
    the moving components (:data:`COMPONENTS`) found stopped.
    """

    time_s: float
    key_pose: bool
    stopped: tuple
    not_stopped: tuple
    reason: str
    components: tuple = ()


@dataclass(frozen=True)
class KeyPoseResult:
    """Key poses, segments and the evidence behind them (see ``docs/ARCHITECTURE.md``).

    Every array is read-only, and ``speeds``, ``candidates`` and ``thresholds`` are read-only
    mappings.

    Attributes
    ----------
    key_pose_times_s : np.ndarray [shape=(n_key,)], seconds from frame 0
    key_pose_indices : np.ndarray [shape=(n_key,), int], nearest sample index
    segments : tuple of (start, end) inclusive sample ranges covering the take, each ending at a
        key pose except the last, which ends at the last sample
    beats : tuple[BeatDecision, ...], one per beat given (empty without beats)
    speeds : mapping part -> np.ndarray [shape=(n_frames,)], smoothed speed in m/s at the frames
    candidates : mapping part -> np.ndarray, candidate times in s (feet: rise and decay points)
    thresholds : mapping name -> float, effective thresholds after auto scaling
    fps : float
    mode : str
    cm_method : str
    warnings : tuple[str, ...]
    """

    key_pose_times_s: np.ndarray
    key_pose_indices: np.ndarray
    segments: tuple
    beats: tuple
    speeds: Mapping[str, np.ndarray]
    candidates: Mapping[str, np.ndarray]
    thresholds: Mapping[str, float]
    fps: float
    mode: str
    cm_method: str
    warnings: tuple = field(default_factory=tuple)

    def __post_init__(self):
        object.__setattr__(self, "key_pose_times_s", _frozen(self.key_pose_times_s, np.float64))
        object.__setattr__(self, "key_pose_indices", _frozen(self.key_pose_indices, np.int64))
        for name in ("speeds", "candidates"):
            frozen = {k: _frozen(v, np.float64) for k, v in getattr(self, name).items()}
            object.__setattr__(self, name, MappingProxyType(frozen))
        object.__setattr__(self, "thresholds", MappingProxyType(dict(self.thresholds)))


# --------------------------------------------------------------------------------------- checks
def _check_params(params: KeyPoseParams) -> None:
    if params.mode not in MODES:
        raise InvalidInputError(f"mode must be one of {MODES}, got {params.mode!r}")
    for name in ("sigma_s", "min_speed_mps", "max_speed_mps", "foot_length_m", "window_fraction",
                 "coincidence_window_s"):
        value = getattr(params, name)
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise InvalidInputError(f"KeyPoseParams.{name} must be a number, got {value!r}")
    mp = params.min_parts
    if isinstance(mp, bool) or not isinstance(mp, (int, np.integer)):
        raise InvalidInputError(f"KeyPoseParams.min_parts must be a whole number of moving components "
                                f"(1..{len(COMPONENTS)}: {', '.join(COMPONENTS)}), got {mp!r}")
    checks = (
        ("sigma_s", params.sigma_s, params.sigma_s >= 0),
        ("min_speed_mps", params.min_speed_mps, params.min_speed_mps > 0),
        ("max_speed_mps", params.max_speed_mps, params.max_speed_mps > 0),
        ("foot_length_m", params.foot_length_m, params.foot_length_m >= 0),
        ("window_fraction", params.window_fraction, 0 < params.window_fraction <= 0.5),
        ("coincidence_window_s", params.coincidence_window_s, params.coincidence_window_s > 0),
        ("min_parts", mp, 1 <= mp <= len(COMPONENTS)),
    )
    for name, value, ok in checks:
        if not (np.isfinite(value) and ok):
            extra = f" (moving components: {', '.join(COMPONENTS)})" if name == "min_parts" else ""
            raise InvalidInputError(f"KeyPoseParams.{name} is out of range: {value!r}{extra}")
    if params.max_speed_mps <= params.min_speed_mps:
        raise InvalidInputError(
            f"KeyPoseParams.max_speed_mps ({params.max_speed_mps}) must exceed min_speed_mps "
            f"({params.min_speed_mps}): a stop is a minimum below the low threshold between maxima above the high one")


def _check_beats(beat_times_s) -> np.ndarray:
    try:
        beats = np.asarray(beat_times_s, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidInputError(f"beat_times_s must be a 1-D array of seconds, got {beat_times_s!r:.80}") from None
    if beats.ndim != 1:
        raise InvalidInputError(f"beat_times_s must be 1-D (n_beats,), got shape {beats.shape}")
    if not np.all(np.isfinite(beats)):
        raise InvalidInputError("beat_times_s contains NaN or inf")
    if beats.size > 1 and np.any(np.diff(beats) <= 0):
        raise InvalidInputError("beat_times_s must be strictly increasing")
    return beats


# ---------------------------------------------------------------------------------- candidates
def _runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end (inclusive) indices of the runs of True in ``mask``."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1) - 1
    return starts, ends


def stop_candidates(speed_mps: np.ndarray, *, min_speed_mps: float, max_speed_mps: float) -> np.ndarray:
    """Candidate stops of a hand or the CM (§3.2.2, criteria 1 and 2), as sample indices.

    Criterion 1: local minima of the speed (``scipy.signal.find_peaks`` on ``-speed``; an end of
    the take counts when the speed rises or falls away from it) below ``min_speed_mps``.
    Criterion 2: successive minima without a maximum above ``max_speed_mps`` between them are one
    stop. Placement: a stop's candidate is the middle of the run of samples below
    ``min_speed_mps`` that holds its deepest minimum (in a held pose noise makes many minima; the
    run is the hold).

    Parameters
    ----------
    speed_mps : np.ndarray [shape=(n,)], m/s on a uniform time grid
    min_speed_mps, max_speed_mps : float, m/s

    Returns
    -------
    np.ndarray [shape=(n_candidates,), int], increasing
    """
    speed_mps = np.asarray(speed_mps, dtype=np.float64)
    minima, _ = find_peaks(-speed_mps, height=-min_speed_mps)  # criterion 1
    ends_of_take = [i for i in (0, speed_mps.size - 1) if speed_mps.size and speed_mps[i] < min_speed_mps]
    minima = np.union1d(minima, ends_of_take).astype(int)
    if minima.size == 0:
        return np.zeros(0, dtype=int)
    # criterion 2: the maximum between successive minima
    between = np.maximum.reduceat(speed_mps, minima)[:-1] if minima.size > 1 else np.zeros(0)
    group_id = np.concatenate([[0], np.cumsum(between > max_speed_mps)])
    order = np.lexsort((speed_mps[minima], group_id))
    first = np.concatenate([[True], np.diff(group_id[order]) != 0])
    deepest = minima[order[first]]
    # the run below min_speed around each deepest minimum
    starts, ends = _runs(speed_mps < min_speed_mps)
    run = np.searchsorted(starts, deepest, side="right") - 1
    return np.sort((starts[run] + ends[run]) // 2).astype(int)


def foot_events(speed_mps: np.ndarray, *, fps: float, min_speed_mps: float,
                foot_length_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rise and decay points of a foot and its planted samples (§3.2.2, Fig. 6).

    A step runs from a rise (speed crosses ``min_speed_mps`` upwards) to the next decay; it counts
    when the distance moved, the area under the speed curve between them, exceeds
    ``foot_length_m``. Everything outside the counted steps is planted.

    Parameters
    ----------
    speed_mps : np.ndarray [shape=(n,)], m/s
    fps : float > 0, samples per second of ``speed_mps``
    min_speed_mps : float, m/s
    foot_length_m : float, m

    Returns
    -------
    rises, decays : np.ndarray [int], sample indices of the counted steps
    planted : np.ndarray [shape=(n,), bool]
    """
    starts, ends = _runs(speed_mps >= min_speed_mps)
    planted = np.ones(speed_mps.size, dtype=bool)
    if starts.size == 0:
        return starts, ends, planted
    cum = np.concatenate([[0.0], np.cumsum(speed_mps)]) / fps  # m/s * s = m
    area_m = cum[ends + 1] - cum[starts]
    keep = area_m > foot_length_m
    starts, ends = starts[keep], ends[keep]
    marks = np.zeros(speed_mps.size + 1, dtype=np.int64)
    np.add.at(marks, starts, 1)
    np.add.at(marks, ends + 1, -1)
    planted = np.cumsum(marks[:-1]) == 0
    return starts, ends, planted


def _nearest_distance(points_s: np.ndarray, times_s: np.ndarray) -> np.ndarray:
    """For each time, the distance (s) to the nearest of the sorted ``points_s`` (inf if none)."""
    near = np.full(times_s.size, np.inf)
    if points_s.size == 0 or times_s.size == 0:
        return near
    j = np.searchsorted(points_s, times_s)
    for k in (j - 1, j):
        ok = (k >= 0) & (k < points_s.size)
        near[ok] = np.minimum(near[ok], np.abs(points_s[k[ok]] - times_s[ok]))
    return near


def _planted_at(planted: np.ndarray, grid_s: np.ndarray, times_s: np.ndarray) -> np.ndarray:
    """Whether the foot is planted at the grid sample nearest to each time (False outside the take)."""
    rate = 1.0 / (grid_s[1] - grid_s[0])
    idx = np.rint(np.asarray(times_s) * rate).astype(np.int64)
    inside = (idx >= 0) & (idx < planted.size)
    out = np.zeros(idx.size, dtype=bool)
    out[inside] = planted[idx[inside]]
    return out


def _stopped_at(times_s, half_s, candidates, planted, grid_s) -> dict:
    """Per part, whether it is stopped at each time (§3.2.3), ``part -> (n,) bool``.

    Hands and CM: a candidate within ``half_s``. Feet: planted at the time, or a rise/decay point
    within ``half_s``.
    """
    times_s = np.asarray(times_s, dtype=float)
    out = {p: _nearest_distance(candidates[p], times_s) <= half_s for p in PARTS}
    for p in _FEET:
        out[p] |= _planted_at(planted[p], grid_s, times_s)
    return out


def _components(stopped: dict) -> dict:
    """Moving components stopped (:data:`COMPONENTS`): each hand, and the feet when both are."""
    return {"hand_l": stopped["hand_l"], "hand_r": stopped["hand_r"],
            "feet": stopped["foot_l"] & stopped["foot_r"]}


# -------------------------------------------------------------------------------- thresholds
def _effective_thresholds(params: KeyPoseParams, speeds: Mapping[str, np.ndarray]) -> dict:
    """Thresholds per part; with ``auto_thresholds`` each part's are scaled by its own speeds.

    The scale of a part is the 75th percentile of its speed over :data:`REFERENCE_P75_MPS` (hands
    share one scale, feet share one), clipped to :data:`AUTO_SCALE_RANGE`; the foot length scales
    with the feet. Keys: ``min_speed_mps``, ``max_speed_mps``, ``foot_length_m`` (the base values
    times the median scale), ``min_speed_mps/<part>``, ``max_speed_mps/<part>``, ``scale/<part>``,
    ``scale`` (median over the parts), ``coincidence_window_s``, ``window_fraction``.
    """
    scales = {p: 1.0 for p in PARTS}
    if params.auto_thresholds:
        for group in (("hand_l", "hand_r"), ("foot_l", "foot_r"), ("cm",)):
            p75 = float(np.percentile(np.concatenate([speeds[p] for p in group]), 75))
            scale = float(np.clip(p75 / REFERENCE_P75_MPS[group[0]], *AUTO_SCALE_RANGE))
            scales.update({p: scale for p in group})
    median_scale = float(np.median(list(scales.values())))
    thr = {
        "min_speed_mps": params.min_speed_mps * median_scale,
        "max_speed_mps": params.max_speed_mps * median_scale,
        "foot_length_m": params.foot_length_m * scales["foot_l"],
        "coincidence_window_s": params.coincidence_window_s,
        "window_fraction": params.window_fraction,
        "scale": median_scale,
    }
    for p in PARTS:
        thr[f"min_speed_mps/{p}"] = params.min_speed_mps * scales[p]
        thr[f"max_speed_mps/{p}"] = params.max_speed_mps * scales[p]
        thr[f"scale/{p}"] = scales[p]
    return thr


# ----------------------------------------------------------------------------------- the API
def detect_key_poses(positions: Mapping[str, np.ndarray], *, fps: float, beat_times_s=None,
                     params: KeyPoseParams = KeyPoseParams(),
                     progress: Callable[[float], None] | None = None) -> KeyPoseResult:
    """Detect key poses (stops of the whole body on the beat) and segment the take (§3.2).

    Parameters
    ----------
    positions : mapping role -> np.ndarray [shape=(n_frames, 3)]
        World positions in metres, z up, time 0 at frame 0. Required roles
        :data:`dance_keypose.core.body.REQUIRED_ROLES`; optional :data:`~.body.CM_ROLES` refine
        the centre of mass.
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
        NaN or inf, fewer than two frames, a missing role, ``fps`` below ``body.MIN_FPS``,
        contradicting or non-numeric parameters, a music mode without beats, beats not 1-D or not
        increasing.
    """
    _check_params(params)
    arrays, n_frames = body.validate_positions(positions, fps=fps)
    fps = float(fps)
    mode = params.mode
    if mode in MUSIC_MODES and beat_times_s is None:
        raise InvalidInputError(f"mode {mode!r} refines with the music and needs beat_times_s; "
                                f"use mode 'no_music' or 'speed_only' without beats")
    beats = np.zeros(0) if beat_times_s is None else _check_beats(beat_times_s)
    warnings: list[str] = []

    # §3.2.1 on the fixed analysis grid: the same samples whatever the take's frame rate
    grid_speeds, grid_s, cm_method = body.part_speeds(arrays, fps=fps, sigma_s=params.sigma_s)
    rate = 1.0 / (grid_s[1] - grid_s[0])  # samples per second of the grid
    speeds = {p: body.at_frames(grid_speeds[p], grid_s, n_frames=n_frames, fps=fps) for p in PARTS}
    if progress:
        progress(0.5)
    thr = _effective_thresholds(params, grid_speeds)
    thr["analysis_rate_hz"] = float(rate)
    lo = {p: thr[f"min_speed_mps/{p}"] for p in PARTS}
    hi = {p: thr[f"max_speed_mps/{p}"] for p in PARTS}

    # §3.2.2 candidates
    candidates: dict[str, np.ndarray] = {}
    planted: dict[str, np.ndarray] = {}
    for part in _HAND_LIKE:
        idx = stop_candidates(grid_speeds[part], min_speed_mps=lo[part], max_speed_mps=hi[part])
        candidates[part] = grid_s[idx]
    for part in _FEET:
        rises, decays, planted[part] = foot_events(grid_speeds[part], fps=rate, min_speed_mps=lo[part],
                                                   foot_length_m=thr["foot_length_m"])
        candidates[part] = grid_s[np.sort(np.concatenate([rises, decays]))]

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
    stopped_at_beat = _stopped_at(beats, half_s, candidates, planted, grid_s)

    if mode in MUSIC_MODES:
        key_times, decisions = _refine_with_beats(beats, stopped_at_beat, mode, params.min_parts,
                                                  (n_frames - 1) / fps)
    else:
        key_times = _coincidences(candidates, planted, grid_s, mode, params.min_parts,
                                  params.coincidence_window_s)
        decisions = _report_beats(beats, half_s, stopped_at_beat, key_times, mode)
    if progress:
        progress(0.9)

    if beats.size == 0 and mode in MUSIC_MODES:
        warnings.append("no beats given: no key poses can be placed")
    if all(float(np.max(grid_speeds[p])) <= hi[p] for p in PARTS):  # stillness is no stop (§3.2.2, criterion 2)
        key_times = np.zeros(0)
        decisions = tuple(replace(d, key_pose=False, reason="the body never moves faster than max_speed_mps")
                          for d in decisions)
        warnings.append(f"the body never moves faster than max_speed_mps={thr['max_speed_mps']:.3g} m/s: "
                        "no key poses")
    elif key_times.size == 0:
        warnings.append("no key poses: the body never stops as a whole"
                        + (" on a beat" if mode in MUSIC_MODES else ""))
    key_idx = np.clip(np.rint(key_times * fps).astype(int), 0, n_frames - 1)
    key_idx, first = np.unique(key_idx, return_index=True)
    key_times = key_times[first]
    if progress:
        progress(1.0)
    return KeyPoseResult(
        key_pose_times_s=key_times, key_pose_indices=key_idx, segments=segments_from_keys(key_idx, n_frames),
        beats=decisions, speeds=speeds, candidates=candidates, thresholds=thr, fps=fps, mode=mode,
        cm_method=cm_method, warnings=tuple(warnings))


def _refine_with_beats(beats, stopped_at_beat, mode, min_parts, last_s):
    """§3.2.3: a beat is a key pose when the CM stops AND >= ``min_parts`` moving components stop."""
    decisions = []
    keys = []
    use_cm = mode == "paper"
    tested = MOVING_PARTS + (("cm",) if use_cm else ())
    comp = _components(stopped_at_beat)
    for i, t in enumerate(beats):
        stopped = tuple(p for p in tested if stopped_at_beat[p][i])
        not_stopped = tuple(p for p in tested if not stopped_at_beat[p][i])
        comps = tuple(c for c in COMPONENTS if comp[c][i])
        if not 0.0 <= t <= last_s:
            ok, reason = False, f"the beat lies outside the take (0..{last_s:.3f} s)"
        elif use_cm and "cm" not in stopped:
            ok, reason = False, "the centre of mass did not stop"
        elif len(comps) < min_parts:
            ok = False
            reason = (f"{len(comps)} moving component(s) stopped"
                      + (f" ({', '.join(comps)})" if comps else "") + f", {min_parts} needed")
        else:
            ok = True
            reason = ("CM and " if use_cm else "") + f"{len(comps)} moving components stopped ({', '.join(comps)})"
        if ok:
            keys.append(t)
        decisions.append(BeatDecision(time_s=float(t), key_pose=ok, stopped=stopped,
                                      not_stopped=not_stopped, reason=reason, components=comps))
    return np.asarray(keys, dtype=float), tuple(decisions)


def _coincidences(candidates, planted, grid_s, mode, min_parts, window_s):
    """Without music: key poses where candidates coincide within ``window_s``, at their median.

    Clusters start at the earliest unused candidate of any part the mode uses (hands, the feet's
    rise/decay points, and the CM in ``no_music``) and take every such candidate up to
    ``window_s`` later. Hands and CM count when one of their candidates is in the cluster; the
    feet when both are stopped at the cluster's median time (planted there, or a rise/decay point
    within ``window_s``).
    """
    parts = ("hand_l", "hand_r") + _FEET + (("cm",) if mode == "no_music" else ())
    times = np.concatenate([candidates[p] for p in parts])
    labels = np.concatenate([np.full(candidates[p].size, i) for i, p in enumerate(parts)])
    order = np.argsort(times, kind="stable")
    times, labels = times[order], labels[order]
    medians, members = [], []
    i = 0
    while i < times.size:
        j = int(np.searchsorted(times, times[i] + window_s + 1e-9, side="right"))
        members.append(set(parts[k] for k in labels[i:j]))
        medians.append(float(np.median(times[i:j])))
        i = j
    medians = np.asarray(medians, dtype=float)
    feet = _components(_stopped_at(medians, window_s, candidates, planted, grid_s))["feet"]
    keep = [("hand_l" in m) + ("hand_r" in m) + bool(f) >= min_parts and (mode != "no_music" or "cm" in m)
            for m, f in zip(members, feet)]
    return medians[np.asarray(keep, dtype=bool)] if medians.size else medians


def _report_beats(beats, half_s, stopped_at_beat, key_times, mode):
    """Per-beat report for the modes that do not use the music (the decision is not the beat's)."""
    decisions = []
    comp = _components(stopped_at_beat)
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
           "segments_from_keys", "MOVING_PARTS", "COMPONENTS", "MUSIC_MODES"]
