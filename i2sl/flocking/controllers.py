"""The oracle and the sensor-inverted baseline behind the controller interface."""

from __future__ import annotations

import numpy as np

from i2sl.control.interface import ReadingsController, TruthController, TruthView
from i2sl.control.readings import AZ, EL, RSS, VALID, ReadingWindow
from i2sl.flocking.config import FlockingConfig
from i2sl.flocking.reynolds import flocking_command, migration_term, reynolds_terms
from i2sl.geometry import clamp_norm
from i2sl.sensors.wireless import RadioModel, invert_range_m


class OracleController(TruthController):
    """pi*: the Reynolds model on true positions (paper eq. 1-5)."""

    name = "oracle"

    def __init__(self, cfg: FlockingConfig) -> None:
        self.cfg = cfg

    def command(self, truth: TruthView) -> np.ndarray:
        """(E, F, 3) bounded flocking command [m/s]."""
        return flocking_command(self.cfg, truth.pos).command


class InvertedReynoldsController(ReadingsController):
    """The sensor-only baseline of paper §3.1: invert the radio model, then apply eq. 1-5.

    Each follower turns its own newest readings into relative positions (range from the RSS by
    the known log-distance model with the mean noise loss added back; direction from azimuth and
    elevation), averages the last H estimates to damp the shadowing, and runs the oracle on them.
    Lost readings drop the neighbour; a lost leader reading keeps the last migration direction.
    """

    name = "inverted"

    def __init__(self, cfg: FlockingConfig, radio: RadioModel, history: int = 5) -> None:
        self.cfg = cfg
        self.radio = radio
        self.history = history
        self._last_mig: np.ndarray | None = None

    def reset(self, worlds: int) -> None:
        self._last_mig = None

    def _relative(self, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Relative positions (..., 3) [m] and validity (...,) from readings (..., H, 4), H averaged."""
        d = invert_range_m(self.radio, r[..., RSS].astype(float))
        az, el = r[..., AZ].astype(float), r[..., EL].astype(float)
        vec = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=-1) * d[..., None]
        ok = r[..., VALID] > 0.5
        cnt = ok.sum(axis=-1)
        mean = (vec * ok[..., None]).sum(axis=-2) / np.maximum(cnt, 1)[..., None]
        return mean, cnt > 0

    def command(self, window: ReadingWindow) -> np.ndarray:
        """(E, F, 3) bounded command [m/s] from each follower's own readings."""
        lead = np.moveaxis(window.leader(), 2, -2)  # (E, F, H, 4)
        nb = np.moveaxis(window.neighbours(), 2, -2)  # (E, F, F-1, H, 4)
        rel_l, ok_l = self._relative(lead)
        rel_n, ok_n = self._relative(nb)
        rey = reynolds_terms(self.cfg, rel_n, ok_n)
        mig = migration_term(self.cfg, rel_l)
        if self._last_mig is not None:
            mig = np.where(ok_l[..., None], mig, self._last_mig)
        self._last_mig = mig
        return clamp_norm(mig + rey, self.cfg.vmax_ms)
