"""The platform group: iris is today's setting bit for bit (a golden flight), collision by ellipsoid."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from i2sl.config.compose import load_config
from i2sl.errors import UserError
from i2sl.rollout.experiment import fly_experiment
from i2sl.sim.metrics import step_metrics
from i2sl.workflow.build import make_controller, world_from_config
from i2sl.workflow.seeding import derive_rng

GOLDEN = Path(__file__).parents[1] / "golden" / "iris_zigzag.npz"  # flown before the platform group existed (cb6525d)
GOLDEN_OVERRIDES = ["experiment.flights=2", "experiment.max_duration_s=15", "sensor=realistic"]


@pytest.mark.parametrize("platform", [[], ["platform=iris"]], ids=["default", "platform=iris"])
def test_iris_flies_the_golden_flight_bit_for_bit(platform) -> None:
    cfg = load_config([*GOLDEN_OVERRIDES, *platform])[0]
    assert cfg.platform == "iris" and cfg.sim.ellipsoid is None
    world = world_from_config(cfg)
    log = fly_experiment(world, make_controller(cfg, world), cfg.experiment,
                         derive_rng(cfg.seed, "flights", cfg.experiment.name), cfg.seed)
    with np.load(GOLDEN) as gold:
        for name in ("pos", "vel", "cmd", "readings", "alive"):
            assert np.array_equal(getattr(log, name), gold[name]), name


def _pair(d: list[float]) -> np.ndarray:
    """(1, 3, 3) positions: the leader far away, two followers d apart."""
    pos = np.zeros((1, 3, 3))
    pos[0, 0] = [50.0, 50.0, 1.0]
    pos[0, 1] = [0.0, 0.0, 1.0]
    pos[0, 2] = np.array([0.0, 0.0, 1.0]) + d
    return pos


@pytest.mark.parametrize(("d", "sphere", "ellipsoid", "scaled"), [
    ([0.10, 0.0, 0.0], 1, 1, 0.10 / 0.12),   # beside: inside both
    ([0.20, 0.0, 0.0], 1, 0, 0.20 / 0.12),   # beside, 0.2 m: the sphere's 0.5 m still collides, the ellipsoid not
    ([0.0, 0.0, 0.25], 1, 1, 0.25 / 0.30),   # 0.25 m above: inside the downwash ellipsoid
    ([0.0, 0.0, 0.35], 1, 0, 0.35 / 0.30),   # 0.35 m above: outside it
    ([0.08, 0.0, 0.2], 1, 1, float(np.hypot(0.08 / 0.12, 0.2 / 0.3))),
    ([0.11, 0.0, 0.2], 1, 0, float(np.hypot(0.11 / 0.12, 0.2 / 0.3))),
])
def test_ellipsoid_collisions_and_scaled_distance(d, sphere, ellipsoid, scaled) -> None:
    pos, vel = _pair(d), np.zeros((1, 3, 3))
    s = step_metrics(pos, vel, 0.5, 30.0)
    e = step_metrics(pos, vel, 0.5, 30.0, ellipsoid=(0.12, 0.30))
    assert int(s["colliding_pairs"][0]) == sphere and int(e["colliding_pairs"][0]) == ellipsoid
    assert e["d_min"][0] == s["d_min"][0]  # d_min stays a centre distance
    assert e["d_min_scaled"][0] == pytest.approx(scaled)
    assert s["d_min_scaled"][0] == pytest.approx(np.linalg.norm(d) / 0.5)


def test_ellipsoid_counts_the_leader_and_the_nearest_path_agrees() -> None:
    rng = np.random.default_rng(3)
    pos = rng.uniform(0.0, 1.2, (4, 12, 3))
    vel = np.zeros_like(pos)
    exact = step_metrics(pos, vel, 0.5, 30.0, ellipsoid=(0.12, 0.30))
    from i2sl.sim.neighbours import nearest

    approx = step_metrics(pos, vel, 0.5, 30.0, neighbours=nearest(pos[:, 1:], 10), ellipsoid=(0.12, 0.30))
    assert np.array_equal(exact["colliding_pairs"], approx["colliding_pairs"])
    assert np.allclose(exact["d_min_scaled"], approx["d_min_scaled"])
    pos2 = np.zeros((1, 3, 3))
    pos2[0, 1] = [0.0, 0.0, 0.2]  # a follower 0.2 m above the leader: a leader contact under the ellipsoid
    pos2[0, 2] = [5.0, 0.0, 0.0]
    m = step_metrics(pos2, np.zeros_like(pos2), 0.5, 30.0, ellipsoid=(0.12, 0.30))
    assert int(m["leader_contacts"][0]) == 1 and int(m["colliding_pairs"][0]) == 1


@pytest.mark.parametrize(("override", "needle"), [
    ("sim.ellipsoid_xy_m=0", "sim.ellipsoid_xy_m=0.0: must be > 0"),
    ("sim.ellipsoid_z_m=-0.3", "sim.ellipsoid_z_m=-0.3: must be > 0"),
    ("sim.collision_shape=cube", "sim.collision_shape='cube': must be one of"),
    ("platform=hovercraft", "platform=hovercraft: unknown option; choose one of"),
    ("sim.floor_guard_m=-1", "sim.floor_guard_m=-1.0: must be >= 0"),
    ("sim.floor_guard_k=0", "sim.floor_guard_k=0.0: must be > 0"),
    ("sim.floor_contact_m=-0.1", "sim.floor_contact_m=-0.1: must be >= 0"),
])
def test_bad_platform_input_is_refused(override, needle) -> None:
    with pytest.raises(UserError, match=needle.replace("(", r"\(").replace(".", r"\.")):
        load_config([override])


def _hover_pair(engine: str, dz: float, dxy: float = 0.0):  # noqa: ANN202
    """A Crazyflie world of one leader far away and two followers, one dz below (and dxy beside) the other."""
    from i2sl.physics.select import physics_factory
    from i2sl.sim.state import make_params

    over = ["platform=crazyflie", "swarm.followers=2"] + (["sim=rotorpy", "platform=crazyflie"] if engine == "rotorpy" else [])
    cfg = load_config(over)[0]
    params = make_params(cfg.sim, cfg.swarm, 0.3)
    phys = physics_factory(cfg.sim)(cfg.sim, params)
    pos = np.array([[[5.0, 5.0, 1.0], [0.0, 0.0, 1.0 + dz], [dxy, 0.0, 1.0]]])
    return cfg, phys, phys.hover(pos)


@pytest.mark.parametrize("engine", ["reduced", "rotorpy"])
def test_a_crazyflie_hovering_0_2_m_under_another_is_pushed_down_by_the_measured_amount(engine) -> None:
    """Neural-Swarm's Crazyflies: 14.9 gf exp(-dz / 0.685 m) on the axis, 11.1 gf (3.41 m/s^2) at 0.2 m."""
    from i2sl.sim.downwash import downwash_accel

    cfg, phys, s0 = _hover_pair(engine, 0.2)
    want = 4.57 * np.exp(-0.2 / 0.685)  # [m/s^2] on a 32 g vehicle: 11.1 gf
    got = downwash_accel(s0.pos, cfg.sim.downwash)
    assert got[0, 2, 2] == pytest.approx(-want) and got[0, 1, 2] == 0.0 and not got[0, 0].any()
    assert got[0, 2, 2] * 0.032 / 9.81 * 1000 == pytest.approx(-11.1, abs=0.05)  # in gram-force
    rng = np.random.default_rng(0)
    s1 = phys.step(s0, np.zeros((1, 3, 3)), rng)  # one control period, zero velocity setpoints
    dt = cfg.sim.control_dt
    lower, upper = s1.vel[0, 2, 2], s1.vel[0, 1, 2]
    assert abs(upper) < 1e-6  # the upper one feels nothing (RotorPy's hover drifts by 1e-7)
    # the velocity loop pushes back within the period, so the lower one sinks, by less than free fall
    assert -want * dt < lower < -0.2 * want * dt, lower
    assert s1.pos[0, 2, 2] < 1.0 - 1e-4  # it lost height
    _, phys_b, s0b = _hover_pair(engine, 0.2, dxy=0.3)  # 0.3 m beside: outside the jet (sigma 4 cm)
    s1b = phys_b.step(s0b, np.zeros((1, 3, 3)), rng)
    assert abs(s1b.vel[0, 2, 2]) < 1e-6


