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


def _substep_loop(p, state, sp):
    """The 200 Hz model as a plain loop over physics steps and agents (the reference)."""
    from i2sl.geometry import clamp_norm

    pos, vel, acc = state.pos.copy(), state.vel.copy(), state.acc.copy()
    sp = clamp_norm(np.where(np.isfinite(sp).all(-1, keepdims=True), sp, 0.0), p.max_speed[None, :])
    alpha = np.array([p.alpha_att, p.alpha_att, p.alpha_thr])
    for e in range(pos.shape[0]):
        w = state.wind[e]
        for i in range(pos.shape[1]):
            for _ in range(p.substeps):
                if p.model == "first_order":
                    vel[e, i] += (sp[e, i] - vel[e, i]) * p.alpha_fo
                else:
                    a = p.gain * (sp[e, i] - vel[e, i]) + p.drag * (sp[e, i] - w)
                    a[:2] = clamp_norm(a[:2], p.acc_xy)
                    a[2] = np.clip(a[2], -p.acc_down, p.acc_up)
                    acc[e, i] += (a - acc[e, i]) * alpha
                    vel[e, i] += (acc[e, i] - p.drag * (vel[e, i] - w)) * p.dt
                pos[e, i] += vel[e, i] * p.dt
    return pos, vel, acc


@pytest.mark.parametrize("model", ["px4", "first_order"])
@pytest.mark.parametrize("vel_p_xy", [1.8, 40.0])  # 40: the velocity loop's modes are complex (exact check)
def test_period_map_equals_substep_loop(model, vel_p_xy):
    from i2sl.sim.state import SwarmState

    sim = SimConfig(vehicle=VehicleConfig(model=model, vel_p_xy=vel_p_xy))
    p = make_params(sim, SwarmConfig(followers=4, follower_max_speed_ms=3.0), leader_speed_ms=2.0)
    rng = np.random.default_rng(7)
    e, n = 6, 5
    state = SwarmState(pos=rng.normal(size=(e, n, 3)) * 5 + [0, 0, 45], vel=rng.normal(size=(e, n, 3)),
                       acc=rng.normal(size=(e, n, 3)), wind=rng.normal(size=(e, 3)), rejected=np.zeros(e, np.int64))
    for k in range(12):  # gentle and violent setpoints: most agents linear, some at the tilt/thrust limits
        sp = rng.normal(size=(e, n, 3)) * (3.0 if k % 3 == 0 else 0.2)
        sp[0, 1] = np.nan if k == 4 else sp[0, 1]
        ref = _substep_loop(p, state, sp)
        state = step(p, state, sp, rng)
        for got, want in zip((state.pos, state.vel, state.acc), ref, strict=True):
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
    assert state.rejected[0] == 1


def test_step_leaves_its_input_state_alone():
    p = _params("px4")
    state = hovering(np.zeros((2, 3, 3)), p)
    before = (state.pos.copy(), state.vel.copy(), state.acc.copy())
    step(p, state, np.ones((2, 3, 3)), np.random.default_rng(0))
    for a, b in zip((state.pos, state.vel, state.acc), before, strict=True):
        np.testing.assert_array_equal(a, b)
