"""The reduced PX4-like multicopter: velocity setpoints in, positions out (pure, batched).

The model is integrated at ``physics_hz`` under setpoints held for a control period. Between
setpoints it is linear except for the acceleration envelope (tilt / thrust limits), so a control
period is advanced in one matrix product (the exact ``substeps``-fold power of the physics step,
:func:`period_map`) for every agent whose envelope is not reached in any of its substeps, and by
the substep loop (:func:`_substeps`) for the few agents that saturate. Both give the same 200 Hz
discrete model; they differ only by floating-point rounding (tests/sim checks it against a plain
loop).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from i2sl.sim.downwash import downwash_accel
from i2sl.sim.state import SimParams, SwarmState

# Relative margin under the acceleration envelope below which the period map is used: an agent
# this close to a limit takes the substep loop, so rounding never decides whether a clamp acts.
_ENVELOPE_MARGIN = 1e-9


def floor_guard(height: np.ndarray, params: SimParams) -> np.ndarray:
    """The least vertical setpoint the floor guard lets a follower fly at height h [m/s], (E, F).

    ``k (1/h - 1/h0)`` below h0 = ``floor_guard_m`` (zero at h0, growing as the floor nears: the
    floor repels like a separation neighbour directly below), at most the follower's speed limit;
    -inf (no bound) at and above h0 and with the guard off.
    """
    h0, k = params.floor_guard_m, params.floor_guard_k
    out = np.full(height.shape, -np.inf)
    if h0 > 0 and k > 0:
        up = np.minimum(k * (1.0 / np.maximum(height, 1e-6) - 1.0 / h0), params.max_speed[1:])
        out = np.where(height < h0, up, out)
    return out


def sanitize_setpoint(vel_sp: np.ndarray, params: SimParams, pos: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Refuse non-finite setpoints like an autopilot (hover instead), apply the followers' floor
    guard (``sim.floor_guard_m``: below it a follower climbs at least :func:`floor_guard`, whatever
    its controller asks) and the role speed limits.

    Args:
        vel_sp: (E, N, 3) requested velocity [m/s].
        params: simulator parameters.
        pos: (E, N, 3) positions [m] (the floor guard reads the followers' heights); None: no guard.

    Returns:
        the setpoint actually tracked (E, N, 3) [m/s] and the per-world count of refused agents (E,).
    """
    bad = ~np.isfinite(vel_sp).all(axis=-1)  # (E, N)
    sp = np.where(bad[..., None], 0.0, vel_sp) if bad.any() else np.array(vel_sp, dtype=float)
    if pos is not None and params.floor_guard_m > 0:
        sp[:, 1:, 2] = np.maximum(sp[:, 1:, 2], floor_guard(pos[:, 1:, 2], params))
    speed = np.sqrt(np.einsum("enc,enc->en", sp, sp))  # (E, N)
    scale = np.minimum(1.0, params.max_speed[None, :] / np.maximum(speed, 1e-12))  # clamp_norm
    sp *= scale[..., None]
    return sp, bad.sum(axis=1)


def _wind_step(wind: np.ndarray, params: SimParams, dt: float, rng: np.random.Generator) -> np.ndarray:
    """Exact Ornstein–Uhlenbeck update over ``dt`` (per world)."""
    if not params.wind_on:
        return wind
    a = np.exp(-dt / params.wind_tau)
    noise = rng.standard_normal(wind.shape) * params.wind_sigma * np.sqrt(1.0 - a * a)
    return params.wind_mean + a * (wind - params.wind_mean) + noise


def _physics_matrix(gain: float, alpha: float, drag: float, dt: float) -> np.ndarray:
    """(5, 5) one unclamped px4 physics step of one axis on z = [p, v, a, sp, w].

    The same update as :func:`_substeps`: a_des = g (sp - v) + drag (sp - w);
    a += alpha (a_des - a); v += dt (a - drag (v - w)); p += dt v.
    """
    a_des = np.array([0.0, -gain, 0.0, gain + drag, -drag])
    acc = np.array([0.0, 0.0, 1.0 - alpha, 0.0, 0.0]) + alpha * a_des
    vel = np.array([0.0, 1.0 - dt * drag, 0.0, 0.0, dt * drag]) + dt * acc
    pos = np.array([1.0, 0.0, 0.0, 0.0, 0.0]) + dt * vel
    return np.stack([pos, vel, acc, [0, 0, 0, 1.0, 0], [0, 0, 0, 0, 1.0]])


@dataclass(frozen=True)
class PeriodMap:
    """One control period of the unclamped model, per axis, as a linear map of z = [p, v, a, sp, w].

    Attributes:
        rows: (3, C, 5) per axis; ``rows[axis] @ z`` gives ``envelope`` rows that bound or give the
            velocity loop's demanded acceleration a_des, then p, v, a after the period.
        modal: True when the envelope rows are the modal coefficients (c0, c1, c2) of
            a_des_k = c0 + c1 l1^k + c2 l2^k (0 <= |l| < 1 real), so that
            max_k |a_des_k| <= |c0| + |c1| + |c2|; False when they are a_des at every substep (the
            velocity loop's modes are complex or unstable, where that bound is not derived).
        envelope: number of envelope rows (0 for ``first_order``, which has no envelope).
        substep_rows: (3, K, 5) a_des at every substep k, the exact check of the agents flagged.
    """

    rows: np.ndarray
    modal: bool
    envelope: int
    substep_rows: np.ndarray


