"""A failed follower (faults.*): deterministic per seed, hovers after time_s, identical before it."""

from __future__ import annotations

import numpy as np
import pytest

from i2sl.errors import ConfigError, UserError
from i2sl.flocking.config import FlockingConfig
from i2sl.flocking.controllers import OracleController
from i2sl.rollout.config import ExperimentConfig, LeaderConfig
from i2sl.rollout.dagger import HOLD
from i2sl.rollout.experiment import fly_experiment
from i2sl.rollout.faults import FaultsConfig, check_fault_time, failed_agents, flight_end_s
from i2sl.rollout.flight import silence
from i2sl.rollout.world import World
from i2sl.sensors.config import SensorConfig
from i2sl.sim.config import SimConfig, SwarmConfig

FAULT_S = 14.0  # early, so the flights stay short (every follower is moving by then)


def _world(faults: FaultsConfig | None = None, followers: int = 4, leader: LeaderConfig | None = None,
           flocking: FlockingConfig | None = None) -> World:
    return World.build(sim=SimConfig(takeoff="instant"), swarm=SwarmConfig(followers=followers),
                       flocking=flocking or FlockingConfig(expert="reynolds_safe"), sensor=SensorConfig(),
                       leader=leader or LeaderConfig(), faults=faults)


def _fly(faults: FaultsConfig | None, seed: int = 0, flights: int = 3, duration_s: float = 25.0,
         leader: LeaderConfig | None = None, flocking: FlockingConfig | None = None):
    world = _world(faults, leader=leader, flocking=flocking)
    exp = ExperimentConfig(flights=flights, max_duration_s=duration_s, record=False, figures=False)
    return fly_experiment(world, OracleController(world.flocking), exp, np.random.default_rng(seed), seed=seed)


def test_the_failed_follower_is_a_function_of_the_seed_alone() -> None:
    cfg = FaultsConfig(kind="hover")
    seeds = np.arange(200)
    a = failed_agents(cfg, seeds, 6)
    np.testing.assert_array_equal(a, failed_agents(cfg, seeds, 6))  # same seeds, same followers
    np.testing.assert_array_equal(a[50:], failed_agents(cfg, seeds[50:], 6))  # not its position in the batch
    assert set(a.tolist()) == set(range(1, 7))  # every follower can fail, never the leader
    assert (a[:-1] != a[1:]).any()  # different seeds differ
    np.testing.assert_array_equal(failed_agents(FaultsConfig(kind="hover", follower=3), seeds[:5], 6), [3] * 5)
    np.testing.assert_array_equal(failed_agents(FaultsConfig(), seeds[:5], 6), [-1] * 5)


def test_faulted_flights_are_deterministic_per_seed() -> None:
    cfg = FaultsConfig(kind="hover", time_s=FAULT_S)
    one, two = _fly(cfg, seed=4), _fly(cfg, seed=4)
    np.testing.assert_array_equal(one.failed_agent, two.failed_agent)
    np.testing.assert_array_equal(one.pos, two.pos)
    other = _fly(cfg, seed=5)
    t = min(len(one.t), len(other.t))
    assert not np.array_equal(other.pos[:t], one.pos[:t])


def test_identical_before_the_fault_then_the_failed_follower_stops() -> None:
    cfg = FaultsConfig(kind="hover", time_s=FAULT_S)
    free, hurt = _fly(None), _fly(cfg)
    assert free.failed_agent is None and hurt.failed_agent is not None
    k0 = int(np.searchsorted(hurt.t, FAULT_S - 1e-9))  # first control step of the fault
    np.testing.assert_array_equal(hurt.pos[:k0 + 1], free.pos[:k0 + 1])  # step k0's state predates its command
    np.testing.assert_array_equal(hurt.cmd[:k0], free.cmd[:k0])
    e = np.arange(hurt.flights)
    agent = hurt.failed_agent
    assert (np.abs(hurt.cmd[k0:, e, agent]) == 0).all()  # zero setpoint from the fault on
    moving = np.linalg.norm(free.vel[k0, e, agent], axis=-1)
    assert (moving > 0.2).all()  # it was flying when it failed (so the test can fail)
    k_late = int(np.searchsorted(hurt.t, FAULT_S + 6.0))
    speed = np.linalg.norm(hurt.vel[k_late:, e, agent], axis=-1)  # (T', E)
    assert (speed < 0.05).all(), speed.max()  # it hovers where it stopped
    drift = np.linalg.norm(hurt.pos[-1, e, agent] - hurt.pos[k_late, e, agent], axis=-1)
    assert (drift < 0.05).all()


