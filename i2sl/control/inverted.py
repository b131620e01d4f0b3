"""The sensor-only baseline of paper §3.1: invert the radio, then fly the chosen expert.

Each follower turns its own readings into relative positions (range from the RSS by the known
log-distance model with the mean noise loss added back; direction from azimuth and elevation),
averages the last H estimates to damp the shadowing, and runs ``flocking.expert`` on them. An
expert that reads neighbour velocities (:func:`~i2sl.flocking.experts.needs_velocity`: a custom expert too) gets the
relative velocities v_j - v_i estimated as the least-squares slope of the same H estimates over
time. Lost readings drop the neighbour; a lost leader reading keeps the last leader term (F1).

It lives here, not in ``i2sl.flocking``, because it reads sensors: the experts stay free of the
radio model (an import-linter contract holds it).
"""

from __future__ import annotations

import numpy as np

from i2sl.contracts.controllers import ReadingsController
from i2sl.contracts.readings import AZ, EL, RSS, VALID, ReadingWindow
from i2sl.flocking.config import FlockingConfig
from i2sl.flocking.experts import expert_of_surroundings, needs_velocity
from i2sl.flocking.relative import Surroundings
from i2sl.geometry import clamp_norm
from i2sl.sensors.wireless import RadioModel, invert_range_m


class InvertedController(ReadingsController):
    """Invert each follower's readings into its surroundings and apply the configured expert."""

    name = "inverted"

    def __init__(self, cfg: FlockingConfig, radio: RadioModel, history: int = 5, dt_s: float = 0.1) -> None:
        """Args: cfg: the expert; radio: the known radio model; history: H; dt_s: reading period [s]."""
        self.cfg = cfg
        self.radio = radio
        self.history = history
        self.dt_s = dt_s
        self._last_mig: np.ndarray | None = None

    def reset(self, worlds: int) -> None:
        self._last_mig = None

    def _estimates(self, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Relative positions (..., H, 3) [m] and validity (..., H) of readings (..., H, 4)."""
        d = invert_range_m(self.radio, r[..., RSS].astype(float))
        az, el = r[..., AZ].astype(float), r[..., EL].astype(float)
        vec = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=-1) * d[..., None]
        return vec, r[..., VALID] > 0.5

    def _relative(self, r: np.ndarray, velocity: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Mean relative position (..., 3) [m], its slope (..., 3) [m/s] and validity (...,).

        Args:
            r: (..., H, 4) readings, oldest first.
            velocity: also fit the slope (zeros otherwise, and with fewer than 2 valid readings).
        """
        vec, ok = self._estimates(r)  # (..., H, 3), (..., H)
        cnt = ok.sum(axis=-1)  # (...,)
        mean = (vec * ok[..., None]).sum(axis=-2) / np.maximum(cnt, 1)[..., None]
        slope = np.zeros_like(mean)
        if velocity:
            t = np.arange(r.shape[-2]) * self.dt_s  # (H,) [s]
            t_mean = (ok * t).sum(axis=-1) / np.maximum(cnt, 1)  # (...,)
            dt = np.where(ok, t - t_mean[..., None], 0.0)  # (..., H)
            var = (dt * dt).sum(axis=-1)  # (...,)
            cov = np.einsum("...h,...hc->...c", dt, vec - mean[..., None, :])  # (..., 3)
            slope = np.where((var > 0)[..., None], cov / np.where(var > 0, var, 1.0)[..., None], 0.0)
        return mean, slope, cnt > 0

    def command(self, window: ReadingWindow) -> np.ndarray:
        """(E, F, 3) bounded command [m/s] from each follower's own readings."""
        mig, rey = self.heads(window)
        return clamp_norm(mig + rey, self.cfg.vmax_ms)

    def heads(self, window: ReadingWindow) -> tuple[np.ndarray, np.ndarray]:
        """The expert's migration (F1) and Reynolds (F2) terms (E, F, 3) each [m/s] on the inverted readings."""
        velocity = needs_velocity(self.cfg.expert)
        lead = np.moveaxis(window.leader(), 2, -2)  # (E, F, H, 4)
        nb = np.moveaxis(window.neighbours(), 2, -2)  # (E, F, F-1, H, 4)
        rel_l, vel_l, ok_l = self._relative(lead, velocity)  # (E, F, 3), (E, F, 3), (E, F)
        rel_n, vel_n, ok_n = self._relative(nb, velocity)  # (E, F, F-1, 3), ..., (E, F, F-1)
        out = expert_of_surroundings(self.cfg, Surroundings(rel=rel_n, mask=ok_n, rel_vel=vel_n,
                                                            to_leader=rel_l, leader_vel=vel_l))
        mig = out.migration
        if self._last_mig is not None:
            mig = np.where(ok_l[..., None], mig, self._last_mig)
        self._last_mig = mig
        return mig, out.reynolds