def _modal_coefficients(rows: np.ndarray, block: np.ndarray) -> np.ndarray | None:
    """(3, 5) c0, c1, c2 with rows[k] = c0 + c1 l1^k + c2 l2^k, or None if that does not hold.

    Args:
        rows: (K, 5) a_des at substep k as a row map of the period's start.
        block: (2, 2) the (v, a) block of the physics step, whose eigenvalues l1, l2 are the modes.
    """
    lam = np.linalg.eigvals(block)
    if np.abs(np.imag(lam)).max() > 0:
        return None
    lam = np.real(lam)
    if np.abs(lam).max() >= 1.0 or abs(lam[0] - lam[1]) < 1e-9:
        return None
    k = np.arange(rows.shape[0])[:, None]
    basis = np.hstack([np.ones(k.shape), lam[0] ** k, lam[1] ** k])  # (K, 3)
    coef = np.linalg.lstsq(basis, rows, rcond=None)[0]
    fits = np.abs(basis @ coef - rows).max() <= 1e-10 * max(1.0, np.abs(rows).max())
    return coef if fits else None


def _first_order_matrix(alpha: float, dt: float) -> np.ndarray:
    """(5, 5) one physics step of the first-order model: v += (sp - v) alpha; p += dt v (a untouched)."""
    m = np.eye(5)
    m[1] = [0.0, 1.0 - alpha, 0.0, alpha, 0.0]
    m[0] = np.array([1.0, 0.0, 0.0, 0.0, 0.0]) + dt * m[1]
    return m


@lru_cache(maxsize=32)
def period_map(model: str, substeps: int, dt: float, gain: tuple[float, float, float], drag: float,
               alpha_att: float, alpha_thr: float, alpha_fo: float) -> PeriodMap:
    """The ``substeps``-fold power of the unclamped physics step, per axis (cached per parameters)."""
    finals, per_step, modal_rows = [], [], []
    for axis in range(3):
        if model == "first_order":
            m, h = _first_order_matrix(alpha_fo, dt), np.zeros(5)
        else:
            m = _physics_matrix(gain[axis], alpha_thr if axis == 2 else alpha_att, drag, dt)
            h = np.array([0.0, -gain[axis], 0.0, gain[axis] + drag, -drag])  # a_des as a row map
        power = np.eye(5)
        a_des = np.empty((substeps, 5))
        for k in range(substeps):
            a_des[k] = h @ power  # a_des at substep k, as a function of the period's start
            power = m @ power
        finals.append(power[:3])
        per_step.append(a_des)
        modal_rows.append(_modal_coefficients(a_des, m[1:3, 1:3]) if model != "first_order" else None)
    substep_rows = np.stack(per_step)  # (3, K, 5)
    if model == "first_order":
        env, modal = np.zeros((3, 0, 5)), True
    elif all(c is not None for c in modal_rows):
        env, modal = np.stack(modal_rows), True
    else:
        env, modal = substep_rows, False
    rows = np.ascontiguousarray(np.concatenate([env, np.stack(finals)], axis=1))  # (3, C, 5)
    for a in (rows, substep_rows):
        a.setflags(write=False)
    return PeriodMap(rows=rows, modal=modal, envelope=env.shape[1], substep_rows=substep_rows)


def _substeps(params: SimParams, pos: np.ndarray, vel: np.ndarray, acc: np.ndarray, sp: np.ndarray,
              w: np.ndarray, ext: np.ndarray | None = None) -> None:
    """The physics loop, in place on (M, 3) arrays (agents that reach the envelope).

    Args:
        params: simulator parameters (px4 model).
        pos, vel, acc: (M, 3) state, updated in place [m], [m/s], [m/s^2].
        sp: (M, 3) setpoint [m/s].
        w: (M, 3) wind [m/s].
        ext: (M, 3) external acceleration held over the period [m/s^2] (downwash), or None; the
            velocity loop does not know it.
    """
    dt, drag = params.dt, params.drag
    ff = drag * (sp - w)  # drag feed-forward, constant over the period
    alpha = np.array([params.alpha_att, params.alpha_att, params.alpha_thr])
    a_des = np.empty_like(pos)
    tmp = np.empty_like(pos)
    norm = np.empty(pos.shape[0])
    for _ in range(params.substeps):
        np.subtract(sp, vel, out=a_des)
        a_des *= params.gain
        a_des += ff
        xy = a_des[:, :2]  # clamp_norm of the horizontal demand (tilt limit)
        np.sqrt(np.einsum("mc,mc->m", xy, xy), out=norm)
        np.maximum(norm, 1e-12, out=norm)
        np.divide(params.acc_xy, norm, out=norm)
        np.minimum(norm, 1.0, out=norm)
        xy *= norm[:, None]
        np.clip(a_des[:, 2], -params.acc_down, params.acc_up, out=a_des[:, 2])
        a_des -= acc  # acc += (a_des - acc) alpha
        a_des *= alpha
        acc += a_des
        np.subtract(vel, w, out=tmp)  # vel += (acc - drag (vel - w)) dt
        tmp *= drag
        np.subtract(acc, tmp, out=tmp)
        if ext is not None:
            tmp += ext
        tmp *= dt
        vel += tmp
        np.multiply(vel, dt, out=tmp)
        pos += tmp