def test_the_rest_still_fly_their_controller() -> None:
    hurt = _fly(FaultsConfig(kind="hover", time_s=FAULT_S, follower=2))
    k_late = int(np.searchsorted(hurt.t, FAULT_S + 6.0))
    speed = np.linalg.norm(hurt.vel[k_late:, 0, [1, 3, 4]], axis=-1)
    assert speed.max() > 0.5  # the healthy followers keep following the moving leader


def test_radio_off_loses_every_reading_of_the_failed_follower() -> None:
    r = np.random.default_rng(0).normal(size=(2, 3, 4, 4)).astype(np.float32)
    failed = np.array([[False, True, False], [False, False, False]])
    out = silence(r, failed, -105.0)
    np.testing.assert_array_equal(out[0, :, 2], np.tile(np.float32([-105.0, 0, 0, 0]), (3, 1)))
    np.testing.assert_array_equal(out[0, :, [0, 1, 3]], r[0, :, [0, 1, 3]])
    np.testing.assert_array_equal(out[1], r[1])


def test_separation_excludes_the_failed_follower_collisions_do_not() -> None:
    from i2sl.sim.metrics import step_metrics

    pos = np.zeros((2, 5, 3))
    pos[:, 1:, 0] = [1.0, 2.0, 3.0, 40.0]  # follower 4 (agent 4) is 37 m behind the others
    vel = np.zeros_like(pos)
    excluded = np.array([[False, False, False, True], [False, False, False, False]])
    m = step_metrics(pos, vel, 0.5, 8.0, excluded=excluded)
    assert m["separated"].tolist() == [0, 1]  # left behind by design in world 0 only
    assert m["d_max"][0] == pytest.approx(2.0) and m["d_max"][1] == pytest.approx(39.0)
    assert m["union"][0] == 1.0 and m["union"][1] < 1.0
    pos[:, 2, 0] = 39.8  # a healthy follower flies into the failed one
    m = step_metrics(pos, vel, 0.5, 80.0, excluded=excluded)
    assert m["colliding_pairs"].tolist() == [1, 1] and m["excluded_contacts"].tolist() == [1, 0]
    assert m["excluded_dist_min"][0] == pytest.approx(0.2) and np.isnan(m["excluded_dist_min"][1])
    # the k-nearest path (large swarms) follows the same rule
    from i2sl.sim.neighbours import nearest

    pos[:, 2, 0] = 2.5
    nb = nearest(pos[:, 1:], 2, 100.0)
    m = step_metrics(pos, vel, 0.5, 8.0, neighbours=nb, excluded=excluded)
    assert m["separated"].tolist() == [0, 1] and m["union"][0] == 1.0


def test_a_left_behind_follower_neither_ends_the_flight_nor_counts_as_a_separation() -> None:
    from i2sl.sim.metrics import flight_metrics, step_metrics

    cfg = FaultsConfig(kind="hover", time_s=6.0)
    line = LeaderConfig(pilot="random", duration_s=70.0)  # one straight line away from the failed follower
    loose = FlockingConfig(k_coh=0.0)  # no cohesion: nothing holds the others near the hovering one
    hurt = _fly(cfg, duration_s=70.0, flights=2, leader=line, flocking=loose)
    fm = flight_metrics(hurt.metrics, hurt.alive, SimConfig().control_dt)
    assert (hurt.end_reason == "time").all() and (fm["separations"] == 0).all()
    assert (fm["failed_collisions"] == 0).all()
    # the failed follower is left far behind: without the rule the same positions separate
    sim = SimConfig()
    plain = [step_metrics(p, v, sim.collision_distance_m, sim.separation_distance_m)["separated"]
             for p, v in zip(hurt.pos, hurt.vel, strict=True)]
    assert (np.max(plain, axis=0) == 1).all()


