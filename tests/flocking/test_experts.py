"""Every expert against hand-computed two-agent cases, bounds, permutations and the golden paper model."""

from __future__ import annotations

from math import cos, pi, sqrt
from pathlib import Path

import numpy as np
import pytest

from i2sl.flocking.config import (
    EXPERTS,
    FlockingConfig,
    OlfatiSaberParams,
    ReynoldsSafeParams,
    VasarhelyiParams,
)
from i2sl.flocking.experts import NEEDS_VELOCITY, expert_command
from i2sl.flocking.olfati_saber import action, bump, sigma_norm
from i2sl.flocking.reynolds import flocking_command
from i2sl.flocking.vasarhelyi import braking_curve

GOLDEN = Path(__file__).parent / "data" / "reynolds_golden.npz"  # computed on main 4c72854, before the experts


def _state(*agents: tuple[float, float, float]) -> np.ndarray:
    return np.array([agents], dtype=float)  # (1, N, 3), agent 0 the leader


def test_reynolds_bit_for_bit_against_main():
    g = np.load(GOLDEN)
    out = expert_command(FlockingConfig(), g["pos"], np.zeros_like(g["pos"]))
    for key in ("migration", "reynolds", "command"):
        np.testing.assert_array_equal(getattr(out, key), g[key])
    np.testing.assert_array_equal(flocking_command(FlockingConfig(), g["pos"]).command, g["command"])
    cut = flocking_command(FlockingConfig(max_neighbours=3, r_max_m=6.0), g["pos"])  # the k-nearest path
    np.testing.assert_array_equal(cut.command, g["command_k3"])


# --- reynolds_safe ------------------------------------------------------------------------------

SAFE = FlockingConfig(expert="reynolds_safe",
                      reynolds_safe=ReynoldsSafeParams(k_sep=2.0, k_sep_leader=4.0, r_sep_m=5.0, k_coh=1.0, k_mig=1.0))


def test_reynolds_safe_two_followers_by_hand():
    out = expert_command(SAFE, _state((10, 0, 0), (0, 0, 0), (2, 0, 0)), np.zeros((1, 3, 3)))
    # f1: sep = -2 (2,0,0)/4 = (-1,0,0); coh = (2,0,0); sep_L = -4 (10,0,0)/100 = (-0.4,0,0); mig = (1,0,0)
    np.testing.assert_allclose(out.reynolds[0, 0], [1.0, 0, 0])
    np.testing.assert_allclose(out.migration[0, 0], [0.6, 0, 0])
    np.testing.assert_allclose(out.command[0, 0], [1.6, 0, 0])
    # f2: sep = -2 (-2,0,0)/4 = (1,0,0); coh = (-2,0,0); sep_L = -4 (8,0,0)/64 = (-0.5,0,0); mig = (1,0,0)
    np.testing.assert_allclose(out.reynolds[0, 1], [-1.0, 0, 0])
    np.testing.assert_allclose(out.migration[0, 1], [0.5, 0, 0])
    np.testing.assert_allclose(out.command[0, 1], [-0.5, 0, 0])


def test_reynolds_safe_does_not_divide_by_neighbour_count():
    out = expert_command(SAFE, _state((0, 10, 0), (0, 0, 0), (1, 0, 0), (0, 2, 0)), np.zeros((1, 4, 3)))
    # f1: sep = -2 [(1,0,0)/1 + (0,2,0)/4] = (-2,-1,0) (the paper would halve it); coh = (1,2,0)/2
    np.testing.assert_allclose(out.reynolds[0, 0], [-1.5, 0.0, 0])


def test_leader_excluded_from_reynolds_separation_included_in_safe():
    near, far = _state((0.5, 0, 0), (0, 0, 0), (0, 3, 0)), _state((50, 0, 0), (0, 0, 0), (0, 3, 0))
    zero = np.zeros((1, 3, 3))
    a, b = expert_command(FlockingConfig(), near, zero), expert_command(FlockingConfig(), far, zero)
    np.testing.assert_array_equal(a.reynolds, b.reynolds)  # eq. 1: the leader is no neighbour
    np.testing.assert_array_equal(a.migration[0, 0], b.migration[0, 0])  # f1: only its direction counts (eq. 4)
    s = expert_command(SAFE, near, zero)
    # f1: mig (1,0,0) + sep_L -4 (0.5,0,0)/0.25 = (-7,0,0): pushed off the leader
    np.testing.assert_allclose(s.migration[0, 0], [-7.0, 0, 0])
    assert s.command[0, 0, 0] < 0


# --- olfati_saber ------------------------------------------------------------------------------

