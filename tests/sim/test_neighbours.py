"""The grid k-nearest search against brute force, on swarms that exercise every pass."""

import numpy as np
import pytest

from i2sl.sim.neighbours import nearest


def _brute(pos, k, radius):
    e, m, _ = pos.shape
    d = np.sqrt(np.square(pos[:, :, None] - pos[:, None]).sum(-1))
    d[:, np.arange(m), np.arange(m)] = np.inf
    d[d >= radius] = np.inf
    return np.sort(d, axis=-1)[..., :k]


def _cloud(kind, rng, e, m):
    if kind == "gauss":
        return rng.normal(size=(e, m, 3)) * 10
    if kind == "planar":  # a flock at one altitude
        return rng.normal(size=(e, m, 3)) * [10, 10, 0] + [0, 0, 45]
    if kind == "clusters":  # two far groups: the first cells are too small for the far one
        half = m // 2
        return np.concatenate([rng.normal(size=(e, half, 3)), rng.normal(size=(e, m - half, 3)) * 4 + 300], 1)
    return rng.standard_cauchy(size=(e, m, 3))  # heavy tails: stragglers far away


@pytest.mark.parametrize("kind", ["gauss", "planar", "clusters", "tails"])
@pytest.mark.parametrize("radius", [np.inf, 4.0])
def test_nearest_equals_brute_force(kind, radius):
    rng = np.random.default_rng(3)
    for m, k in [(2, 1), (7, 5), (40, 8), (300, 16)]:
        pos = _cloud(kind, rng, 3, m)
        nb = nearest(pos, k, radius)
        assert nb.index.shape == (3, m, k)
        want = _brute(pos, k, radius)
        kk = min(k, m - 1)
        np.testing.assert_allclose(np.where(nb.valid[..., :kk], nb.dist[..., :kk], -1.0),
                                   np.where(np.isfinite(want[..., :kk]), want[..., :kk], -1.0), rtol=1e-12)
        assert not nb.valid[..., kk:].any()
        # the indices name agents at those distances, never the agent itself
        e_idx = np.arange(3)[:, None, None]
        d = np.sqrt(np.square(pos[e_idx, nb.index] - pos[:, :, None]).sum(-1))
        np.testing.assert_allclose(d[nb.valid], nb.dist[nb.valid], rtol=1e-12)
        assert (nb.index != np.arange(m)[None, :, None])[nb.valid].all()


def test_repeated_call_reuses_the_answer_and_it_is_read_only():
    pos = np.random.default_rng(0).normal(size=(2, 30, 3))
    a = nearest(pos, 4)
    b = nearest(pos.copy(), 4)
    assert a is b  # same positions by value: the previous answer
    assert not a.index.flags.writeable
    moved = pos.copy()
    moved[0, 0, 0] += 1.0
    c = nearest(moved, 4)
    assert c is not a
    np.testing.assert_allclose(c.dist[1], a.dist[1])


def test_refuses_bad_input():
    with pytest.raises(ValueError, match="k="):
        nearest(np.zeros((1, 3, 3)), 0)
    with pytest.raises(ValueError, match="finite"):
        nearest(np.full((1, 3, 3), np.nan), 1)
