"""RotorPy positions feed the same world: sensor, metrics, flight log; config and bad inputs."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from i2sl.errors import ConfigError, UserError
from i2sl.flocking.config import FlockingConfig
from i2sl.flocking.controllers import OracleController
from i2sl.physics.rotorpy_backend import RigidState
from i2sl.physics.select import physics_factory
from i2sl.rollout.config import ExperimentConfig, LeaderConfig
from i2sl.rollout.experiment import fly_experiment
from i2sl.rollout.world import World
from i2sl.sensors.config import SensorConfig
from i2sl.sim.config import RotorPyConfig, SimConfig, SwarmConfig
from i2sl.sim.metrics import step_metrics


def _world(engine: str = "rotorpy") -> World:
    sim = SimConfig(engine=engine, takeoff="instant")
    return World.build(sim=sim, swarm=SwarmConfig(followers=3), flocking=FlockingConfig(), sensor=SensorConfig(),
                       leader=LeaderConfig(), physics=physics_factory(sim))


def test_positions_feed_the_same_sensor_and_metrics() -> None:
    world = _world()
    assert world.physics.name == "rotorpy"
    exp = ExperimentConfig(flights=2, max_duration_s=1.5)
    log = fly_experiment(world, OracleController(world.flocking), exp, np.random.default_rng(0), seed=0)
    state = world.physics.hover(np.zeros((2, 4, 3)) + [0.0, 0.0, 45.0])
    assert isinstance(state, RigidState)
    readings = world.sense(state.pos + np.arange(4)[None, :, None], np.random.default_rng(0))
    assert readings.shape == (2, 3, 4, 4) and np.isfinite(readings).all()
    m = step_metrics(state.pos + np.arange(4)[None, :, None], state.vel, world.sim.collision_distance_m,
                     world.sim.separation_distance_m)
    assert m["colliding_pairs"].shape == (2,)
    assert log.pos.shape[1:] == (2, 4, 3) and np.isfinite(log.readings).all()
    assert set(log.metrics) >= {"colliding_pairs", "separated"}
    # the same flight on the reduced model: the same log layout, nearby but not equal trajectories
    ref = fly_experiment(_world("reduced"), OracleController(world.flocking), exp, np.random.default_rng(0), seed=0)
    assert ref.pos.shape == log.pos.shape and ref.readings.shape == log.readings.shape
    gap = np.abs(ref.pos - log.pos).max()
    assert 0 < gap < 2.0, gap


def test_world_build_without_a_factory_refuses_rotorpy() -> None:
    sim = SimConfig(engine="rotorpy")
    with pytest.raises(UserError, match="sim.engine='rotorpy'"):
        World.build(sim=sim, swarm=SwarmConfig(), flocking=FlockingConfig(), sensor=SensorConfig(), leader=LeaderConfig())


@pytest.mark.parametrize(("kwargs", "needle"), [
    ({"dt_s": -0.01}, "sim.rotorpy.dt_s=-0.01"),
    ({"dt_s": 0.02}, "sim.rotorpy.dt_s=0.02"),
    ({"gust_sigma_ms": -1.0}, "sim.rotorpy.gust_sigma_ms=-1.0"),
    ({"vehicle": "nope"}, "sim.rotorpy.vehicle='nope'"),
    ({"motor_noise_rad_s": -1.0}, "sim.rotorpy.motor_noise_rad_s=-1.0"),
])
def test_config_checks(kwargs: dict, needle: str) -> None:
    with pytest.raises(ConfigError, match=needle.replace(".", r"\.").replace("(", r"\(")):
        RotorPyConfig(**kwargs)


def test_dt_must_divide_the_control_period() -> None:
    with pytest.raises(ConfigError, match="must divide the control period"):
        SimConfig(engine="rotorpy", rotorpy=RotorPyConfig(dt_s=0.003))


@pytest.mark.parametrize(("argv", "needle"), [
    (["zigzag", "sim=rotorpy", "sim.rotorpy.dt_s=-0.01"], "sim.rotorpy.dt_s=-0.01: must be in (0, 0.01]"),
    (["zigzag", "sim=rotorpy_gusty", "sim.rotorpy.gust_sigma_ms=-1"], "sim.rotorpy.gust_sigma_ms=-1"),
    (["zigzag", "sim=rotorpy", "sim.rotorpy.vehicle=nope"], "sim.rotorpy.vehicle='nope': must be one of"),
    (["zigzag", "sim=rotorpy", "sim.engine=bullet"], "sim.engine='bullet': must be one of"),
    (["fidelity", "fidelity.settle_band=2"], "fidelity.settle_band=2.0: must be in (0, 1)"),
])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(argv, needle, tmp_path, monkeypatch) -> None:
    from i2sl.cli.main import app

    monkeypatch.chdir(tmp_path)
    res = CliRunner().invoke(app, argv)
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert res.exit_code == 2, res.output
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], res.output
    assert list(tmp_path.iterdir()) == []


def test_the_sim_options_select_the_engines() -> None:
    from i2sl.config.compose import load_config

    rp, _ = load_config(["sim=rotorpy"])
    gusty, _ = load_config(["sim=rotorpy_gusty"])
    default, _ = load_config([])
    assert (rp.sim.engine, rp.sim.takeoff, rp.sim.rotorpy.gust, rp.sim.rotorpy.motor_noise_rad_s) == (
        "rotorpy", "instant", False, 0.0)
    assert rp.sim.rotorpy.dt_s <= 0.01 and rp.sim.rotorpy.aero and rp.sim.rotorpy.vehicle == "iris"
    assert gusty.sim.engine == "rotorpy" and gusty.sim.rotorpy.gust and gusty.sim.rotorpy.gust_sigma_ms == 0.5
    assert default.sim.engine == "reduced"
