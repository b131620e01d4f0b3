"""Everything a batch of flights needs about the world, bundled once."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from i2sl.control.readings import ReadingWindow
from i2sl.flocking.config import FlockingConfig
from i2sl.rollout.config import LeaderConfig
from i2sl.sensors.config import SensorConfig
from i2sl.sensors.wireless import RadioModel, radio_model, sense
from i2sl.sim.config import SimConfig, SwarmConfig
from i2sl.sim.dynamics import step
from i2sl.sim.state import SimParams, SwarmState, hovering, make_params


@dataclass(frozen=True, slots=True)
class World:
    """Configs of one experiment plus the numbers derived from them."""

    sim: SimConfig
    swarm: SwarmConfig
    flocking: FlockingConfig
    sensor: SensorConfig
    leader: LeaderConfig
    params: SimParams
    radio: RadioModel

    @classmethod
    def build(cls, *, sim: SimConfig, swarm: SwarmConfig, flocking: FlockingConfig,
              sensor: SensorConfig, leader: LeaderConfig) -> World:
        """Derive the simulator and radio parameters."""
        return cls(sim=sim, swarm=swarm, flocking=flocking, sensor=sensor, leader=leader,
                   params=make_params(sim, swarm, leader.speed_ms), radio=radio_model(sensor))

    def sense(self, pos: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(E, F, N, 4) readings of positions (E, N, 3)."""
        return sense(self.sensor, self.radio, pos, rng)


class ReadingBuffer:
    """The last H readings of every follower, edge-padded before H steps have passed."""

    def __init__(self, history: int) -> None:
        self.history = history
        self._buf: np.ndarray | None = None  # (H, E, F, N, 4)

    def push(self, readings: np.ndarray) -> ReadingWindow:
        """Append readings (E, F, N, 4) and return the window (E, F, H, N, 4)."""
        if self._buf is None:
            self._buf = np.repeat(readings[None], self.history, axis=0)
        else:
            self._buf[:-1] = self._buf[1:]
            self._buf[-1] = readings
        return ReadingWindow(readings=self._buf.transpose(1, 2, 0, 3, 4))


def take_off(world: World, pos_ground: np.ndarray, rng: np.random.Generator) -> tuple[SwarmState, np.ndarray]:
    """Climb every agent to the take-off altitude under a simple position loop.

    Args:
        world: the world.
        pos_ground: (E, N, 3) start positions [m] (z is replaced by 0 in "fly" mode).
        rng: generator for the wind.

    Returns:
        the hovering state at altitude and the per-world take-off duration (E,) [s].
    """
    sim = world.sim
    e = pos_ground.shape[0]
    if sim.takeoff == "instant":
        pos = pos_ground.copy()
        pos[..., 2] = sim.takeoff_altitude_m
        return hovering(pos, world.params), np.zeros(e)
    start = pos_ground.copy()
    start[..., 2] = 0.0
    params = replace(world.params, max_speed=np.full(start.shape[1], sim.takeoff_speed_ms))
    state = hovering(start, params)
    target = start.copy()
    target[..., 2] = sim.takeoff_altitude_m
    done_at = np.full(e, np.nan)
    dt = sim.control_dt
    steps = int(np.ceil(sim.takeoff_timeout_s / dt))
    for k in range(steps):
        err = target - state.pos
        settled = (np.abs(err[..., 2]) < 0.1).all(-1) & (np.abs(state.vel).max(axis=(1, 2)) < 0.1)
        done_at = np.where(np.isnan(done_at) & settled, k * dt, done_at)
        if not np.isnan(done_at).any():
            break
        sp = np.clip(1.0 * err, -sim.takeoff_speed_ms, sim.takeoff_speed_ms)
        state = step(params, state, sp, rng)
    return state, np.nan_to_num(done_at, nan=sim.takeoff_timeout_s)
