"""i2sl.env: PettingZoo's own API and seed tests, the env step is the flight loop's step, layout, bad input."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

from i2sl.contracts.controllers import TruthView
from i2sl.env import BatchedSwarmEnv, RewardConfig, SwarmEnv, episode_rng
from i2sl.env.reward import flocking_reward, reward_terms
from i2sl.errors import ConfigError, UserError
from i2sl.flocking.controllers import OracleController
from i2sl.rollout.experiment import fly_experiment

# short flights: 2 s of head start (20 steps), then 2 s with the followers acting
SHORT = ["experiment.max_duration_s=4", "leader.head_start_s=2", "sim.takeoff=instant"]


def test_parallel_api_test() -> None:
    parallel_api_test(SwarmEnv(SHORT), num_cycles=100)


def test_parallel_seed_test() -> None:
    parallel_seed_test(lambda: SwarmEnv(SHORT), num_cycles=100)


def test_spaces_and_observation_layout() -> None:
    env = SwarmEnv([*SHORT, "swarm.followers=4"])
    obs, infos = env.reset(seed=3)
    assert env.agents == ["follower_1", "follower_2", "follower_3", "follower_4"]
    space = env.observation_space("follower_2")
    assert space.shape == (4, 5, 4) and space.dtype == np.float32  # (1 + K, H, 4), K = F - 1
    assert env.action_space("follower_1").high.tolist() == [env.cfg.flocking.vmax_ms] * 3
    lead, nb = env.window.leader()[0], env.window.neighbours()[0]  # (F, H, 4), (F, H, K, 4)
    for i, a in enumerate(env.agents):
        assert space.contains(obs[a])
        np.testing.assert_array_equal(obs[a][0], lead[i])
        np.testing.assert_array_equal(obs[a][1:], np.moveaxis(nb[i], 1, 0))
    with pytest.raises(ValueError, match="follower_9"):
        env.observation_space("follower_9")


def test_k_strongest_and_uwb_observations_fit_their_space() -> None:
    env = SwarmEnv([*SHORT, "swarm.followers=10", "flocking.max_neighbours=4", "sensor.k_strongest=3"])
    obs, _ = env.reset(seed=1)
    assert env.observation_space("follower_1").shape == (4, 5, 4)  # leader + the 3 strongest
    assert all(env.observation_space(a).contains(o) for a, o in obs.items())
    env = SwarmEnv([*SHORT, "sensor=uwb"])
    obs, _ = env.reset(seed=1)
    assert all(env.observation_space(a).contains(o) for a, o in obs.items())


def test_messages_observations_carry_12_channels() -> None:
    """sensor.messages (sensor=uwb_twr): the Box is (1 + K, H, 12); each neighbour's message is 0 where
    its reading is lost, the follower's own state is in every slot, received or not."""
    from i2sl.contracts.readings import MESSAGE, OWN, VALID

    env = SwarmEnv([*SHORT, "platform=crazyflie", "sensor=uwb_twr", "sensor.relative_ekf=false", "sensor.packet_loss=0.3",
                    "swarm.followers=4"])
    obs, _ = env.reset(seed=2)
    space = env.observation_space("follower_1")
    assert space.shape == (4, 5, 12) and env.batch.channels == 12
    oracle = OracleController(env.cfg.flocking)
    for _ in range(10):  # the followers act
        act = oracle.command(TruthView(pos=env.batch.state.pos, vel=env.batch.state.vel))[0]
        obs, *_ = env.step({a: act[i] for i, a in enumerate(env.agents)})
    assert all(space.contains(o) for o in obs.values())
    o = np.stack([obs[a] for a in env.possible_agents])  # (F, 1 + K, H, 12)
    lost = o[..., VALID] < 0.5
    assert lost.any() and (~lost).any()
    assert (o[..., MESSAGE][lost] == 0).all() and (o[..., MESSAGE][~lost] != 0).any()
    assert (o[..., OWN] == o[:, :1, :, OWN]).all() and (o[..., OWN] != 0).any()
    plain = SwarmEnv([*SHORT, "swarm.followers=4"])
    assert plain.observation_space("follower_1").shape == (4, 5, 4) and plain.batch.channels == 4


