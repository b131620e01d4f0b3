"""The oracle pi* behind the controller interface: the configured expert on the true state."""

from __future__ import annotations

import numpy as np

from i2sl.contracts.controllers import TruthController, TruthView
from i2sl.flocking.config import FlockingConfig
from i2sl.flocking.experts import expert_command
from i2sl.flocking.relative import FlockingCommand


class OracleController(TruthController):
    """pi*: the expert ``cfg.expert`` on true positions and velocities (paper eq. 1-5 by default)."""

    name = "oracle"

    def __init__(self, cfg: FlockingConfig) -> None:
        self.cfg = cfg

    def labels(self, truth: TruthView) -> FlockingCommand:
        """The expert's full answer (F1 / F2 labels and the command) for every follower."""
        return expert_command(self.cfg, truth.pos, truth.vel)

    def command(self, truth: TruthView) -> np.ndarray:
        """(E, F, 3) bounded flocking command [m/s]."""
        return self.labels(truth).command
