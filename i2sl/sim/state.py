"""Frozen swarm state and the derived physical parameters of the world."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from i2sl.sim.config import SimConfig, SwarmConfig
from i2sl.sim.downwash import DownwashConfig

GRAVITY = 9.81  # [m/s^2]


@dataclass(frozen=True, slots=True)
class SwarmState:
    """State of E parallel worlds of N agents (agent 0 is the leader).

    Attributes:
        pos: (E, N, 3) position [m], world frame, z up.
        vel: (E, N, 3) velocity [m/s].
        acc: (E, N, 3) lagged thrust acceleration minus gravity [m/s^2] (tilt sets x, y; thrust sets z).
        wind: (E, 3) wind velocity [m/s].
        rejected: (E,) count of non-finite setpoints refused (replaced by hover).
    """

    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    wind: np.ndarray
    rejected: np.ndarray


@dataclass(frozen=True, slots=True)
class SimParams:
    """Numbers the step function needs, derived once from the configs.

    Attributes:
        dt: physics period [s].
        substeps: physics steps per control step.
        model: "px4" or "first_order".
        gain: (3,) velocity-loop gains [1/s].
        drag: linear drag per mass [1/s].
        alpha_att: exact first-order lag factor per physics step for tilt.
        alpha_thr: same for thrust.
        alpha_fo: same for the first-order velocity model.
        acc_xy: horizontal acceleration limit [m/s^2] (min of MPC_ACC_HOR and g tan(tilt_max)).
        acc_up: upward acceleration limit [m/s^2].
        acc_down: downward acceleration limit [m/s^2].
        max_speed: (N,) speed limit per agent [m/s] (role: leader or follower).
        wind_on, wind_mean (3,), wind_sigma [m/s], wind_tau [s]: Ornstein–Uhlenbeck gusts.
        downwash: the downwash model (:mod:`i2sl.sim.downwash`), None when off.
        floor_guard_m, floor_guard_k: the followers' floor guard (``sim.floor_guard_m``; 0: off) [m], [m^2/s].
    """

    dt: float
    substeps: int
    model: str
    gain: np.ndarray
    drag: float
    alpha_att: float
    alpha_thr: float
    alpha_fo: float
    acc_xy: float
    acc_up: float
    acc_down: float
    max_speed: np.ndarray
    wind_on: bool
    wind_mean: np.ndarray
    wind_sigma: float
    wind_tau: float
    downwash: DownwashConfig | None = None
    floor_guard_m: float = 0.0
    floor_guard_k: float = 0.0


def make_params(sim: SimConfig, swarm: SwarmConfig, leader_speed_ms: float) -> SimParams:
    """Derive :class:`SimParams` from the configs.

    Args:
        sim: simulator config.
        swarm: swarm config (follower speed limit, agent count).
        leader_speed_ms: leader speed limit [m/s].
    """
    v = sim.vehicle
    dt = 1.0 / sim.physics_hz
    max_speed = np.full(swarm.agents, swarm.follower_max_speed_ms)
    max_speed[0] = leader_speed_ms
    return SimParams(
        dt=dt,
        substeps=sim.substeps,
        model=v.model,
        gain=np.array([v.vel_p_xy, v.vel_p_xy, v.vel_p_z]),
        drag=v.drag_n_per_ms / v.mass_kg,
        alpha_att=1.0 - np.exp(-dt / v.tau_attitude_s),
        alpha_thr=1.0 - np.exp(-dt / v.tau_thrust_s),
        alpha_fo=1.0 - np.exp(-dt / v.tau_first_order_s),
        acc_xy=min(v.acc_max_xy, GRAVITY * np.tan(np.radians(v.tilt_max_deg))),
        acc_up=v.acc_max_up,
        acc_down=v.acc_max_down,
        max_speed=max_speed,
        wind_on=sim.wind.enabled,
        wind_mean=np.asarray(sim.wind.mean_ms, dtype=float),
        wind_sigma=sim.wind.sigma_ms,
        wind_tau=sim.wind.tau_s,
        downwash=sim.downwash if sim.downwash.enabled else None,
        floor_guard_m=sim.floor_guard_m,
        floor_guard_k=sim.floor_guard_k,
    )


def hovering(pos: np.ndarray, params: SimParams) -> SwarmState:
    """A state hovering at ``pos`` with the wind at its mean.

    Args:
        pos: (E, N, 3) position [m].
        params: simulator parameters.
    """
    e = pos.shape[0]
    wind = np.broadcast_to(params.wind_mean if params.wind_on else np.zeros(3), (e, 3)).copy()
    return SwarmState(pos=pos.astype(float, copy=True), vel=np.zeros_like(pos, dtype=float),
                      acc=np.zeros_like(pos, dtype=float), wind=wind, rejected=np.zeros(e, dtype=np.int64))
