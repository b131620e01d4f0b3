"""Stateful radio: Gudmundson shadowing, Rician fading, packet loss, the state thread, seeds."""

import math

import numpy as np
import pytest

from i2sl.contracts.readings import RSS, VALID
from i2sl.sensors.channel import (
    arrivals,
    link_geometry,
    rician_mean_db,
    rician_power_db,
    shadowing_step,
)
from i2sl.sensors.config import SensorConfig, UwbConfig
from i2sl.sensors.radios import radio_model, stateful
from i2sl.sensors.step import sense_step
from i2sl.sensors.wireless import invert_range_m, mean_rss_dbm, sense

REALISTIC = dict(family="wifi", path_loss_exp=2.0, floor_m=0.1, noise_model="correlated", noise_sigma_db=3.4,
                 shadowing_decorr_m=10.0, fading="rician", rician_k=10.1, packet_loss=0.05, rate_hz=10.0,
                 aoa_sigma_deg=7.4, aoa_outlier_rate=0.1, aoa_outlier_min_deg=30.0, aoa_outlier_max_deg=180.0)


def _fly(cfg, pos_of_step, steps, seed=0):
    radio, rng, state, out = radio_model(cfg), np.random.default_rng(seed), None, []
    for k in range(steps):
        r, state = sense_step(cfg, radio, pos_of_step(k), state, 0.1, rng)
        out.append(r)
    return np.stack(out)  # (K, E, F, N, 4)


@pytest.mark.parametrize("step_m", [0.5, 2.0])
def test_shadowing_autocorrelation_is_exp_of_displacement(step_m):
    """Lag-k correlation over many links moving step_m per step: exp(-k step / d_corr) within 0.05."""
    sigma, dcorr, e, n = 4.0, 10.0, 400, 3
    rng = np.random.default_rng(1)
    rel = np.zeros((e, n, n, 3))
    s = sigma * np.triu(rng.standard_normal((e, n, n)), 1)
    s = s + np.swapaxes(s, 1, 2)
    hist = []
    for _k in range(60):
        nxt = rel.copy()
        nxt[..., 0] += step_m * (np.arange(n)[None, None, :] - np.arange(n)[None, :, None])  # |delta| = step |j-i|
        s = shadowing_step(s, rel, nxt, sigma, dcorr, rng)
        rel = nxt
        hist.append(s[:, 0, 1])  # pair (0, 1) moves step_m per step
    h = np.array(hist)  # (K, E)
    assert np.std(h) == pytest.approx(sigma, rel=0.05)
    for lag in (1, 5, 10):
        emp = np.mean(h[lag:] * h[:-lag]) / np.mean(h * h)
        assert emp == pytest.approx(math.exp(-lag * step_m / dcorr), abs=0.05), lag


def test_a_hovering_pair_keeps_its_shadowing_a_moving_one_does_not():
    cfg = SensorConfig(**{**REALISTIC, "fading": "none", "packet_loss": 0.0})
    still = np.array([[[0.0, 0, 45], [4, 0, 45], [0, 4, 45]]])
    r = _fly(cfg, lambda k: still, 50)
    rss = r[:, 0, 0, 0, RSS]
    assert np.ptp(rss) < 1e-4  # hover: no relative motion, the error stays exactly
    assert abs(rss[0] - mean_rss_dbm(radio_model(cfg), np.array(4.0))) > 0.0

    def moving(k):
        p = still.copy()
        p[0, 1, 1] += 1.0 * k  # follower drifts 1 m per step sideways
        return p

    rm = _fly(cfg, moving, 50)[:, 0, 0, 0, RSS] - mean_rss_dbm(radio_model(cfg), np.hypot(4.0, np.arange(50.0)))
    assert np.ptp(rm) > 3.0


def test_shadowing_is_reciprocal():
    cfg = SensorConfig(**{**REALISTIC, "fading": "none", "packet_loss": 0.0})
    pos = np.random.default_rng(3).uniform(-5, 5, (4, 5, 3))
    r = _fly(cfg, lambda k: pos, 1)[0]  # (E, F, N, 4): follower i = agent i + 1
    assert np.allclose(r[:, 0, 2, RSS], r[:, 1, 1, RSS], atol=1e-4)  # agent 1 <-> agent 2


@pytest.mark.parametrize("k", [0.0, 1.0, 10.1])
def test_rician_fading_statistics_match_k(k):
    """Mean power 1, second moment (2 + 4K + K^2)/(K+1)^2, mean dB = ln(K/(K+1)) + E1(K) (x 4.34)."""
    g = 10 ** (rician_power_db((400_000,), k, np.random.default_rng(0)) / 10)
    assert g.mean() == pytest.approx(1.0, abs=0.01)
    assert np.mean(g * g) == pytest.approx((2 + 4 * k + k * k) / (k + 1) ** 2, rel=0.02)
    root = np.sqrt(max(2 - np.mean(g * g), 0.0))
    k_hat = root / (1 - root)  # moment estimator of K
    if k > 0:
        assert k_hat == pytest.approx(k, rel=0.15)
    assert np.mean(10 * np.log10(g)) == pytest.approx(rician_mean_db(k), abs=0.03)


