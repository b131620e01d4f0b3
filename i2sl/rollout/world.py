"""Everything a batch of flights needs about the world, bundled once."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from i2sl.contracts.readings import RSS, ReadingWindow
from i2sl.errors import UserError
from i2sl.estimation.own_state import OwnStateNoise
from i2sl.estimation.relative_ekf import RelativeEkfParams, ekf_params
from i2sl.flocking.config import FlockingConfig
from i2sl.physics.interface import Physics, PhysicsFactory, reduced_physics
from i2sl.rollout.config import LeaderConfig
from i2sl.rollout.faults import FaultsConfig
from i2sl.rollout.perception import (
    PerceptionState,
    estimates,
    with_ekf_channels,
    with_state_channels,
)
from i2sl.rollout.receiver import StrongestReceiver
from i2sl.sensors.config import SensorConfig
from i2sl.sensors.radios import radio_model, stateful
from i2sl.sensors.step import sense_step
from i2sl.sensors.wireless import RadioModel, invert_range_m, sense, sense_links
from i2sl.sim.config import SimConfig, SwarmConfig
from i2sl.sim.neighbours import Neighbours, nearest
from i2sl.sim.state import SimParams, SwarmState, make_params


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
    physics: Physics  # the engine every flight steps through (sim.engine)
    faults: FaultsConfig = field(default_factory=FaultsConfig)  # a failed follower per flight (faults.kind)
    own_state: OwnStateNoise = field(default_factory=OwnStateNoise)  # the onboard estimator (sensor.messages)

    @classmethod
    def build(cls, *, sim: SimConfig, swarm: SwarmConfig, flocking: FlockingConfig,
              sensor: SensorConfig, leader: LeaderConfig, physics: PhysicsFactory | None = None,
              faults: FaultsConfig | None = None, own_state: OwnStateNoise | None = None) -> World:
        """Derive the simulator and radio parameters and the physics engine.

        ``physics`` builds the engine (the workflow picks it with :func:`i2sl.physics.select.physics_factory`);
        without it only ``sim.engine=reduced`` can be built here, the torch-free core.
        """
        if physics is None:
            if sim.engine != "reduced":
                raise UserError(f"sim.engine={sim.engine!r}: build this world through i2sl.workflow.build.world_from_config")
            physics = reduced_physics
        params = make_params(sim, swarm, leader.speed_ms)
        return cls(sim=sim, swarm=swarm, flocking=flocking, sensor=sensor, leader=leader,
                   params=params, radio=radio_model(sensor), physics=physics(sim, params),
                   faults=faults if faults is not None else FaultsConfig(),
                   own_state=own_state if own_state is not None else OwnStateNoise())

    @property
    def ekf_params(self) -> RelativeEkfParams:
        """The followers' relative filters (``sensor.relative_ekf``): they know their radio's range error,
        as ``controller=ekf`` does."""
        u = self.sensor.uwb
        return ekf_params(u.range_sigma_m, u.range_bias_m, u.range_bias_per_m)

    @property
    def neighbour_cap(self) -> int:
        """k of the neighbour cut-off (``flocking.max_neighbours``), 0 when every agent is used."""
        return self.flocking.neighbour_cap(self.swarm.followers)

    def neighbours(self, pos: np.ndarray) -> Neighbours | None:
        """The followers' k nearest followers (E, F, k) under the cut-off, None without it.

        The same call as the oracle's and the sensor's, so one search serves all of a step.
        """
        k = self.neighbour_cap
        return nearest(pos[:, 1:], k, self.flocking.r_max_m) if k else None

    @property
    def heard(self) -> int:
        """Followers each receiver hears under the cut-off: ``flocking.max_neighbours``, or with
        ``sensor.k_strongest`` the ``sensor.hear_nearest`` nearest (at least k), 0 without a cut-off."""
        k = self.neighbour_cap
        if not k or not self.sensor.k_strongest:
            return k
        return min(max(self.sensor.hear_nearest, self.sensor.k_strongest), self.swarm.followers - 1)

    def link_ids(self, pos: np.ndarray) -> np.ndarray | None:
        """(E, F, 1 + heard) agent id of each reading slot under the cut-off (-1: none), None without.

        Slot 0 is the leader, slots 1.. the nearest followers within ``flocking.r_max_m``, nearest
        first (the links :meth:`sense` reads; the search is shared through its cache).
        """
        k = self.heard
        if not k:
            return None
        nb = nearest(pos[:, 1:], k, self.flocking.r_max_m)
        e, f, _ = nb.index.shape
        return np.concatenate([np.zeros((e, f, 1), dtype=np.int64), np.where(nb.valid, nb.index + 1, -1)], axis=2)

    def receiver(self, history: int) -> ReadingBuffer | StrongestReceiver:
        """The reading history a sensor-only controller sees: every reading, or the k strongest."""
        if self.sensor.k_strongest:
            return StrongestReceiver(history, self.sensor.k_strongest, self.sensor.sensitivity_dbm)
        return ReadingBuffer(history)

    def sense(self, pos: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Readings of positions (E, N, 3): (E, F, N, 4), or (E, F, 1 + k, 4) under the cut-off (no messages).

        Under the neighbour cut-off a follower receives only the leader (slot 0) and its k nearest
        followers (slots 1..k, nearest first; k = :attr:`heard`, the oracle's k unless
        ``sensor.k_strongest`` asks for more): the cost is O(N k), not O(N^2). That layout is not
        the agent-indexed one of :class:`ReadingWindow`; a sensor-only controller flies such a world
        only through :meth:`receiver` with ``sensor.k_strongest`` (slot ids from :meth:`link_ids`).
        """
        ids = self.link_ids(pos)
        if ids is None:
            return sense(self.sensor, self.radio, pos, rng)
        return sense_links(self.sensor, self.radio, pos, np.maximum(ids, 0), ids < 0, rng)

    def sense_step(self, pos: np.ndarray, state: PerceptionState | None, rng: np.random.Generator,
                   vel: np.ndarray | None = None) -> tuple[np.ndarray, PerceptionState]:
        """Readings (E, F, N, C) of positions (E, N, 3) and the next perception state (None at a flight's start).

        Memoryless profiles give exactly :meth:`sense`; stateful ones (per-link shadowing, packet
        clocks, CSI hardware) need every follower's link to every agent. With ``sensor.messages``
        the readings gain the message and own-state channels (:mod:`i2sl.rollout.perception`),
        drawn after the radio's, from the true velocities ``vel`` (E, N, 3) [m/s]; with
        ``sensor.relative_ekf`` also each follower's relative-filter channels (``sensor.relative_filter``;
        no draw: a function of the readings so far).
        """
        radio_state = state.radio if state is not None else None
        if not stateful(self.sensor):
            readings, radio_state = self.sense(pos, rng), None
        else:
            if self.neighbour_cap:
                raise UserError(f"sensor={self.sensor.profile} keeps per-link state and reads every agent; "
                                f"set flocking.max_neighbours=0 (now {self.flocking.max_neighbours})")
            readings, radio_state = sense_step(self.sensor, self.radio, pos, radio_state, self.sim.control_dt, rng)
        if not self.sensor.messages:
            return readings, PerceptionState(radio=radio_state)
        if vel is None:
            raise ValueError("sensor.messages: sense_step needs the true velocities (vel)")
        own, est = estimates(self.own_state, state.own if state is not None else None, pos, vel,
                             self.sim.control_dt, rng)
        full = with_state_channels(readings, est)
        if not self.sensor.relative_ekf:
            return full, PerceptionState(radio=radio_state, own=own)
        full, ekf = with_ekf_channels(full, invert_range_m(self.radio, full[..., RSS]), self.ekf_params,
                                      state.ekf if state is not None else None, self.sim.control_dt,
                                      self.sensor.relative_filter)
        return full, PerceptionState(radio=radio_state, own=own, ekf=ekf)


