"""The reduced PX4-like multicopter: velocity setpoints in, positions out (pure, batched)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from i2sl.geometry import clamp_norm
from i2sl.sim.state import SimParams, SwarmState


def sanitize_setpoint(vel_sp: np.ndarray, params: SimParams) -> tuple[np.ndarray, np.ndarray]:
    """Refuse non-finite setpoints like an autopilot (hover instead) and apply role speed limits.

    Args:
        vel_sp: (E, N, 3) requested velocity [m/s].
        params: simulator parameters.

    Returns:
        the setpoint actually tracked (E, N, 3) [m/s] and the per-world count of refused agents (E,).
    """
    bad = ~np.isfinite(vel_sp).all(axis=-1)  # (E, N)
    sp = np.where(bad[..., None], 0.0, vel_sp)
    return clamp_norm(sp, params.max_speed[None, :]), bad.sum(axis=1)


def _wind_step(wind: np.ndarray, params: SimParams, dt: float, rng: np.random.Generator) -> np.ndarray:
    """Exact Ornstein–Uhlenbeck update over ``dt`` (per world)."""
    if not params.wind_on:
        return wind
    a = np.exp(-dt / params.wind_tau)
    noise = rng.standard_normal(wind.shape) * params.wind_sigma * np.sqrt(1.0 - a * a)
    return params.wind_mean + a * (wind - params.wind_mean) + noise


def step(params: SimParams, state: SwarmState, vel_sp: np.ndarray, rng: np.random.Generator) -> SwarmState:
    """Advance all worlds by one control period under velocity setpoints.

    PX4-like model (per physics step, dt = 1/physics_hz): the velocity loop asks for
    ``a_des = K (v_sp - v) + drag (v_sp - wind)`` (P gain plus drag feed-forward, so a constant
    setpoint is tracked without steady-state error), limited to the tilt/acceleration envelope;
    the achieved acceleration follows with first-order tilt (x, y) and thrust (z) lags; linear
    drag acts on the air-relative velocity. ``first_order`` replaces all of it by a velocity lag.

    Args:
        params: simulator parameters.
        state: current state.
        vel_sp: (E, N, 3) velocity setpoint [m/s], world frame; held for the control period.
        rng: generator for the wind gusts.

    Returns:
        the state one control period later.
    """
    sp, refused = sanitize_setpoint(vel_sp, params)
    wind = _wind_step(state.wind, params, params.dt * params.substeps, rng)
    w = wind[:, None, :]  # (E, 1, 3)
    pos, vel, acc = state.pos.copy(), state.vel.copy(), state.acc.copy()
    dt = params.dt
    if params.model == "first_order":
        for _ in range(params.substeps):
            vel += (sp - vel) * params.alpha_fo
            pos += vel * dt
    else:
        ff = params.drag * (sp - w)  # (E, N, 3) drag feed-forward, constant over the period
        alpha = np.array([params.alpha_att, params.alpha_att, params.alpha_thr])
        for _ in range(params.substeps):
            a_des = params.gain * (sp - vel) + ff
            a_xy = clamp_norm(a_des[..., :2], params.acc_xy)
            a_z = np.clip(a_des[..., 2:], -params.acc_down, params.acc_up)
            a_des = np.concatenate([a_xy, a_z], axis=-1)
            acc += (a_des - acc) * alpha
            vel += (acc - params.drag * (vel - w)) * dt
            pos += vel * dt
    below = pos[..., 2] < 0.0  # the ground stops a descent
    if below.any():
        pos[..., 2] = np.maximum(pos[..., 2], 0.0)
        vel[..., 2] = np.where(below, np.maximum(vel[..., 2], 0.0), vel[..., 2])
    return replace(state, pos=pos, vel=vel, acc=acc, wind=wind, rejected=state.rejected + refused)