OS = FlockingConfig(expert="olfati_saber", olfati_saber=OlfatiSaberParams(d_m=2.0, c_alpha_q=1.0, c_alpha_p=1.0, c1=1.0))


def test_olfati_saber_functions_by_hand():
    assert sigma_norm(np.array(1.0), 0.1) == pytest.approx((sqrt(1.1) - 1) / 0.1)
    np.testing.assert_allclose(bump(np.array([0.1, 0.6, 1.2, -0.1]), 0.2), [1.0, 0.5 * (1 + cos(pi * 0.4 / 0.8)), 0, 0])
    d_a = (sqrt(1 + 0.1 * 4.0) - 1) / 0.1
    assert action(np.array(d_a), OS.olfati_saber) == pytest.approx(0.0, abs=1e-12)  # equilibrium at d


def test_olfati_saber_two_followers_by_hand():
    pos = _state((0, 30, 0), (0, 0, 0), (1, 0, 0))  # the leader beyond r = 2.4 m: gamma only
    vel = np.array([[[0.5, 0, 0], [0, 0, 0], [0, 0, 0.1]]])
    out = expert_command(OS, pos, vel)
    z = (sqrt(1.1) - 1) / 0.1  # ||r_12||_sigma = 0.488088
    d_a, r_a = (sqrt(1.4) - 1) / 0.1, (sqrt(1 + 0.1 * 2.4**2) - 1) / 0.1  # 1.832160, 2.553884
    assert z / r_a < 0.2  # on the bump's plateau: rho_h = 1, a_12 = 1
    y = z - d_a  # a = b = 5: c = 0, phi(y) = 5 sigma_1(y)
    phi = 5 * y / sqrt(1 + y * y)  # -4.011510
    grad = phi / sqrt(1.1)  # times n_12 = (1,0,0)/sqrt(1 + 0.1)
    # f1: c1a phi n_12 + c2a a_12 (v_2 - v_1) = (grad, 0, 0.1)
    np.testing.assert_allclose(out.reynolds[0, 0], [grad, 0, 0.1], rtol=1e-12)
    np.testing.assert_allclose(out.reynolds[0, 1], [-grad, 0, -0.1], rtol=1e-12)
    # f1: gamma = c1 (0,30,0)/sqrt(1 + 900) + c2 (v_L - v_1), c2 = 2 sqrt(1) = 2
    np.testing.assert_allclose(out.migration[0, 0], [1.0, 30 / sqrt(901), 0], rtol=1e-12)
    total = np.array([1.0 + grad, 30 / sqrt(901), 0.1])
    np.testing.assert_allclose(out.command[0, 0], total * 2.0 / np.linalg.norm(total), rtol=1e-12)


def test_olfati_saber_leader_is_an_alpha_neighbour():
    pos = _state((1, 0, 0), (0, 0, 0), (0, 20, 0))
    out = expert_command(OS, pos, np.zeros((1, 3, 3)))
    y = (sqrt(1.1) - 1) / 0.1 - (sqrt(1.4) - 1) / 0.1
    alpha = 5 * y / sqrt(1 + y * y) / sqrt(1.1)  # repulsion from the leader 1 m away (< d)
    np.testing.assert_allclose(out.migration[0, 0], [alpha + 1 / sqrt(2), 0, 0], rtol=1e-12)
    assert out.migration[0, 0, 0] < 0  # pushed off it


# --- vasarhelyi -------------------------------------------------------------------------------

VA = FlockingConfig(expert="vasarhelyi", vasarhelyi=VasarhelyiParams(
    v_flock_ms=1.0, r0_rep_m=2.0, p_rep=2.0, r0_frict_m=1.0, c_frict=0.1, v_frict_ms=0.5, p_frict=2.0, a_frict=2.5))


def test_braking_curve_by_hand():
    # a/p = 1.25: linear r p below, sqrt(2 a r - a^2/p^2) above, continuous at r = a/p^2 = 0.625
    np.testing.assert_allclose(braking_curve(np.array([-1.0, 0.5, 0.625, 2.0]), 2.5, 2.0),
                               [0.0, 1.0, 1.25, sqrt(10 - 1.5625)])