def _oracle_flight(env: BatchedSwarmEnv, seed: int) -> tuple[list[np.ndarray], np.ndarray, dict]:
    """Step ``env`` with the oracle until every world has ended: positions after reset and each step."""
    oracle = OracleController(env.cfg.flocking)
    env.reset(seed=seed)
    pos = [env.state.pos.copy()]
    info = {}
    while info.get("alive", env.alive).any():
        cmd = oracle.command(TruthView(pos=env.state.pos, vel=env.state.vel))
        _, _, _, _, info = env.step(cmd)
        pos.append(env.state.pos.copy())
    return pos, env.steps.copy(), info


@pytest.mark.parametrize("worlds", [1, 4])
def test_stepping_with_the_oracle_flies_the_flight_of_fly_experiment(worlds: int) -> None:
    # a weak separation gain: seed 5's flights end by collision at steps 51, 81 and by time (90), so an
    # ended world keeps being simulated beside the others, as in run_flights
    ovr = ["experiment.max_duration_s=9", "leader.head_start_s=1", "flocking=reynolds", "flocking.k_sep=3",
           "swarm.spawn=random"]
    env = BatchedSwarmEnv(ovr, worlds=worlds, autoreset=False)
    pos, steps, info = _oracle_flight(env, seed=5)
    exp = dataclasses.replace(env.cfg.experiment, flights=worlds)
    log = fly_experiment(env.world, OracleController(env.cfg.flocking), exp, episode_rng(5, 0), seed=5)
    release = env.release_k
    np.testing.assert_array_equal(steps, log.alive.sum(axis=0))
    assert info["reason"].tolist() == log.end_reason.tolist()
    if worlds == 4:
        assert log.end_reason.tolist() == ["time", "collision", "collision", "time"]
    for j, p in enumerate(pos[: log.pos.shape[0] - release]):
        alive = log.alive[release + j]
        np.testing.assert_array_equal(p[alive], log.pos[release + j][alive])  # bit for bit


def test_readings_controller_through_env_window(tmp_path) -> None:
    """docs/env.md's example: the learned controller (a tiny random network here) flies the env."""
    import torch

    from i2sl.artefacts.layout import model_path
    from i2sl.policy.checkpoint import save_checkpoint
    from i2sl.policy.config import ModelConfig
    from i2sl.policy.features import FeatureLayout
    from i2sl.policy.models import I2SLNet
    from i2sl.workflow.build import make_controller

    torch.manual_seed(0)
    mcfg = ModelConfig(name="set", hidden=8, activation="silu", angle_encoding="sincos")
    net = I2SLNet(mcfg, FeatureLayout(encoding="sincos", history=5, followers=6, floor_dbm=-105.0))
    save_checkpoint(model_path(tmp_path, 1), net, mcfg, {"iteration": 1})

    env = SwarmEnv([*SHORT, "controller=learned", f"paths.models={tmp_path}", "iteration=1"])
    controller = make_controller(env.cfg, env.world)
    obs, _ = env.reset(seed=0)
    controller.reset(1)
    total = 0.0
    while env.agents:
        cmd = controller.command(env.window)  # (1, F, 3) [m/s] from the readings only
        obs, rewards, term, trunc, infos = env.step(dict(zip(env.agents, cmd[0], strict=True)))
        total += sum(rewards.values())
    assert np.isfinite(total) and infos["follower_1"]["reason"] in ("time", "collision", "separation")


def test_batched_shapes_and_auto_reset() -> None:
    env = BatchedSwarmEnv(SHORT, worlds=2)
    obs, info = env.reset(seed=7)
    assert obs.shape == (2, 6, 6, 5, 4) and obs.dtype == np.float32 and info["episode"] == 0
    fresh = BatchedSwarmEnv(SHORT, worlds=2)
    fresh.reset(seed=7)
    second, _ = fresh.reset()  # the seed's next episode
    zero = np.zeros((2, 6, 3))
    for _ in range(env.max_k):
        obs, rew, term, trunc, info = env.step(zero)
        assert rew.shape == (2, 6) and term.shape == trunc.shape == (2,)
        if info["reset"]:
            break
    assert info["reset"] and info["episode"] == 1 and info["alive"].all()
    assert info["final_obs"].shape == obs.shape and (term | trunc).any()
    np.testing.assert_array_equal(obs, second)