def test_bad_fault_values_are_refused() -> None:
    with pytest.raises(ConfigError, match="faults.kind='crash'"):
        FaultsConfig(kind="crash")
    with pytest.raises(ConfigError, match="faults.time_s=-1.0"):
        FaultsConfig(kind="hover", time_s=-1.0)
    with pytest.raises(ConfigError, match="faults.follower=0"):
        FaultsConfig(kind="hover", follower=0)
    with pytest.raises(ConfigError, match="faults.follower=7: must be an agent id in 1..6"):
        FaultsConfig(kind="hover", follower=7).check_swarm(6, 600.0)
    with pytest.raises(ConfigError, match="faults.time_s=600.0: must be < experiment.max_duration_s"):
        FaultsConfig(kind="hover", time_s=600.0).check_swarm(6, 600.0)
    square = LeaderConfig(pilot="square", repeats=2)
    end = flight_end_s(square, 10.0)
    assert end == pytest.approx((5.0 + 2 * 8 * 6.0) / 1.0 + 10.0)  # head start + 16 legs of 6 m, then the tail
    with pytest.raises(UserError, match="before the end of the square flight"):
        check_fault_time(FaultsConfig(kind="hover", time_s=end), square, 10.0, "square")
    check_fault_time(FaultsConfig(kind="hover", time_s=end - 1), square, 10.0, "square")


def test_failed_follower_holds_in_executed_by() -> None:
    seen = []
    world = _world(FaultsConfig(kind="hover", time_s=FAULT_S, follower=1))
    from i2sl.rollout.faults import make_fault
    from i2sl.rollout.flight import controller_policy, run_flights

    start = np.zeros((1, 5, 3))
    start[0, 1:, 1] = np.arange(1, 5) * 2.0
    run_flights(world, controller_policy(OracleController(world.flocking)), start, np.random.default_rng(0),
                history=5, max_duration_s=FAULT_S + 1, tail_s=10.0, on_step=seen.append,
                fault=make_fault(world.faults, np.array([0]), 4))
    after = [r for r in seen if r.t >= FAULT_S]
    before = [r for r in seen if world.leader.head_start_s <= r.t < FAULT_S]
    assert after and all(r.executed_by[0, 0] == HOLD and r.executed_by[0, 1] != HOLD for r in after)
    assert before and all(r.executed_by[0, 0] != HOLD for r in before)


def test_leader_distances_are_over_the_followers_still_flying() -> None:
    from i2sl.sim.metrics import step_metrics

    pos = np.zeros((1, 4, 3))
    pos[0, 1:, 0] = [1.0, 3.0, 50.0]
    excluded = np.array([[False, False, True]])
    m = step_metrics(pos, np.zeros_like(pos), 0.5, 30.0, excluded=excluded)
    assert m["leader_dist_mean"][0] == pytest.approx(2.0) and m["leader_dist_max"][0] == pytest.approx(3.0)
    m = step_metrics(pos, np.zeros_like(pos), 0.5, 30.0)
    assert m["leader_dist_mean"][0] == pytest.approx(18.0) and m["leader_dist_max"][0] == pytest.approx(50.0)


def test_collection_faults_a_share_of_episodes_and_nothing_else() -> None:
    from i2sl.rollout.collect import collect_fault

    rng = np.random.default_rng(3)
    assert collect_fault(FaultsConfig(kind="hover"), 8, 6, rng) is None  # collect_share 0: untouched stream
    assert collect_fault(FaultsConfig(kind="none", collect_share=1.0), 8, 6, rng) is None
    assert rng.random() == np.random.default_rng(3).random()  # nothing was drawn
    half = FaultsConfig(kind="hover", collect_share=0.5, time_s=20.0)
    a = collect_fault(half, 400, 6, np.random.default_rng(1))
    b = collect_fault(half, 400, 6, np.random.default_rng(1))
    np.testing.assert_array_equal(a.agent, b.agent)  # deterministic per generator
    share = (a.agent > 0).mean()
    assert 0.4 < share < 0.6 and set(a.agent[a.agent > 0].tolist()) == set(range(1, 7)) and a.time_s == 20.0
    every = collect_fault(FaultsConfig(kind="hover", collect_share=1.0, follower=2), 5, 6, np.random.default_rng(0))
    np.testing.assert_array_equal(every.agent, [2] * 5)
