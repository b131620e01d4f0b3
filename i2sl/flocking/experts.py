"""One dispatch for every expert: ``flocking.expert`` picks the model (``flocking=`` group)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from i2sl.flocking.config import FlockingConfig
from i2sl.flocking.olfati_saber import olfati_saber_expert
from i2sl.flocking.relative import FlockingCommand, Surroundings, from_truth
from i2sl.flocking.reynolds import reynolds_expert
from i2sl.flocking.reynolds_safe import reynolds_safe_expert
from i2sl.flocking.vasarhelyi import vasarhelyi_expert

Expert = Callable[[FlockingConfig, Surroundings], FlockingCommand]
EXPERT_MODELS: dict[str, Expert] = {
    "reynolds": reynolds_expert,
    "reynolds_safe": reynolds_safe_expert,
    "olfati_saber": olfati_saber_expert,
    "vasarhelyi": vasarhelyi_expert,
}
NEEDS_VELOCITY = frozenset({"olfati_saber", "vasarhelyi"})  # experts that read relative velocities


def expert_of_surroundings(cfg: FlockingConfig, s: Surroundings) -> FlockingCommand:
    """The configured expert on given surroundings (true, or estimated from readings)."""
    return EXPERT_MODELS[cfg.expert](cfg, s)


def expert_command(cfg: FlockingConfig, pos: np.ndarray, vel: np.ndarray | None = None) -> FlockingCommand:
    """The configured expert pi* for all followers of all worlds from the true state.

    A pure function of its arguments: a caller that needs the same answer twice (the executed
    expert and the labeller) passes the returned command along.

    Args:
        cfg: the flocking config (``cfg.expert`` and its parameters).
        pos: (E, N, 3) true positions [m], agent 0 the leader.
        vel: (E, N, 3) true velocities [m/s]; required by the experts in :data:`NEEDS_VELOCITY`.
    """
    if vel is None and cfg.expert in NEEDS_VELOCITY:
        raise ValueError(f"flocking.expert={cfg.expert!r} needs velocities")
    return expert_of_surroundings(cfg, from_truth(cfg, pos, vel))