def test_vasarhelyi_two_followers_by_hand():
    pos = _state((0, 20, 0), (0, 0, 0), (1, 0, 0))
    vel = np.array([[[0, 0, 0], [0, 0, 0], [-1, 0, 0]]])  # f2 closes in at 1 m/s
    out = expert_command(VA, pos, vel)
    # f1: rep = -p_rep (r0 - r) r_hat = -2 (2 - 1) (1,0,0); friction: v_12 = 1 > max(0.5, D(1 - 1)) = 0.5,
    # -C (1 - 0.5) (v_1 - v_2)/1 = -0.1 0.5 (1,0,0)
    np.testing.assert_allclose(out.reynolds[0, 0], [-2.05, 0, 0])
    np.testing.assert_allclose(out.reynolds[0, 1], [2.05, 0, 0])
    # self-propulsion v_flock toward the leader; the leader is 20 m away: no repulsion, D(19) >> v_iL
    np.testing.assert_allclose(out.migration[0, 0], [0, 1.0, 0])
    np.testing.assert_allclose(out.migration[0, 1], np.array([-1.0, 20.0, 0]) / sqrt(401))
    total = np.array([-2.05, 1.0, 0])
    np.testing.assert_allclose(out.command[0, 0], total * 2.0 / np.linalg.norm(total))


def test_vasarhelyi_leader_repels():
    out = expert_command(VA, _state((1, 0, 0), (0, 0, 0), (0, 30, 0)), np.zeros((1, 3, 3)))
    np.testing.assert_allclose(out.migration[0, 0], [1.0 - 2.0 * (2 - 1), 0, 0])  # v_flock - p_rep (r0 - r)


# --- every expert -----------------------------------------------------------------------------

def _random_swarm(seed: int, worlds: int = 3, agents: int = 9) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.uniform(-3, 3, (worlds, agents, 3)), rng.normal(0, 1.0, (worlds, agents, 3))


@pytest.mark.parametrize("expert", EXPERTS)
def test_bounded_to_vmax(expert):
    cfg = FlockingConfig(expert=expert, vmax_ms=1.3)
    for seed in range(5):
        pos, vel = _random_swarm(seed)
        pos[:, 2] = pos[:, 1] + 0.01  # a near-collision makes the repulsion large
        out = expert_command(cfg, pos, vel)
        assert np.all(np.isfinite(out.command))
        assert np.linalg.norm(out.command, axis=-1).max() <= 1.3 + 1e-12
        np.testing.assert_allclose(out.command[np.linalg.norm(out.migration + out.reynolds, axis=-1) <= 1.3],
                                   (out.migration + out.reynolds)[np.linalg.norm(out.migration + out.reynolds, axis=-1) <= 1.3])


@pytest.mark.parametrize("expert", EXPERTS)
def test_permutation_equivariant(expert):
    cfg = FlockingConfig(expert=expert)
    pos, vel = _random_swarm(11)
    perm = np.random.default_rng(1).permutation(pos.shape[1] - 1)
    order = np.concatenate([[0], perm + 1])  # the leader stays agent 0
    a = expert_command(cfg, pos, vel)
    b = expert_command(cfg, pos[:, order], vel[:, order])
    np.testing.assert_allclose(b.command, a.command[:, perm], atol=1e-12)
    np.testing.assert_allclose(b.migration, a.migration[:, perm], atol=1e-12)


@pytest.mark.parametrize("expert", sorted(NEEDS_VELOCITY))
def test_velocity_experts_read_velocities(expert):
    cfg = FlockingConfig(expert=expert)
    pos, vel = _random_swarm(4)
    pos = pos * 0.4  # within interaction range
    assert not np.allclose(expert_command(cfg, pos, vel).command, expert_command(cfg, pos, 0 * vel).command)
    with pytest.raises(ValueError, match="needs velocities"):
        expert_command(cfg, pos)


def test_unknown_expert_refused():
    from i2sl.errors import ConfigError

    with pytest.raises(ConfigError, match="flocking.expert='boids'"):
        FlockingConfig(expert="boids")


@pytest.mark.parametrize("expert", EXPERTS)
def test_k_nearest_cut_off_equals_masking_the_full_neighbourhood(expert):
    from i2sl.flocking.experts import expert_of_surroundings
    from i2sl.flocking.relative import Surroundings, from_truth

    k = 3
    pos, vel = _random_swarm(21, worlds=2, agents=10)
    cut = expert_command(FlockingConfig(expert=expert, max_neighbours=k), pos, vel)
    full = from_truth(FlockingConfig(expert=expert), pos, vel)  # every other follower, (E, F, F, ...)
    d = np.linalg.norm(full.rel, axis=-1) + np.where(full.mask, 0.0, np.inf)  # (E, F, F)
    nearest = np.argsort(d, axis=-1)[..., :k]  # (E, F, k) plain sort, not the grid
    keep = np.zeros_like(full.mask)
    np.put_along_axis(keep, nearest, True, axis=-1)
    want = expert_of_surroundings(FlockingConfig(expert=expert), Surroundings(
        rel=full.rel, mask=keep, rel_vel=full.rel_vel, to_leader=full.to_leader, leader_vel=full.leader_vel))
    np.testing.assert_allclose(cut.command, want.command, atol=1e-12)
