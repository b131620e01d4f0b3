"""Physics invariants of the reduced PX4-like model."""

import dataclasses

import numpy as np
import pytest

from i2sl.sim.config import SimConfig, SwarmConfig, VehicleConfig, WindConfig
from i2sl.sim.dynamics import step
from i2sl.sim.state import hovering, make_params


def _params(model="px4", wind=False, **sim_kw):
    sim = SimConfig(vehicle=VehicleConfig(model=model), wind=WindConfig(enabled=wind), **sim_kw)
    return make_params(sim, SwarmConfig(followers=2, follower_max_speed_ms=5.0), leader_speed_ms=5.0)


def _fly(params, sp, seconds, pos0=None):
    pos = np.zeros((1, 3, 3)) if pos0 is None else pos0
    pos[..., 2] = 45.0
    state = hovering(pos, params)
    rng = np.random.default_rng(0)
    trace = []
    for _ in range(int(seconds * 10)):
        state = step(params, state, sp, rng)
        trace.append(state.vel.copy())
    return state, np.stack(trace)


@pytest.mark.parametrize("model", ["px4", "first_order"])
def test_hover_holds_altitude(model):
    p = _params(model)
    state, _ = _fly(p, np.zeros((1, 3, 3)), 60)
    assert np.abs(state.pos[..., 2] - 45.0).max() < 1e-9
    assert np.abs(state.pos[..., :2]).max() < 1e-9


@pytest.mark.parametrize("model", ["px4", "first_order"])
def test_velocity_step_settles_without_overshoot(model):
    p = _params(model)
    sp = np.zeros((1, 3, 3))
    sp[..., 0] = 1.0
    _, trace = _fly(p, sp, 6)
    vx = trace[:, 0, 0, 0]
    assert vx.max() <= 1.0 * 1.02, "overshoot beyond 2 %"
    settle = np.argmax(np.abs(vx - 1.0) < 0.02) / 10.0  # first time within 2 %
    assert 0.3 < settle < 3.0
    assert abs(vx[-1] - 1.0) < 1e-3, "no steady-state error (drag feed-forward)"


def test_tilt_limits_horizontal_acceleration():
    p = _params("px4")
    sp = np.zeros((1, 3, 3))
    sp[..., 0] = 5.0
    state = hovering(np.zeros((1, 3, 3)), p)
    prev = state.vel.copy()
    state = step(p, state, sp, np.random.default_rng(0))
    acc = (state.vel - prev)[..., 0] / 0.1
    assert acc.max() <= p.acc_xy + 1e-9


def test_speed_limit_per_role_and_rejected_setpoints():
    sim = SimConfig(vehicle=VehicleConfig(model="first_order"))
    p = make_params(sim, SwarmConfig(followers=2, follower_max_speed_ms=1.0), leader_speed_ms=0.7)
    sp = np.full((1, 3, 3), 10.0)
    sp[0, 2] = np.nan
    state = hovering(np.zeros((1, 3, 3)), p)
    rng = np.random.default_rng(0)
    for _ in range(50):
        state = step(p, state, sp, rng)
    speed = np.linalg.norm(state.vel, axis=-1)[0]
    assert speed[0] == pytest.approx(0.7, rel=1e-3)
    assert speed[1] == pytest.approx(1.0, rel=1e-3)
    assert speed[2] < 1e-9, "a NaN setpoint is refused (hover)"
    assert state.rejected[0] == 50


def test_wind_pushes_hovering_vehicle_and_is_seeded():
    p = _params("px4", wind=True)
    p = dataclasses.replace(p, wind_mean=np.array([2.0, 0.0, 0.0]))
    s1, _ = _fly(p, np.zeros((1, 3, 3)), 5)
    s2, _ = _fly(p, np.zeros((1, 3, 3)), 5)
    assert np.array_equal(s1.pos, s2.pos)
    # drag feed-forward is computed with the true wind, so the vehicle holds its velocity setpoint
    assert np.abs(s1.vel).max() < 0.5


def test_physics_rate_must_divide():
    from i2sl.errors import ConfigError

    with pytest.raises(ConfigError, match="physics_hz"):
        SimConfig(physics_hz=205, control_hz=10)
