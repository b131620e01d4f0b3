"""The physics interface the flight loop flies through, and the reduced model behind it (numpy only)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np

from i2sl.sim.config import SimConfig
from i2sl.sim.dynamics import step
from i2sl.sim.state import SimParams, SwarmState, hovering


class Physics(Protocol):
    """One physics engine: a hovering start and a pure control-period step.

    Implementations are immutable: ``step`` returns a new state and leaves its argument alone.
    """

    name: str

    def hover(self, pos: np.ndarray) -> SwarmState:
        """A state hovering at ``pos`` (E, N, 3) [m]."""
        ...

    def step(self, state: SwarmState, vel_sp: np.ndarray, rng: np.random.Generator) -> SwarmState:
        """Advance one control period under world-frame velocity setpoints (E, N, 3) [m/s], held.

        Non-finite setpoints are refused (hover) and counted in ``state.rejected``, a follower under
        ``sim.floor_guard_m`` climbs at least the floor guard, and each agent's speed is limited to
        its role's ``max_speed``, as in :func:`i2sl.sim.dynamics.sanitize_setpoint`.
        """
        ...

    def with_max_speed(self, max_speed: np.ndarray) -> Physics:
        """The same engine with other per-agent speed limits (N,) [m/s] (take-off climbs)."""
        ...


# What builds the engine of a world from its configs (chosen in the workflow layer, see select.py).
PhysicsFactory = Callable[[SimConfig, SimParams], Physics]


@dataclass(frozen=True)
class ReducedPhysics:
    """The reduced PX4-like model of :mod:`i2sl.sim.dynamics` (``sim.engine=reduced``)."""

    params: SimParams
    name: str = "reduced"

    def hover(self, pos: np.ndarray) -> SwarmState:
        return hovering(pos, self.params)

    def step(self, state: SwarmState, vel_sp: np.ndarray, rng: np.random.Generator) -> SwarmState:
        return step(self.params, state, vel_sp, rng)

    def with_max_speed(self, max_speed: np.ndarray) -> ReducedPhysics:
        return replace(self, params=replace(self.params, max_speed=np.asarray(max_speed, dtype=float)))


def reduced_physics(sim: SimConfig, params: SimParams) -> ReducedPhysics:
    """The :data:`PhysicsFactory` of the reduced model."""
    return ReducedPhysics(params)