def test_expert_reward_is_zero_for_the_oracle_and_rerun_render(tmp_path) -> None:
    path = tmp_path / "env.rrd"
    env = SwarmEnv(SHORT, expert_reward=True, render_mode="rerun", render_path=path)
    oracle = OracleController(env.cfg.flocking)
    env.reset(seed=2)
    env.render()
    for _ in range(3):
        b = env.batch
        cmd = oracle.command(TruthView(pos=b.state.pos, vel=b.state.vel))[0]
        _, _, _, _, infos = env.step(dict(zip(env.agents, cmd, strict=True)))
        env.render()
        assert all(infos[a]["expert_ms"] == 0.0 for a in env.possible_agents)
    env.close()
    assert path.is_file() and path.stat().st_size > 0


def test_reward_golden_values() -> None:
    cfg = RewardConfig(w_expert=1.0)
    # leader at the origin; followers 0.4 m apart at 20 m; a third one alone at 6.5 m from the nearest
    pos = np.array([[[0, 0, 0], [20, 0, 0], [20.4, 0, 0], [26.9, 0, 0]]], dtype=float)
    act = np.zeros((1, 3, 3))
    exp = np.array([[[0, 0, 0], [3, 4, 0], [0, 0, 0]]], dtype=float)
    t = reward_terms(cfg, pos, np.array([True]), action=act, expert=exp)
    np.testing.assert_allclose(t["spacing_m"], [[0.6, 0.6, 0.5]])
    np.testing.assert_allclose(t["leader_m"], [[8.0, 8.4, 14.9]])
    np.testing.assert_allclose(t["collision"], [[1, 1, 1]])
    np.testing.assert_allclose(t["expert_ms"], [[0, 5, 0]])
    np.testing.assert_allclose(flocking_reward(cfg, t), [[-11.4, -16.44, -11.99]])


@pytest.mark.parametrize(("ovr", "exc", "needle"), [
    (["swarm.nope=1"], ConfigError, "swarm.nope"),
    (["swarm.followers=0"], ConfigError, "swarm.followers"),
    (["sensor=nope"], ConfigError, "sensor"),
    (["faults=hover"], UserError, "faults.kind"),
])
def test_bad_config_is_one_line(ovr, exc, needle) -> None:
    with pytest.raises(exc, match=needle) as info:
        SwarmEnv(ovr)
    assert "\n" not in str(info.value)


def test_bad_actions_are_value_errors() -> None:
    env = SwarmEnv(SHORT)
    env.reset(seed=0)
    good = {a: np.zeros(3) for a in env.agents}
    with pytest.raises(ValueError, match=r"shape \(2,\)"):
        env.step({**good, "follower_1": np.zeros(2)})
    with pytest.raises(ValueError, match="not finite"):
        env.step({**good, "follower_2": np.array([0.0, np.nan, 0.0])})
    with pytest.raises(ValueError, match="missing agents"):
        env.step({"follower_1": np.zeros(3)})
    batched = BatchedSwarmEnv(SHORT, worlds=2)
    batched.reset(seed=0)
    with pytest.raises(ValueError, match=r"expected \(2, 6, 3\)"):
        batched.step(np.zeros((6, 3)))
    with pytest.raises(ValueError, match="not finite"):
        batched.step(np.full((2, 6, 3), np.inf))


def test_a_flight_the_head_start_ended_is_reported_at_the_first_step() -> None:
    ovr = ["experiment.max_duration_s=1", "leader.head_start_s=2", "sim.takeoff=instant"]  # time is up at step 9
    env = SwarmEnv(ovr)
    env.reset(seed=0)
    pos = env.state()
    _, rewards, term, trunc, infos = env.step({a: np.ones(3) for a in env.agents})
    assert env.agents == [] and all(trunc.values()) and not any(term.values())
    assert set(rewards.values()) == {0.0} and infos["follower_1"]["reason"] == "time"
    np.testing.assert_array_equal(env.state(), pos)  # nothing moved
    batched = BatchedSwarmEnv(ovr, worlds=2)
    batched.reset(seed=0)
    _, rew, term, trunc, info = batched.step(np.zeros((2, 6, 3)))
    assert trunc.all() and not term.any() and (rew == 0).all() and info["reset"] and info["episode"] == 1