def test_downwash_fades_with_height_and_offset_and_adds_up() -> None:
    from i2sl.sim.downwash import DownwashConfig, downwash_accel

    dw = DownwashConfig(enabled=True)
    pos = np.zeros((1, 4, 3))
    pos[0, 1, 2], pos[0, 2, 2], pos[0, 3] = 0.3, 0.6, [0.05, 0.0, 0.3]
    a = downwash_accel(pos, dw)[0, :, 2]
    on_axis = 4.57 * (np.exp(-0.3 / 0.685) + np.exp(-0.6 / 0.685))
    beside = 4.57 * np.exp(-0.3 / 0.685) * np.exp(-0.05**2 / (2 * (0.0224 + 0.089 * 0.3) ** 2))
    assert a[0] == pytest.approx(-(on_axis + beside))  # three agents above it push agent 0
    assert a[2] == 0.0 and -a[0] > -a[1] > 0  # the top one feels nothing; less push higher up
    far = pos.copy()
    far[0, 1, 2] = 1.2  # beyond range_m = 1 m: no push
    assert downwash_accel(far[:, :2], dw)[0, 0, 2] == 0.0


@pytest.mark.parametrize("guard", [True, False], ids=["guarded", "unguarded"])
def test_the_crazyflie_expert_keeps_off_the_floor_only_with_the_guard(guard) -> None:
    """From the line spawn the oracle's single file buckles vertically: one follower lands within
    15 s of the release without the floor guard, none comes below 0.4 m with it (docs/platform.md)."""
    over = ["platform=crazyflie", "controller=oracle", "experiment.flights=2", "experiment.max_duration_s=20"]
    cfg = load_config([*over, *([] if guard else ["sim.floor_guard_m=0"])])[0]
    world = world_from_config(cfg)
    log = fly_experiment(world, make_controller(cfg, world), cfg.experiment,
                         derive_rng(cfg.seed, "flights", cfg.experiment.name), cfg.seed)
    lowest = log.metrics["z_min"].min(axis=0)  # (E,)
    contacts = log.metrics["floor_contacts"].max(axis=0)
    if guard:
        assert (lowest > 0.4).all() and (contacts == 0).all()
    else:
        assert (lowest < 0.0145).all() and (contacts > 0).all()


def test_takeoff_spread_puts_each_follower_at_its_own_altitude_by_id() -> None:
    from i2sl.rollout.world import take_off, takeoff_altitudes
    from i2sl.sim.spawn import line_spawn

    np.testing.assert_array_equal(takeoff_altitudes(1.0, 0.0, 6), np.ones(6))
    np.testing.assert_allclose(takeoff_altitudes(1.0, 0.4, 6), [1.0, 0.8, 0.9, 1.0, 1.1, 1.2])
    cfg = load_config(["platform=crazyflie", "sim.takeoff_spread_m=0.4"])[0]
    world = world_from_config(cfg)
    state, _ = take_off(world, line_spawn(2, cfg.swarm, 0.0), np.random.default_rng(0))
    want = takeoff_altitudes(1.0, 0.4, state.pos.shape[1])  # the climb stops within 0.1 m of its target
    np.testing.assert_allclose(state.pos[..., 2], np.broadcast_to(want, state.pos.shape[:2]), atol=0.1)
    assert (np.diff(state.pos[0, 1:, 2]) > 0.05).all()  # no two followers at one height
    with pytest.raises(Exception, match="sim.takeoff_spread_m"):
        load_config(["platform=crazyflie", "sim.takeoff_spread_m=2.5"])
