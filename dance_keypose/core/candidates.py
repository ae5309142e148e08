"""Stop candidates per part and whether a part is stopped at a time (paper §3.2.2-§3.2.3).

Candidates of hands and CM (§3.2.2, Fig. 5): criterion 1, local speed minima below
``min_speed_mps``; criterion 2, successive candidates must have a speed maximum above
``max_speed_mps`` between them -- minima without such a maximum between them belong to one stop and
are merged into one candidate (with take thresholds, minima are also separate stops when the
speed between rises more than ``min_speed_mps`` above both: a slow movement from one hold to the
next, whatever its peak, and when the body moved between them: a hand or a foot above its own
``max_speed_mps``). Placement rule: a stop's candidate lies in the run of samples below
``min_speed_mps`` that holds the stop's deepest minimum (in a held pose, noise makes many minima;
the run below the threshold is the hold): at its middle with the paper's absolute thresholds, at
the centre of its stillness with take thresholds (each sample weighted by how far below the
threshold it is: a slow approach or departure at the run's edge barely moves it).
A hand or the CM is stopped at a beat when one of its candidates lies within the beat's window
(``|candidate - beat| <= half-window``, §3.2.3); a dip below ``min_speed_mps`` that criterion 2
merged into an earlier stop is NOT a stop. With take thresholds a stop lasts: a hand or the CM
is stopped at a beat also when one of its stops (the run below ``min_speed_mps`` holding a
candidate, :func:`held_runs`) reaches into the window of the beat nearest to its candidate
(:func:`stops_reaching`: a stop that lasts is stopped on its own beat, never on the next -- a
movement starting slowly after a hold is no new stop); and the body must be at rest as a whole at one instant of the
window
(:func:`body_stopped`): the CM and the components at rest at the same sample, not each at its
own moment of the window (a hand stopping a quarter beat before the beat while the feet stop a
quarter beat after it is no key pose).

Candidates of a foot (§3.2.2, Fig. 6): the rise and decay points of its speed (crossing
``min_speed_mps`` up and down) whose area between them -- the distance moved -- exceeds
``foot_length_m``. A foot is stopped at a beat when it is planted at the beat (after a decay and
before the next rise, including a foot planted for the whole take) or has a rise or decay point
within the beat's window.

Without music (``no_music``, ``speed_only``) the candidates of every part the mode uses are
clustered (:func:`coincidences`): a cluster starts at the earliest unused candidate and takes
every candidate up to ``coincidence_window_s`` later; its time is the median of its candidates.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import find_peaks

from .params import PARTS

#: Moving body components of the §3.2.3 rule; ``feet`` stands for both feet together.
COMPONENTS = ("hand_l", "hand_r", "feet")
FEET = ("foot_l", "foot_r")


def _runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end (inclusive) indices of the runs of True in ``mask``."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1) - 1
    return starts, ends


def stop_candidates(speed_mps: np.ndarray, *, min_speed_mps: float, max_speed_mps: float,
                    min_rise_mps: float | None = None, centre: str = "run",
                    moved: np.ndarray | None = None, extents: bool = False):
    """Candidate stops of a hand or the CM (§3.2.2, criteria 1 and 2), as sample indices.

    Criterion 1: local minima of the speed (``scipy.signal.find_peaks`` on ``-speed``; an end of
    the take counts when the speed rises or falls away from it) below ``min_speed_mps``.
    Criterion 2: successive minima without a maximum above ``max_speed_mps`` between them are one
    stop -- unless ``min_rise_mps`` is given and the maximum between them rises more than that
    above both minima (take thresholds: a slow movement between two holds still separates them), or
    ``moved`` is given and True anywhere between them (take thresholds: the body moved -- a hand or
    a foot above its own ``max_speed`` -- so the minima belong to two poses, even when this part
    itself moved little between them).
    Placement: a stop's candidate lies in the run of samples below ``min_speed_mps`` that holds its
    deepest minimum (in a held pose noise makes many minima; the run is the hold): at the run's
    middle (``centre="run"``, the paper's settings) or at the centre of its stillness
    (``centre="stillness"``, take thresholds: each sample weighted by how far below
    ``min_speed_mps`` it is, so a slow approach or departure at the run's edge barely moves it).

    Parameters
    ----------
    speed_mps : np.ndarray [shape=(n,)], m/s on a uniform time grid
    min_speed_mps, max_speed_mps : float, m/s
    min_rise_mps : float, optional, m/s; None keeps criterion 2 as the paper's
    centre : ``"run"`` or ``"stillness"``
    moved : np.ndarray [shape=(n,), bool], optional; None keeps criterion 2 as the paper's. Stops
        that then share one run below ``min_speed_mps`` (this part stayed slow while another moved)
        each take their share of it, up to the movement between them.
    extents : bool, also return each stop's first sample and the sample after its last

    Returns
    -------
    np.ndarray [shape=(n_candidates,), int], increasing (with ``extents``: and the stops' ``start``,
    ``end`` sample bounds, ``[start, end)``, in the same order)
    """
    speed_mps = np.asarray(speed_mps, dtype=np.float64)
    minima, _ = find_peaks(-speed_mps, height=-min_speed_mps)  # criterion 1
    ends_of_take = [i for i in (0, speed_mps.size - 1) if speed_mps.size and speed_mps[i] < min_speed_mps]
    minima = np.union1d(minima, ends_of_take).astype(int)
    if minima.size == 0:
        none = np.zeros(0, dtype=int)
        return (none, none, none) if extents else none
    # criterion 2: the maximum between successive minima
    between = np.maximum.reduceat(speed_mps, minima)[:-1] if minima.size > 1 else np.zeros(0)
    new_stop = between > max_speed_mps
    if min_rise_mps is not None and minima.size > 1:  # or a movement rising well above both stops
        new_stop |= between - np.maximum(speed_mps[minima[:-1]], speed_mps[minima[1:]]) > min_rise_mps
    if moved is not None and minima.size > 1:  # or the body moved between them
        new_stop |= np.maximum.reduceat(np.asarray(moved, dtype=np.int8), minima)[:-1] > 0
    group_id = np.concatenate([[0], np.cumsum(new_stop)])
    order = np.lexsort((speed_mps[minima], group_id))
    first = np.concatenate([[True], np.diff(group_id[order]) != 0])
    deepest = minima[order[first]]
    # the run below min_speed around each deepest minimum
    starts, ends = _runs(speed_mps < min_speed_mps)
    run = np.searchsorted(starts, deepest, side="right") - 1
    a, b = starts[run], ends[run] + 1
    if moved is not None and deepest.size > 1:  # stops that share one run: each gets its own share of it
        a, b = _shares(a, b, minima, group_id, np.flatnonzero(moved))
    if centre == "run":
        idx = (a + b - 1) // 2
        order = np.argsort(idx, kind="stable")
        return (idx[order].astype(int), a[order], b[order]) if extents else idx[order].astype(int)
    # the centre of the stillness in that run: samples weighted by how far below min_speed they are
    depth = np.maximum(min_speed_mps - speed_mps, 0.0)
    cum_w = np.concatenate([[0.0], np.cumsum(depth)])
    cum_tw = np.concatenate([[0.0], np.cumsum(depth * np.arange(speed_mps.size))])
    centre = (cum_tw[b] - cum_tw[a]) / np.maximum(cum_w[b] - cum_w[a], 1e-300)
    idx = np.clip(np.rint(centre), a, b - 1).astype(int)
    idx, keep = np.unique(idx, return_index=True)  # stops sharing one run and centre: one candidate
    return (idx, a[keep], b[keep]) if extents else idx


def stops_reaching(times_s, half_s, cand_s, start_s, end_s) -> np.ndarray:
    """``(n,)`` bool: times whose window a stop reaches, each stop serving only the time nearest to
    its candidate (take thresholds: a stop that lasts is stopped on its beat, not on the next).

    ``cand_s``, ``start_s``, ``end_s``: each stop's candidate and first and last sample times (s)."""
    times_s = np.asarray(times_s, dtype=float)
    out = np.zeros(times_s.size, dtype=bool)
    if times_s.size == 0 or np.size(cand_s) == 0:
        return out
    half_s = np.broadcast_to(half_s, times_s.shape)
    j = np.zeros(np.size(cand_s), dtype=int)  # the time nearest to each candidate
    if times_s.size > 1:
        j = np.clip(np.searchsorted(times_s, cand_s), 1, times_s.size - 1)
        j = np.where(np.abs(times_s[j - 1] - cand_s) <= np.abs(times_s[j] - cand_s), j - 1, j)
    reach = (start_s <= times_s[j] + half_s[j]) & (end_s >= times_s[j] - half_s[j])
    out[j[reach]] = True
    return out


def _shares(a, b, minima, group_id, moved_idx):
    """Bounds ``[a, b)`` of each group's run narrowed to the group's share: from the last moved
    sample before its first minimum (after the previous group's last) to the first after its last."""
    if moved_idx.size == 0:
        return a, b
    bounds = np.flatnonzero(np.diff(group_id)) + 1  # index in minima of each group's first minimum
    first = minima[np.concatenate([[0], bounds])]
    last = minima[np.concatenate([bounds - 1, [minima.size - 1]])]
    prev_last = np.concatenate([[-1], last[:-1]])
    next_first = np.concatenate([first[1:], [np.iinfo(np.int64).max]])
    k = np.searchsorted(moved_idx, first) - 1  # the last moved sample before each group
    before = np.where(k >= 0, moved_idx[np.clip(k, 0, None)], -1)
    lo = np.where(before > prev_last, before + 1, a)
    k = np.searchsorted(moved_idx, last, side="right")  # the first moved sample after each group
    after = np.where(k < moved_idx.size, moved_idx[np.clip(k, 0, moved_idx.size - 1)], np.iinfo(np.int64).max)
    hi = np.where(after < next_first, after, b)
    return np.maximum(a, lo), np.minimum(b, hi)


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


def held_runs(speed_mps: np.ndarray, candidates: np.ndarray, *, min_speed_mps: float) -> np.ndarray:
    """``(n,)`` bool: the runs of samples below ``min_speed_mps`` that hold one of the candidates
    (sample indices): the stops' whole durations."""
    starts, ends = _runs(np.asarray(speed_mps) < min_speed_mps)
    held = np.zeros(np.asarray(speed_mps).size, dtype=bool)
    if starts.size == 0 or candidates.size == 0:
        return held
    run = np.searchsorted(starts, candidates, side="right") - 1
    run = np.unique(run[(run >= 0) & (candidates <= ends[np.clip(run, 0, None)])])
    marks = np.zeros(held.size + 1, dtype=np.int64)
    np.add.at(marks, starts[run], 1)
    np.add.at(marks, ends[run] + 1, -1)
    return np.cumsum(marks[:-1]) > 0


def held_within(held: np.ndarray, grid_s: np.ndarray, times_s: np.ndarray, half_s) -> np.ndarray:
    """Whether ``held`` (on the grid) is True anywhere within ``half_s`` of each time."""
    rate = 1.0 / (grid_s[1] - grid_s[0])
    cum = np.concatenate([[0], np.cumsum(held)])
    a = np.clip(np.ceil((times_s - half_s) * rate - 1e-9).astype(np.int64), 0, held.size)
    b = np.clip(np.floor((times_s + half_s) * rate + 1e-9).astype(np.int64) + 1, 0, held.size)
    return cum[np.maximum(a, b)] - cum[a] > 0


def stopped_at(times_s, half_s, candidates, planted, grid_s) -> dict:
    """Per part, whether it is stopped at each time (§3.2.3), ``part -> (n,) bool``.

    Hands and CM: a candidate within ``half_s`` (take thresholds add the stops that last,
    :func:`stops_reaching`). Feet: planted at the time, or a rise/decay point within ``half_s``.
    """
    times_s = np.asarray(times_s, dtype=float)
    out = {p: _nearest_distance(candidates[p], times_s) <= half_s for p in PARTS}
    for p in FEET:
        out[p] |= _planted_at(planted[p], grid_s, times_s)
    return out


def body_stopped(held: dict, planted: dict, *, min_components: int, with_cm: bool) -> np.ndarray:
    """``(n_grid,)`` bool: the samples where the body is at rest as a whole (take thresholds, §3.2.3).

    At one and the same sample: the CM in one of its stops (``held["cm"]``, when ``with_cm``) and
    at least ``min_components`` moving components stopped -- a hand in one of its stops
    (``held[hand]``, :func:`held_runs`), the feet when both are planted.
    """
    n = (held["hand_l"].astype(np.int8) + held["hand_r"] + (planted["foot_l"] & planted["foot_r"]))
    out = n >= min_components
    return out & held["cm"] if with_cm else out


def stopped_components(stopped: dict) -> dict:
    """Moving components stopped (:data:`COMPONENTS`): each hand, and the feet when both are."""
    return {"hand_l": stopped["hand_l"], "hand_r": stopped["hand_r"],
            "feet": stopped["foot_l"] & stopped["foot_r"]}


def coincidences(candidates, planted, grid_s, uses_cm, min_components, window_s):
    """Without music: key poses where candidates coincide within ``window_s``, at their median.

    Clusters start at the earliest unused candidate of any part the mode uses (hands, the feet's
    rise/decay points, and the CM when ``uses_cm``: mode ``no_music``) and take every such candidate up to
    ``window_s`` later. Hands and CM count when one of their candidates is in the cluster; the
    feet when both are stopped at the cluster's median time (planted there, or a rise/decay point
    within ``window_s``).
    """
    parts = ("hand_l", "hand_r") + FEET + (("cm",) if uses_cm else ())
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
    feet = stopped_components(stopped_at(medians, window_s, candidates, planted, grid_s))["feet"]
    keep = [("hand_l" in m) + ("hand_r" in m) + bool(f) >= min_components and (not uses_cm or "cm" in m)
            for m, f in zip(members, feet)]
    return medians[np.asarray(keep, dtype=bool)] if medians.size else medians
