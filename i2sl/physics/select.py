"""Pick the physics engine of ``sim.engine`` (the only place that imports a torch-based engine)."""

from __future__ import annotations

from i2sl.physics.interface import PhysicsFactory, reduced_physics
from i2sl.sim.config import SimConfig


def physics_factory(sim: SimConfig) -> PhysicsFactory:
    """The factory of ``sim.engine``: the reduced model, or RotorPy (imports torch and rotorpy)."""
    if sim.engine == "rotorpy":
        from i2sl.physics.rotorpy_backend import rotorpy_physics  # torch only when asked for

        return rotorpy_physics
    return reduced_physics
