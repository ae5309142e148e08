"""The exact fit of the dancer's shares (core/mixture_fit.py) against a fine grid of shares, and the affine
forward kinematics of the fast read (core/rotations.py) against the 4 x 4 products."""

import numpy as np
import pytest

from dance_keypose.core.mixture_fit import fit_shares
from dance_keypose.core.rotations import affine_compose, affine_forward_kinematics, euler_to_matrix, forward_kinematics


def _ratios(rng, kind: str):
    period = rng.uniform(0.3, 1.2)
    beats = np.arange(0.0, 60.0, period)
    n = int(rng.integers(20, 1500))
    if kind == "anywhere":
        t = rng.uniform(0, 60, n)
    elif kind == "beats":
        t = rng.choice(beats, n) + rng.normal(0, 0.05, n)
    elif kind == "half-beats":
        t = rng.choice(beats[:-1] + period / 2, n) + rng.normal(0, 0.05, n)
    else:
        t = np.concatenate([rng.choice(beats, n // 2) + rng.normal(0, 0.04, n // 2), rng.uniform(0, 60, n - n // 2)])

    def density(centres):
        d = np.abs(t[:, None] - centres[None]).min(axis=1)
        return np.exp(-0.5 * (d / 0.05) ** 2) / (0.05 * np.sqrt(2 * np.pi) * centres.size) * 60.0

    w = rng.uniform(0.1, 1.0, t.size)
    return density(beats), density(0.5 * (beats[1:] + beats[:-1])), w / w.sum()


def _grid_max(on, half, p, steps: int, subdivided: bool) -> float:
    s = np.linspace(0.0, 1.0, steps)
    a, b = np.meshgrid(s, s if subdivided else [0.0], indexing="ij")
    ok = (a + b <= 1 + 1e-9) & (b <= a + 1e-9)
    mix = a[ok][:, None] * on + b[ok][:, None] * half + (1 - a[ok] - b[ok])[:, None]
    return float((np.log(np.maximum(mix, 1e-300)) @ p).max())


@pytest.mark.parametrize("kind", ["anywhere", "beats", "half-beats", "beats and noise"])
@pytest.mark.parametrize("subdivided", [False, True])
def test_the_fit_is_the_maximum_over_the_allowed_shares(kind, subdivided):
    rng = np.random.default_rng(["anywhere", "beats", "half-beats", "beats and noise"].index(kind))
    for _ in range(8):
        on, half, p = _ratios(rng, kind)
        w_on, w_half, f = fit_shares(on, half if subdivided else None, p)
        assert 0.0 <= w_half <= w_on + 1e-12 and w_on + w_half <= 1.0 + 1e-12
        assert subdivided or w_half == 0.0
        mix = w_on * on + w_half * half + (1.0 - w_on - w_half)
        assert f == pytest.approx(float(p @ np.log(mix)), abs=1e-12)  # the value is that of the shares returned
        assert f >= _grid_max(on, half, p, 201, subdivided) - 1e-9  # no grid point of 0.005 does better


def test_events_on_the_beats_only_put_every_share_on_them():
    on = np.full(50, 30.0)
    w_on, w_half, f = fit_shares(on, np.full(50, 1e-6), np.full(50, 1 / 50))
    assert (w_on, w_half) == (1.0, 0.0) and f == pytest.approx(np.log(30.0))


def test_events_anywhere_share_nothing():
    w_on, w_half, f = fit_shares(np.full(40, 0.5), np.full(40, 0.5), np.full(40, 1 / 40))
    assert (w_on, w_half, f) == (0.0, 0.0, 0.0)


def test_affine_forward_kinematics_is_the_4x4_products():
    rng = np.random.default_rng(3)
    t, parents = 257, [-1, 0, 1, 1, 3]
    local = []
    for _ in parents:
        m = np.zeros((t, 4, 4))
        m[:, :3, :3] = euler_to_matrix(rng.uniform(-3, 3, (t, 3)), "XZY") * rng.uniform(0.5, 2, (t, 1, 3))
        m[:, :3, 3] = rng.normal(size=(t, 3))
        m[:, 3, 3] = 1.0
        local.append(m)
    want = forward_kinematics(local, parents)
    got = affine_forward_kinematics([np.ascontiguousarray(np.moveaxis(m[:, :3], 0, -1)) for m in local], parents)
    for w, g in zip(want, got):
        np.testing.assert_allclose(np.moveaxis(g, -1, 0), w[:, :3], rtol=0, atol=1e-12)
    one = rng.normal(size=(4, 4))
    one[3] = (0, 0, 0, 1)
    np.testing.assert_allclose(np.moveaxis(affine_compose(one[:3], got[2]), -1, 0), (one @ want[2])[:, :3], atol=1e-12)
