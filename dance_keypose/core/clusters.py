"""Where to cut the labels' hierarchical clustering (:mod:`.labels`): chosen from the take.

Two rules, both from the merge heights of ``scipy.cluster.hierarchy.linkage`` and the take's own
distances: :func:`choose_cut`, the widest gap between successive merge heights inside a range of
the median distance (the segments: few items of many lengths), and :func:`silhouette_cut`, the
clusters of the largest mean silhouette (Rousseeuw 1987; the bars: many items of one length).
:func:`cluster` applies the one ``LabelParams.cut`` names.
"""

from __future__ import annotations

import numpy as np
from scipy.cluster.hierarchy import fcluster, linkage
from scipy.spatial.distance import squareform

from .move_params import LabelParams


def choose_cut(heights: np.ndarray, median_distance: float, cut_range: tuple) -> float:
    """The linkage height to cut at: the middle of the widest gap between successive merge heights.

    Only gaps whose middle lies inside ``cut_range * median_distance`` count; without one the cut
    is the range's upper end.

    Parameters
    ----------
    heights : np.ndarray [shape=(n - 1,)], merge heights of the linkage
    median_distance : float, median pairwise distance of the segments
    cut_range : (low, high), fractions of ``median_distance``
    """
    lo, hi = cut_range[0] * median_distance, cut_range[1] * median_distance
    h = np.sort(np.asarray(heights, dtype=float))
    mids, gaps = 0.5 * (h[1:] + h[:-1]), np.diff(h)
    ok = (mids >= lo) & (mids <= hi)
    if not ok.any():
        return float(hi)
    k = int(np.flatnonzero(ok)[np.argmax(gaps[ok])])
    return float(mids[k])


def silhouette(dist: np.ndarray, clusters: np.ndarray) -> float:
    """Mean silhouette of a clustering (Rousseeuw 1987): per item ``(b - a) / max(a, b)``, ``a`` its
    mean distance to its own cluster, ``b`` to the nearest other cluster; 0 for a singleton.

    Parameters
    ----------
    dist : np.ndarray [shape=(n, n)], distances
    clusters : np.ndarray [shape=(n,)], cluster ids (at least two distinct)
    """
    ids, inv = np.unique(clusters, return_inverse=True)
    member = np.eye(ids.size)[inv]  # (n, k)
    sizes = member.sum(axis=0)
    mean_to = dist @ member  # (n, k) sums
    own = sizes[inv]
    a = mean_to[np.arange(inv.size), inv] / np.maximum(own - 1, 1)
    other = mean_to / sizes[None, :]
    other[np.arange(inv.size), inv] = np.inf
    b = other.min(axis=1)
    s = np.where(own > 1, (b - a) / np.maximum(np.maximum(a, b), 1e-12), 0.0)
    return float(s.mean())


def partitions_after_merges(z: np.ndarray, ks: list) -> np.ndarray:
    """Cluster ids of the items after merges ``0 .. k`` of the linkage ``z``, for each ``k`` of ``ks``: the
    clusters ``cut_tree(z, n_clusters=n - k - 1)`` gives, replayed merge by merge (``cut_tree`` walks the
    whole tree for every cut: 0.17 s for the 80 bars of a 3-minute take against a few milliseconds)."""
    n = z.shape[0] + 1
    cid = np.arange(n)
    want = {int(k): i for i, k in enumerate(ks)}
    out = np.zeros((n, len(ks)), dtype=int)
    for k, (a, b) in enumerate(z[:, :2].astype(int)):
        cid[(cid == a) | (cid == b)] = n + k
        if k in want:
            out[:, want[k]] = cid
    return out


def silhouette_cut(z: np.ndarray, dist: np.ndarray, max_height: float = np.inf) -> float:
    """The linkage height to cut at: the middle between successive merge heights whose clusters
    (2 .. n - 1 of them) have the largest mean :func:`silhouette` (the fewest clusters on a tie),
    among the cuts at most ``max_height`` (without one: ``max_height``).

    ``z`` must be monotonic (``single``, ``complete``, ``average``, ``weighted`` linkage): cutting
    between merge ``k`` and ``k + 1`` leaves ``n - k - 1`` clusters (:func:`partitions_after_merges`).
    ``max_height`` keeps items as far apart as the take's typical pair out of one cluster: on a
    dance that never repeats, the silhouette alone takes two clusters, one odd bar against all the
    others (all "the same move")."""
    h = z[:, 2]
    n = h.size + 1
    ks = [k for k in range(h.size - 1) if h[k + 1] > h[k] and 2 <= n - k - 1 <= n - 1
          and 0.5 * (h[k] + h[k + 1]) <= max_height]
    if not ks:
        return float(h[-1]) + 1.0 if np.isinf(max_height) else float(max_height)
    assignments = partitions_after_merges(z, ks)  # (n, len(ks))
    scores = [silhouette(dist, assignments[:, i]) for i in range(len(ks))]
    top = max(scores)
    best = min((i for i in range(len(ks)) if scores[i] >= top - 1e-12), key=lambda i: n - ks[i] - 1)
    k = ks[best]
    return float(0.5 * (h[k] + h[k + 1]))


def _reference_distance(dist: np.ndarray, log_ratio: np.ndarray) -> float:
    """Median distance between segments of comparable length (within 25 %; all pairs when none are),
    the scale the cut is chosen on: a few long segments (a lead-in) must not inflate it."""
    pairs = squareform(dist, checks=False)
    similar = squareform(log_ratio, checks=False) <= np.log(1.25)
    return float(np.median(pairs[similar] if similar.any() else pairs))


def cluster(
    dist: np.ndarray, log_ratio: np.ndarray, params: LabelParams, *, bars: bool = False
) -> tuple[np.ndarray, float]:
    """Cluster ids of the items of a distance matrix, and the cut (nan with < 3 items)."""
    n = dist.shape[0]
    if n < 3:
        return (np.arange(n) if n == 2 else np.zeros(n, dtype=int)), float("nan")
    z = linkage(squareform(dist, checks=False), method=params.linkage)
    if params.cut == "silhouette" or (params.cut == "auto" and bars):
        cut = silhouette_cut(z, dist, max_height=float(np.median(squareform(dist, checks=False))))
    else:
        cut = choose_cut(z[:, 2], _reference_distance(dist, log_ratio), tuple(params.cut_range))
    return fcluster(z, t=cut, criterion="distance"), cut


__all__ = ["choose_cut", "silhouette", "silhouette_cut", "cluster", "partitions_after_merges"]
