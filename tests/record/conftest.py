"""A small synthetic FlightLog shared by the record tests."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from i2sl.rollout.log import FlightLog
from i2sl.sim.metrics import step_metrics

T, E, N = 50, 2, 4
DT = 0.1
DEAD_TAIL = 10  # flight 1 ends this many steps before the horizon


def make_log(t_steps: int = T, flights: int = E, agents: int = N, dead_tail: int = DEAD_TAIL,
             seed: int = 0) -> FlightLog:
    """Leader flying along x, followers circling around it; flight 1 ends early.

    Metrics come from the real ``step_metrics`` so every name in STEP_METRICS is present with
    plausible values.
    """
    rng = np.random.default_rng(seed)
    f = agents - 1
    t = np.arange(t_steps) * DT
    pos = np.zeros((t_steps, flights, agents, 3))
    pos[:, :, 0, 0] = t[:, None]  # leader at 1 m/s along x
    pos[:, :, :, 2] = 1.5
    phase = np.linspace(0.0, 2 * np.pi, f, endpoint=False)
    radius = 1.0 + 0.4 * np.arange(f)  # unequal radii and speeds so that d_min != d_max
    speed = 0.3 + 0.15 * np.arange(f)
    for e in range(flights):
        ang = phase[None, :] + speed[None, :] * t[:, None] + e
        pos[:, e, 1:, 0] = pos[:, e, :1, 0] - 1.0 + radius * np.cos(ang)
        pos[:, e, 1:, 1] = radius * np.sin(ang)
    vel = np.gradient(pos, DT, axis=0)
    cmd = vel + rng.normal(0.0, 0.05, vel.shape)
    readings = np.zeros((t_steps, flights, f, agents, 4), np.float32)
    readings[..., 0] = rng.uniform(-90.0, -40.0, readings.shape[:-1])
    readings[..., 1] = rng.uniform(0.0, 2 * np.pi, readings.shape[:-1])
    readings[..., 2] = rng.uniform(-0.5, 0.5, readings.shape[:-1])
    readings[..., 3] = 1.0
    alive = np.ones((t_steps, flights), bool)
    if flights > 1 and dead_tail:
        alive[t_steps - dead_tail:, 1] = False
    per_step = [step_metrics(pos[k], vel[k], collision_m=0.5, separation_m=10.0)
                for k in range(t_steps)]
    metrics = {name: np.stack([m[name] for m in per_step]) for name in per_step[0]}
    return FlightLog(
        t=t, pos=pos, vel=vel, cmd=cmd, readings=readings, alive=alive, metrics=metrics,
        controller="synthetic", seeds=np.arange(flights) + 100,
        takeoff_s=np.full(flights, 2.0), end_reason=np.array(["time"] + ["collision"] * (flights - 1)),
    )


@pytest.fixture(scope="session")
def flight_log() -> FlightLog:
    """T=50, E=2, N=4; flight 1 not alive for its last 10 steps."""
    return make_log()


@pytest.fixture(scope="session")
def make_flight_log() -> Callable[..., FlightLog]:
    """``make_log`` itself, for tests that need other sizes (fixture, so no conftest import)."""
    return make_log
