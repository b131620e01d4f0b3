"""A sensor-only controller flies a big swarm on the k-nearest cut-off through its k strongest readings."""

from __future__ import annotations

import numpy as np
import pytest

from i2sl.contracts.controllers import ReadingsController
from i2sl.contracts.readings import VALID, ReadingWindow
from i2sl.errors import UserError
from i2sl.flocking.config import FlockingConfig
from i2sl.policy.config import ModelConfig
from i2sl.policy.controller import LearnedController
from i2sl.policy.features import FeatureLayout
from i2sl.policy.models import I2SLNet
from i2sl.rollout.config import ExperimentConfig, LeaderConfig
from i2sl.rollout.experiment import fly_experiment
from i2sl.rollout.world import World
from i2sl.sensors.config import SensorConfig
from i2sl.sim.config import SimConfig, SwarmConfig


class _Spy(ReadingsController):
    """Records the windows the learned controller is given."""

    def __init__(self, inner: LearnedController) -> None:
        self.inner = inner
        self.history = inner.history
        self.name = "learned"
        self.windows: list[ReadingWindow] = []

    def command(self, window: ReadingWindow) -> np.ndarray:
        self.windows.append(ReadingWindow(readings=window.readings.copy(), ids=window.ids.copy()))
        return self.inner.command(window)


def _world(k: int) -> World:
    return World.build(sim=SimConfig(takeoff="instant"), swarm=SwarmConfig(followers=100, spawn="random"),
                       flocking=FlockingConfig(expert="reynolds_safe", max_neighbours=8),
                       sensor=SensorConfig(k_strongest=k), leader=LeaderConfig())


def test_learned_flies_100_followers_on_its_8_strongest_readings() -> None:
    cfg = ModelConfig(name="set", hidden=8)
    net = I2SLNet(cfg, FeatureLayout(encoding="sincos", history=cfg.history, followers=6, floor_dbm=-105.0))
    spy = _Spy(LearnedController(net, vmax_ms=2.0))
    world = _world(8)
    assert world.heard == 32  # the receiver hears its 32 nearest, keeps the 8 strongest
    exp = ExperimentConfig(flights=1, max_duration_s=6.0, stop_on_separation=False, stop_on_collision=False)
    log = fly_experiment(world, spy, exp, np.random.default_rng(0), 0)
    assert log.alive.sum() == 60 and np.isfinite(log.cmd).all()
    assert np.abs(log.cmd[-1, 0, 1:]).max() > 0  # the followers were commanded
    w = spy.windows[-1]
    assert w.readings.shape == (1, 100, 5, 9, 4) and w.ids.shape == (1, 100, 9)
    ids = w.ids[0]
    assert (ids[:, 0] == 0).all() and (ids[:, 1:] != np.arange(1, 101)[:, None]).all()  # leader, never itself
    got = ids[:, 1:] > 0
    assert got.sum(axis=1).min() >= 7  # the swarm is dense: (nearly) every follower keeps 8
    assert (w.readings[0, :, -1, 1:, VALID][got] == 1).all()
    newest = w.readings[0, :, -1, 1:, 0]  # strongest first
    assert (np.diff(np.where(got, newest, -np.inf), axis=1)[got[:, 1:]] <= 0).all()


def test_a_sensor_only_controller_needs_k_under_the_cut_off() -> None:
    cfg = ModelConfig(name="set", hidden=8)
    net = I2SLNet(cfg, FeatureLayout(encoding="sincos", history=cfg.history, followers=6, floor_dbm=-105.0))
    with pytest.raises(UserError, match="sensor.k_strongest=0"):
        fly_experiment(_world(0), LearnedController(net, vmax_ms=2.0), ExperimentConfig(max_duration_s=1.0),
                       np.random.default_rng(0), 0)