def test_packet_loss_rate_within_a_binomial_bound():
    loss, shape = 0.07, (50, 20, 10)
    got, _ = arrivals(np.zeros(shape), 0.0, 0.1, loss, np.random.default_rng(0))
    n = got.size
    sd = math.sqrt(n * loss * (1 - loss))
    assert abs((~got).sum() - n * loss) < 4 * sd


def test_lost_readings_are_invalid_never_stale():
    cfg = SensorConfig(**{**REALISTIC, "packet_loss": 0.3})
    pos = np.random.default_rng(4).uniform(-5, 5, (8, 5, 3))
    r = _fly(cfg, lambda k: pos, 40)
    v = r[..., VALID]
    own = np.zeros(v.shape[1:], bool)
    own[:, np.arange(4), np.arange(1, 5)] = True
    lost = (v == 0) & ~own
    assert lost.sum() / (~own).sum() / v.shape[0] == pytest.approx(0.3, abs=0.03)
    assert np.all(r[..., RSS][lost] == cfg.sensitivity_dbm)
    assert np.all(r[..., 1:3][lost] == 0)


def test_uwb_rate_below_the_control_rate_leaves_steps_without_a_reading():
    cfg = SensorConfig(family="uwb", noise_model="none", rate_hz=5.0,
                       uwb=UwbConfig(boresights_deg=[0.0, 90.0, 180.0, 270.0]))  # every direction in view
    pos = np.random.default_rng(5).uniform(-5, 5, (4, 4, 3))
    v = _fly(cfg, lambda k: pos, 40)[..., 1, 0, VALID]  # follower 1 reading the leader
    assert v.mean() == pytest.approx(0.5, abs=0.01)  # 5 Hz over a 10 Hz loop: every other step


def test_memoryless_profiles_are_the_plain_sensor_bit_for_bit():
    pos = np.random.default_rng(6).uniform(-5, 5, (3, 6, 3))
    for cfg in (SensorConfig(), SensorConfig(noise_model="gaussian", noise_sigma_db=5.0, aoa_sigma_deg=5.0)):
        assert not stateful(cfg)
        a, st = sense_step(cfg, radio_model(cfg), pos, None, 0.1, np.random.default_rng(2))
        b = sense(cfg, radio_model(cfg), pos, np.random.default_rng(2))
        assert st is None and a.tobytes() == b.tobytes()


@pytest.mark.parametrize("profile", [dict(REALISTIC), dict(family="uwb", noise_model="none", rate_hz=16.0,
                                                            packet_loss=0.05), dict(family="csi", packet_loss=0.05)])
def test_same_seed_same_readings(profile):
    cfg = SensorConfig(**profile)
    rng = np.random.default_rng(7)
    traj = rng.uniform(-6, 6, (5, 2, 5, 3)) + np.array([0, 0, 45.0])
    a = _fly(cfg, lambda k: traj[k], 5, seed=3)
    b = _fly(cfg, lambda k: traj[k], 5, seed=3)
    c = _fly(cfg, lambda k: traj[k], 5, seed=4)
    assert a.tobytes() == b.tobytes() != c.tobytes()


def test_fading_mean_is_added_back_when_inverting():
    cfg = SensorConfig(**{**REALISTIC, "noise_model": "none", "packet_loss": 0.0, "aoa_outlier_rate": 0.0})
    radio = radio_model(cfg)
    assert radio.noise_mean_db == pytest.approx(-rician_mean_db(10.1))
    pos = np.repeat(np.array([[[0.0, 0, 45], [6, 0, 45], [0, 9, 45]]]), 2000, axis=0)
    r = _fly(cfg, lambda k: pos, 1)[0]
    d = invert_range_m(radio, r[:, 0, 0, RSS].astype(float))
    assert np.mean(np.log(d / 6.0)) == pytest.approx(0.0, abs=0.005)  # unbiased in log-range


def test_link_geometry_is_antisymmetric():
    pos = np.random.default_rng(8).uniform(-5, 5, (2, 4, 3))
    g = link_geometry(pos)
    assert np.allclose(g, -np.swapaxes(g, 1, 2)) and np.allclose(g[0, 1, 3], pos[0, 3] - pos[0, 1])


def test_world_threads_the_state_and_refuses_the_cut_off():
    from i2sl.errors import UserError
    from i2sl.flocking.config import FlockingConfig
    from i2sl.rollout.config import LeaderConfig
    from i2sl.rollout.world import World
    from i2sl.sim.config import SimConfig, SwarmConfig

    cfg = SensorConfig(**REALISTIC)
    pos = np.random.default_rng(9).uniform(-5, 5, (2, 10, 3))
    world = World.build(sim=SimConfig(), swarm=SwarmConfig(followers=9), flocking=FlockingConfig(),
                        sensor=cfg, leader=LeaderConfig())
    r, st = world.sense_step(pos, None, np.random.default_rng(0))
    assert r.shape == (2, 9, 10, 4) and st is not None and st.radio.shadow_db.shape == (2, 10, 10)
    cut = World.build(sim=SimConfig(), swarm=SwarmConfig(followers=9), flocking=FlockingConfig(max_neighbours=3),
                      sensor=cfg, leader=LeaderConfig())
    with pytest.raises(UserError, match="flocking.max_neighbours=0"):
        cut.sense_step(pos, None, np.random.default_rng(0))
