"""Two performances of one choreography compared bar by bar: where one dancer is late, larger or different.

What the paper's Fig. 11 does by eye for a male and a female dancer of the same dance. Each take is
cut into its bars (the downbeats of ``beat_in_bar``, or every ``beats_per_bar`` beats); every bar is
a vector of :mod:`.segment_features` (resampled in beat time, body frame, the take's own
standardisation: two builds compare; the mirror counts, as partners dance mirrored figures). The
two bar sequences are aligned by dynamic time warping (steps (1, 1), (1, 0), (0, 1); a skipped bar
costs the median distance of the aligned candidates), and for every aligned pair of bars:

- ``lag_beats``: the shift of the second dancer's bar (beats, -1/2 .. +1/2 by eighths) that brings it
  nearest the first's, minus the median shift over the pairs (positive: the second dancer is late);
- ``distance``: their distance at that shift (a figure danced otherwise stays far, a late one does not);
- ``amplitude``: the ratio of the second dancer's movement (root-mean-square distance of the joints
  from their mean local positions, metres) to the first's in that bar, over its median over the pairs.

A pair is flagged ``"different"`` when its distance is more than :data:`CLEAR_Z` robust z-units above
the pairs' median (and then nothing else: another figure's lag and size mean nothing), ``"late"`` / ``"early"`` when
its lag is at least :data:`LATE_BEATS`, ``"larger"`` /
``"smaller"`` when its log amplitude ratio is :data:`CLEAR_Z` robust z-units off -- each a measured
number first, the flag only says where it stands out of the take's own spread.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import body
from .move_params import LabelParams
from .moves import pose_tracks
from .novelty import robust_z, sample_track
from .segment_features import cross_distances, resample_times, segment_vectors, standard_tracks

#: Robust z-units (median 0, 1.4826 MAD 1) past which a pair's distance or amplitude stands out ("clear").
CLEAR_Z = 3.0
#: Lag (beats) from which a bar is flagged late or early: the quarter-beat window the project scores key poses in.
LATE_BEATS = 0.25
#: Shifts (beats) tried for the lag.
SHIFTS_BEATS = np.arange(-4, 5) / 8.0


@dataclass(frozen=True)
class Performance:
    """One take to compare: positions (role -> (n, 3) m), fps, beats (s), optional counts and labels."""

    positions: dict
    fps: float
    beat_times_s: np.ndarray
    beat_in_bar: np.ndarray | None = None
    beats_per_bar: int = 4
    segment_labels: object = None  # core.labels.SegmentLabels, for the ribbons
    name: str = ""


@dataclass(frozen=True)
class Comparison:
    """The bar-by-bar comparison (see the module docstring).

    Attributes
    ----------
    bars_a, bars_b : tuple of (start_s, end_s), every bar of each take
    labels_a, labels_b : tuple of str or None, the move label at each bar's middle
    pairs : np.ndarray [shape=(k, 2), int], aligned bars (index into bars_a, bars_b)
    distance, lag_beats, amplitude : np.ndarray [shape=(k,)], per pair
    flags : tuple of str, per pair: ``""`` or words among different, late, early, larger, smaller
    """

    bars_a: tuple
    bars_b: tuple
    labels_a: tuple
    labels_b: tuple
    pairs: np.ndarray
    distance: np.ndarray
    lag_beats: np.ndarray
    amplitude: np.ndarray
    flags: tuple

    def as_dict(self) -> dict:
        """The report section: one row per aligned pair of bars."""
        return {"bars": [{"a": int(i), "b": int(j), "a_s": list(self.bars_a[i]), "b_s": list(self.bars_b[j]),
                          "label_a": self.labels_a[i], "label_b": self.labels_b[j], "distance": float(d),
                          "lag_beats": float(lag), "amplitude": float(amp), "flags": f}
                         for (i, j), d, lag, amp, f in zip(self.pairs, self.distance, self.lag_beats, self.amplitude,
                                                           self.flags)]}


def bars_of(p: Performance) -> list:
    """``(start_s, end_s)`` of every whole bar of a take (downbeat to downbeat)."""
    beats = np.asarray(p.beat_times_s, dtype=float)
    if p.beat_in_bar is not None:
        downs = beats[np.asarray(p.beat_in_bar) == 1]
    else:
        downs = beats[::max(1, int(p.beats_per_bar))]
    return [(float(a), float(b)) for a, b in zip(downs[:-1], downs[1:])]


def _labels_at(p: Performance, bars: list) -> tuple:
    if p.segment_labels is None:
        return (None,) * len(bars)
    spans = [(f, lab) for s in p.segment_labels.segments for f, lab in s.spans()]
    out = []
    for a, b in bars:
        mid = 0.5 * (a + b) * p.fps
        out.append(next((lab for (s, e), lab in spans if s <= mid <= e + 1), None))
    return tuple(out)


def _dtw(cost: np.ndarray, skip: float) -> np.ndarray:
    """The cheapest monotonic path through ``cost`` from (0, 0) to the end (steps (1,1), (1,0), (0,1))."""
    n, m = cost.shape
    acc = np.full((n + 1, m + 1), np.inf)
    acc[0, 0] = 0.0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            acc[i, j] = cost[i - 1, j - 1] + min(acc[i - 1, j - 1], acc[i - 1, j] + skip, acc[i, j - 1] + skip)
    i, j, path = n, m, []
    while i > 0 and j > 0:
        path.append((i - 1, j - 1))
        steps = [(acc[i - 1, j - 1], i - 1, j - 1), (acc[i - 1, j] + skip, i - 1, j), (acc[i, j - 1] + skip, i, j - 1)]
        _, i, j = min(steps)
    path = path[::-1]
    keep, seen_a, seen_b = [], set(), set()
    for i, j in path:  # one pair per bar of either take: the first it is aligned with
        if i not in seen_a and j not in seen_b:
            keep.append((i, j))
        seen_a.add(i)
        seen_b.add(j)
    return np.array(keep, dtype=int).reshape(-1, 2)


def _spans(bars, fps, n):
    return [(int(np.clip(round(a * fps), 0, n - 1)), int(np.clip(round(b * fps) - 1, 0, n - 1))) for a, b in bars]


def _amplitudes(p: Performance, bars: list, params: LabelParams) -> np.ndarray:
    arrays, n = body.validate_positions(p.positions, fps=p.fps)
    raw, rate = pose_tracks(arrays, fps=float(p.fps), sigma_s=params.sigma_s)
    local = raw[:, :-3]  # the joints' local positions (m), not the waist's velocity
    dev = local - local.mean(axis=0)
    out = []
    for a, b in bars:
        t = np.linspace(a, b, 16, endpoint=False)
        out.append(float(np.sqrt(np.mean(sample_track(dev, t, rate) ** 2))))
    return np.maximum(np.array(out), 1e-9)


def _lags(pa: Performance, pb: Performance, bars_a, bars_b, pairs, params: LabelParams):
    ta, tb = (standard_tracks(body.validate_positions(p.positions, fps=p.fps)[0], fps=p.fps, params=params)
              for p in (pa, pb))
    na = next(iter(pa.positions.values())).shape[0]
    nb = next(iter(pb.positions.values())).shape[0]
    beats_a, beats_b = np.asarray(pa.beat_times_s, float), np.asarray(pb.beat_times_s, float)
    out = []
    for i, j in pairs:
        (sa, ea), = _spans([bars_a[i]], pa.fps, na)
        (sb, eb), = _spans([bars_b[j]], pb.fps, nb)
        t_a, _ = resample_times(sa, ea, fps=pa.fps, beats=beats_a, n=params.n_samples)
        va = sample_track(ta.values, t_a, ta.rate_hz).ravel()
        t_b, dur = resample_times(sb, eb, fps=pb.fps, beats=beats_b, n=params.n_samples)
        beat_s = (bars_b[j][1] - bars_b[j][0]) / max(dur, 1e-9)
        best = []
        for shift in SHIFTS_BEATS:
            t = np.clip(t_b + shift * beat_s, 0, (nb - 1) / pb.fps)
            d = min(np.linalg.norm(va - sample_track(tb.values, t, tb.rate_hz).ravel()),
                    np.linalg.norm(va - sample_track(tb.mirrored, t, tb.rate_hz).ravel()) if params.mirror else np.inf)
            best.append(d / np.sqrt(va.size))  # root-mean-square, as segment_vectors' distances
        k = int(np.argmin(best))
        out.append((float(SHIFTS_BEATS[k]), float(best[k])))
    lag, dist = (np.array([o[i] for o in out]) for i in (0, 1))
    return lag - (np.median(lag) if lag.size else 0.0), dist


def compare(a: Performance, b: Performance, *, params: LabelParams = LabelParams()) -> Comparison:
    """Align two takes of one choreography bar by bar and measure where they differ (module docstring)."""
    bars_a, bars_b = bars_of(a), bars_of(b)
    if len(bars_a) < 2 or len(bars_b) < 2:
        from .errors import InvalidInputError
        raise InvalidInputError("comparing two takes needs at least two whole bars in each (give beats over the take)")
    vecs = []
    for p, bars in ((a, bars_a), (b, bars_b)):
        arrays, n = body.validate_positions(p.positions, fps=p.fps)
        tr = standard_tracks(arrays, fps=p.fps, params=params)
        vecs.append(segment_vectors(tr, _spans(bars, p.fps, n), fps=p.fps, n_frames=n, beat_times_s=p.beat_times_s,
                                    n_samples=params.n_samples))
    (va, _, da), (vb, mb, db) = vecs
    cost, _ = cross_distances(va, da, vb, mb, db, params=params)
    pairs = _dtw(cost, float(np.median(cost)))
    lag, dist = _lags(a, b, bars_a, bars_b, pairs, params)
    amp_a, amp_b = _amplitudes(a, bars_a, params), _amplitudes(b, bars_b, params)
    ratio = amp_b[pairs[:, 1]] / amp_a[pairs[:, 0]]
    ratio = ratio / np.median(ratio)
    dz, az = robust_z(dist), robust_z(np.log(ratio))
    flags = []
    for k in range(len(pairs)):
        if dz[k] > CLEAR_Z:  # another figure: its lag and size say nothing
            flags.append("different")
            continue
        words = (["late"] if lag[k] >= LATE_BEATS else []) + (["early"] if lag[k] <= -LATE_BEATS else []) \
            + (["larger"] if az[k] > CLEAR_Z else []) + (["smaller"] if az[k] < -CLEAR_Z else [])
        flags.append(" ".join(words))
    return Comparison(tuple(bars_a), tuple(bars_b), _labels_at(a, bars_a), _labels_at(b, bars_b), pairs, dist, lag,
                      ratio, tuple(flags))


__all__ = ["Performance", "Comparison", "compare", "bars_of", "CLEAR_Z", "LATE_BEATS"]