def _may_saturate(env: np.ndarray, modal: bool, params: SimParams) -> np.ndarray:
    """(R,) bool: agents whose demanded acceleration may reach the envelope during the period.

    Args:
        env: (3, C, R) envelope rows per axis: modal coefficients (c0, c1, c2) or a_des per substep.
        modal: which of the two ``env`` holds (see :class:`PeriodMap`).
        params: simulator parameters (limits).

    Modal rows give a bound (never misses a saturating agent, flags some that are not);
    per-substep rows are exact. Non-finite states are flagged (the loop handles them).
    """
    lim = 1.0 - _ENVELOPE_MARGIN
    if modal:
        sq = np.square(env[:2, :3])  # (2, 3, R)
        reach_xy = np.sqrt(sq[0] + sq[1]).sum(axis=0)  # sum_j |c_j| of the horizontal demand
        spread_z = np.abs(env[2, 1])
        spread_z += np.abs(env[2, 2])
        top_z, bottom_z = env[2, 0] + spread_z, env[2, 0] - spread_z
    else:
        reach_xy = np.sqrt((np.square(env[0]) + np.square(env[1])).max(axis=0))
        top_z, bottom_z = env[2].max(axis=0), env[2].min(axis=0)
    ok = reach_xy <= params.acc_xy * lim
    ok &= top_z <= params.acc_up * lim
    ok &= bottom_z >= -params.acc_down * lim
    return ~ok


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
        the state one control period later (new arrays; ``state`` is not modified).
    """
    sp, refused = sanitize_setpoint(vel_sp, params, state.pos)
    wind = _wind_step(state.wind, params, params.dt * params.substeps, rng)
    e, n, _ = state.pos.shape
    ext = None
    if params.downwash is not None:  # held over the period, from where the agents start it
        ext = downwash_accel(state.pos, params.downwash).reshape(e * n, 3)
    r = e * n
    pmap = period_map(params.model, params.substeps, params.dt, tuple(float(g) for g in params.gain), float(params.drag),
                      float(params.alpha_att), float(params.alpha_thr), float(params.alpha_fo))
    z = np.empty((3, 5, r))  # per axis: [p, v, a, sp, w] of every agent at the start of the period
    z[:, 0] = state.pos.reshape(r, 3).T
    z[:, 1] = state.vel.reshape(r, 3).T
    z[:, 2] = state.acc.reshape(r, 3).T
    z[:, 3] = sp.reshape(r, 3).T
    z[:, 4] = np.repeat(wind, n, axis=0).T
    y = np.matmul(pmap.rows, z)  # (3, C, R)
    c = pmap.envelope
    pos = np.ascontiguousarray(y[:, c].T).reshape(e, n, 3)
    vel = np.ascontiguousarray(y[:, c + 1].T).reshape(e, n, 3)
    acc = np.ascontiguousarray(y[:, c + 2].T).reshape(e, n, 3)
    if c:
        sat = np.flatnonzero(_may_saturate(y[:, :c], pmap.modal, params))  # (M,) flagged agents
        if sat.size and pmap.modal:  # exact per-substep check of the few the bound flags
            sat = sat[_may_saturate(np.matmul(pmap.substep_rows, z[:, :, sat]), False, params)]
        if ext is not None:  # agents under another take the substep loop, which applies the push
            sat = np.union1d(sat, np.flatnonzero(ext[:, 2] != 0.0))
        if sat.size:
            p = state.pos.reshape(r, 3)[sat]
            v = state.vel.reshape(r, 3)[sat]
            a = state.acc.reshape(r, 3)[sat]
            _substeps(params, p, v, a, sp.reshape(r, 3)[sat], z[:, 4, sat].T, None if ext is None else ext[sat])
            pos.reshape(r, 3)[sat] = p
            vel.reshape(r, 3)[sat] = v
            acc.reshape(r, 3)[sat] = a
    below = pos[..., 2] < 0.0  # the ground stops a descent
    if below.any():
        pos[..., 2] = np.maximum(pos[..., 2], 0.0)
        vel[..., 2] = np.where(below, np.maximum(vel[..., 2], 0.0), vel[..., 2])
    return replace(state, pos=pos, vel=vel, acc=acc, wind=wind, rejected=state.rejected + refused)
