"""The oracle against hand-computed values of eq. 1-5, a plain loop, and permutations."""

import numpy as np
import pytest

from i2sl.flocking.config import FlockingConfig
from i2sl.flocking.reynolds import flocking_command

CFG = FlockingConfig()


def test_golden_two_followers():
    # leader (10,0,0); f1 (0,0,0); f2 (2,0,0); |r|^2 = 4
    pos = np.array([[[10.0, 0, 0], [0, 0, 0], [2, 0, 0]]])
    out = flocking_command(CFG, pos)
    # f1: sep = -7 (2,0,0)/4 = (-3.5,0,0); coh = (2,0,0); mig = (1,0,0)
    np.testing.assert_allclose(out.reynolds[0, 0], [-1.5, 0, 0])
    np.testing.assert_allclose(out.migration[0, 0], [1, 0, 0])
    np.testing.assert_allclose(out.command[0, 0], [-0.5, 0, 0])
    # f2: rey = (1.5,0,0), mig = (1,0,0), sum 2.5 clamped to vmax = 2
    np.testing.assert_allclose(out.reynolds[0, 1], [1.5, 0, 0])
    np.testing.assert_allclose(out.command[0, 1], [2.0, 0, 0])


def test_golden_divides_by_neighbour_count():
    # leader (0,10,0); f1 (0,0,0); f2 (1,0,0); f3 (0,2,0)
    pos = np.array([[[0.0, 10, 0], [0, 0, 0], [1, 0, 0], [0, 2, 0]]])
    out = flocking_command(CFG, pos)
    # f1: sep = -7/2 [(1,0,0)/1 + (0,2,0)/4] = (-3.5,-1.75,0); coh = 1/2 (1,2,0) = (0.5,1,0)
    np.testing.assert_allclose(out.reynolds[0, 0], [-3.0, -0.75, 0])
    total = np.array([-3.0, 0.25, 0])
    np.testing.assert_allclose(out.command[0, 0], total * 2.0 / np.linalg.norm(total))
    assert np.linalg.norm(out.command, axis=-1).max() <= CFG.vmax_ms + 1e-12


def test_leader_is_not_a_neighbour():
    pos = np.array([[[0.5, 0, 0], [0, 0, 0], [3, 0, 0]]])
    far = pos.copy()
    far[0, 0] = [50.0, 0, 0]
    a, b = flocking_command(CFG, pos), flocking_command(CFG, far)
    np.testing.assert_allclose(a.reynolds, b.reynolds)


def test_r_max_excludes_far_followers():
    cfg = FlockingConfig(r_max_m=5.0)
    pos = np.array([[[0.0, 0, 0], [0, 0, 0], [3, 0, 0], [20, 0, 0]]])
    out = flocking_command(cfg, pos)
    # f1 sees only f2: rey = -7 (3)/9 + 3 = 0.6667
    np.testing.assert_allclose(out.reynolds[0, 0], [3 - 7 / 3, 0, 0])
    np.testing.assert_allclose(out.reynolds[0, 2], [0, 0, 0])  # f3 is alone


def _loop(cfg, pos):
    e, n, _ = pos.shape
    out = np.zeros((e, n - 1, 3))
    for w in range(e):
        for i in range(1, n):
            sep = np.zeros(3)
            coh = np.zeros(3)
            nb = [j for j in range(1, n) if j != i and np.linalg.norm(pos[w, j] - pos[w, i]) < cfg.r_max_m]
            for j in nb:
                r = pos[w, j] - pos[w, i]
                sep -= cfg.k_sep * r / np.dot(r, r)
                coh += cfg.k_coh * r
            if nb:
                sep /= len(nb)
                coh /= len(nb)
            m = pos[w, 0] - pos[w, i]
            v = sep + coh + cfg.k_mig * m / np.linalg.norm(m)
            nv = np.linalg.norm(v)
            out[w, i - 1] = v if nv <= cfg.vmax_ms else v * cfg.vmax_ms / nv
    return out


def test_vectorised_equals_loop():
    rng = np.random.default_rng(1)
    pos = rng.normal(scale=4.0, size=(5, 7, 3))
    cfg = FlockingConfig(r_max_m=6.0)
    np.testing.assert_allclose(flocking_command(cfg, pos).command, _loop(cfg, pos), atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_permutation_equivariance(seed):
    rng = np.random.default_rng(seed)
    pos = rng.normal(scale=3.0, size=(2, 7, 3))
    perm = rng.permutation(6)
    shuffled = pos.copy()
    shuffled[:, 1:] = pos[:, 1:][:, perm]
    a = flocking_command(CFG, pos).command
    b = flocking_command(CFG, shuffled).command
    np.testing.assert_allclose(b, a[:, perm], atol=1e-12)


def _loop_nearest(cfg, pos, k):
    """Eq. 1-5 with N_i = the k nearest other followers within r_max (plain loop)."""
    e, n, _ = pos.shape
    out = np.zeros((e, n - 1, 3))
    for w in range(e):
        for i in range(1, n):
            d = {j: np.linalg.norm(pos[w, j] - pos[w, i]) for j in range(1, n) if j != i}
            nb = [j for j in sorted(d, key=d.get)[:k] if d[j] < cfg.r_max_m]
            sep, coh = np.zeros(3), np.zeros(3)
            for j in nb:
                r = pos[w, j] - pos[w, i]
                sep -= cfg.k_sep * r / np.dot(r, r) / len(nb)
                coh += cfg.k_coh * r / len(nb)
            m = pos[w, 0] - pos[w, i]
            v = sep + coh + cfg.k_mig * m / np.linalg.norm(m)
            nv = np.linalg.norm(v)
            out[w, i - 1] = v if nv <= cfg.vmax_ms else v * cfg.vmax_ms / nv
    return out


@pytest.mark.parametrize("k", [1, 3, 8])
def test_neighbour_cut_off_equals_loop_over_k_nearest(k):
    cfg = FlockingConfig(max_neighbours=k, r_max_m=9.0)
    pos = np.random.default_rng(5).normal(scale=5.0, size=(4, 20, 3))
    np.testing.assert_allclose(flocking_command(cfg, pos).command, _loop_nearest(cfg, pos, k), atol=1e-12)


def test_cut_off_at_or_above_the_swarm_is_the_paper_model_bit_for_bit():
    pos = np.random.default_rng(6).normal(scale=4.0, size=(3, 7, 3))
    paper = flocking_command(CFG, pos)
    for k in (5, 6, 50):  # k >= F - 1 keeps every follower: the default path, unchanged
        cut = flocking_command(FlockingConfig(max_neighbours=k), pos)
        np.testing.assert_array_equal(cut.command, paper.command)
        np.testing.assert_array_equal(cut.reynolds, paper.reynolds)
    near = flocking_command(FlockingConfig(max_neighbours=4), pos)  # the grid path, 4 of 5 others
    assert not np.allclose(near.reynolds, paper.reynolds)


def test_oracle_is_pure_no_hidden_cache():
    # STYLE.md: no hidden state; equal inputs give equal (fresh) answers, other gains other answers
    pos = np.random.default_rng(8).normal(size=(2, 7, 3))
    a, b = flocking_command(CFG, pos), flocking_command(CFG, pos.copy())
    assert a is not b
    np.testing.assert_array_equal(a.command, b.command)
    assert not np.array_equal(flocking_command(FlockingConfig(k_sep=3.0), pos).command, a.command)
