"""The labels' cut rules (core/clusters.py) on distance matrices with known structure."""

from __future__ import annotations

import numpy as np
from scipy.cluster.hierarchy import fcluster, linkage
from scipy.spatial.distance import squareform

from dance_keypose.core.clusters import cluster, silhouette_cut
from dance_keypose.core.move_params import LabelParams


def _no_repeats(n: int = 23, seed: int = 0) -> np.ndarray:
    """Bars of a dance that never repeats (every pair about as far apart), and one odd bar."""
    rng = np.random.default_rng(seed)
    d = 1.0 + 0.1 * rng.standard_normal((n, n))
    d = np.abs(0.5 * (d + d.T))
    d[0, 1:] = d[1:, 0] = 5.0  # e.g. the standing bar before the dance
    np.fill_diagonal(d, 0.0)
    return d


def test_a_dance_that_never_repeats_is_not_one_move_against_an_odd_bar():
    d = _no_repeats()
    z = linkage(squareform(d, checks=False), method="average")
    free = fcluster(z, t=silhouette_cut(z, d), criterion="distance")
    assert np.bincount(free).max() == 22  # the silhouette alone: all but the odd bar "the same move"
    capped, _ = cluster(d, np.zeros_like(d), LabelParams(), bars=True)
    assert np.bincount(capped).max() <= 3  # no cluster of items as far apart as the typical pair


def test_repeated_moves_still_cluster_under_the_cap():
    rng = np.random.default_rng(1)
    truth = np.repeat(np.arange(4), 4)  # four moves, each danced four times
    rng.shuffle(truth)
    centres = rng.standard_normal((4, 6)) * 3.0
    points = centres[truth] + 0.2 * rng.standard_normal((truth.size, 6))
    d = np.linalg.norm(points[:, None] - points[None], axis=-1)
    ids, _ = cluster(d, np.zeros_like(d), LabelParams(), bars=True)
    same_true = truth[:, None] == truth[None]
    same_ours = ids[:, None] == ids[None]
    assert np.array_equal(same_true, same_ours)


def test_the_merges_replayed_give_the_cut_tree_clusters():
    from scipy.cluster.hierarchy import cut_tree, linkage
    from scipy.spatial.distance import pdist

    from dance_keypose.core.clusters import partitions_after_merges

    x = np.random.default_rng(3).normal(size=(30, 4))
    z = linkage(pdist(x), method="average")
    ks = list(range(29))
    ours, theirs = partitions_after_merges(z, ks), cut_tree(z, n_clusters=[30 - k - 1 for k in ks])
    for i in range(len(ks)):  # the same partition (ids may differ)
        pairs = {(a, b) for a, b in zip(ours[:, i], theirs[:, i])}
        assert len(pairs) == len(set(ours[:, i])) == len(set(theirs[:, i]))
