"""Novelty curves of a self-similarity matrix (core/novelty.py): Foote's blocks and the structure features' repeats."""

import numpy as np

from dance_keypose.core.novelty import recurrence, structure_novelty


def _sequence_ssm(order, length, seed=0):
    """Beats of figures made of distinct steps (no inner repeat), each figure's steps its own random poses."""
    rng = np.random.default_rng(seed)
    figures = {f: rng.normal(size=(length, 6)) for f in set(order)}
    x = np.concatenate([figures[f] + 0.05 * rng.normal(size=(length, 6)) for f in order])
    d = np.linalg.norm(x[:, None] - x[None], axis=2)
    return np.exp(-0.5 * (d / np.median(d)) ** 2)


def test_recurrence_is_mutual_and_leaves_out_the_neighbours_in_time():
    ssm = _sequence_ssm("ABAB", 6)
    r = recurrence(ssm, 2)
    assert np.array_equal(r, r.T)
    assert not np.any(np.diag(r)) and not np.any(np.diag(r, 1))
    # each step's nearest other beat is the same step of the figure's other instance, 12 beats away
    assert all(r[i, i + 12] for i in range(12))


def test_structure_novelty_peaks_where_a_figure_of_distinct_steps_starts():
    order, length = "ABCABCACB", 6
    ssm = _sequence_ssm(order, length)
    nov = structure_novelty(ssm, neighbours=2, half_width=2)
    starts = np.arange(1, len(order)) * length
    top = np.sort(np.argsort(nov)[::-1][:starts.size])
    np.testing.assert_array_equal(top, starts)