class ReadingBuffer:
    """The last H readings of every follower, edge-padded before H steps have passed.

    A ring of 2H slots where every reading is written twice (slots s and s + H), so the last H
    readings are always the consecutive slots s + 1 .. s + H: a push copies one reading twice
    instead of shifting H - 1 of them, and the window is a view.
    """

    def __init__(self, history: int) -> None:
        self.history = history
        self._buf: np.ndarray | None = None  # (2H, E, F, N, C)
        self._count = 0

    def push(self, readings: np.ndarray, ids: np.ndarray | None = None) -> ReadingWindow:
        """Append readings (E, F, N, C) and return the window (E, F, H, N, C), oldest first.

        The window is a view, valid until the next push. ``ids`` is ignored: the slots are kept as
        they come (see :class:`~i2sl.rollout.receiver.StrongestReceiver` for the selecting one).
        """
        h = self.history
        if self._buf is None:
            self._buf = np.repeat(readings[None], 2 * h, axis=0)
            self._count = 0
        else:
            self._count += 1
        s = self._count % h
        self._buf[s] = readings
        self._buf[s + h] = readings
        return ReadingWindow(readings=self._buf[s + 1:s + h + 1].transpose(1, 2, 0, 3, 4))


def takeoff_altitudes(altitude_m: float, spread_m: float, agents: int) -> np.ndarray:
    """(N,) take-off altitudes [m]: the leader at ``altitude_m``, follower i of F at altitude_m +
    spread_m (i/(F-1) - 1/2) (``sim.takeoff_spread_m``; every agent at ``altitude_m`` when 0 or F < 2)."""
    out = np.full(agents, float(altitude_m))
    f = agents - 1
    if spread_m > 0 and f >= 2:
        out[1:] += spread_m * (np.arange(f) / (f - 1) - 0.5)
    return out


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
    altitude = takeoff_altitudes(sim.takeoff_altitude_m, sim.takeoff_spread_m, pos_ground.shape[1])  # (N,)
    if sim.takeoff == "instant":
        pos = pos_ground.copy()
        pos[..., 2] = altitude
        return world.physics.hover(pos), np.zeros(e)
    start = pos_ground.copy()
    start[..., 2] = 0.0
    physics = world.physics.with_max_speed(np.full(start.shape[1], sim.takeoff_speed_ms))
    state = physics.hover(start)
    target = start.copy()
    target[..., 2] = altitude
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
        state = physics.step(state, sp, rng)
    return state, np.nan_to_num(done_at, nan=sim.takeoff_timeout_s)
