"""UWB: two-way ranging plus phase-difference-of-arrival (PDoA) angles (``sensor.family=uwb``).

Range: d_hat = d + b0 + b1 d + N(0, sigma_r) (+ U(a, b) with probability p_out: a multipath excess path).
The reading carries it in the RSS channel as the RSS the profile's log-distance model gives at
d_hat, P_0 - 10 n log10(max(d_hat, floor)), which :func:`~i2sl.sensors.wireless.invert_range_m`
inverts exactly: the reading layout and every consumer stay as they are.

Range only (``sensor.uwb.angles=false``, DW1000 two-way ranging as on the Crazyflie's Loco deck):
both angle channels read 0, and a received exchange is valid in every direction.

Angles: each PDoA board has a horizontal and a vertical antenna pair at lambda/2. A pair whose
axis is perpendicular to the boresight measures the phase difference
phi = 2 pi (d/lambda) u . axis = pi u . axis (plus N(0, pi sigma) so that sigma is the angle
error at boresight), wrapped to (-pi, pi]:

    horizontal: phi_h = pi cos(el) sin(theta)      vertical: phi_v = pi sin(el)

theta = azimuth minus the board's boresight. Inverting, el_hat = asin(phi_v / pi) and
theta_hat = asin(phi_h / (pi cos el_hat)). A transmitter behind the board (|theta| > 90 deg)
gives the same phase as its mirror in front: outside the field of view the reading is either
``lost`` or reported ``wrapped`` (the mirrored angle). The receiver uses the board whose
boresight is nearest the transmitter (the strongest first path).
"""

from __future__ import annotations

import numpy as np

from i2sl.sensors.config import SensorConfig
from i2sl.sensors.radio import Radio, RadioStep
from i2sl.sensors.wireless import RadioModel, pack


def wrap_pi(a: np.ndarray) -> np.ndarray:
    """Angles [rad] wrapped to [-pi, pi)."""
    return np.mod(a + np.pi, 2 * np.pi) - np.pi


def uwb_readings(cfg: SensorConfig, radio: RadioModel, rel: list[np.ndarray], received: np.ndarray,
                 rng: np.random.Generator) -> np.ndarray:
    """Readings (..., 4) float32 of links with relative positions ``rel`` = [x, y, z], each (...) [m].

    Args:
        cfg: sensor config (``cfg.uwb`` holds the UWB numbers).
        radio: derived radio model (its LOS exponent and P_0 encode the range as RSS).
        rel: link vectors p_j - p_i, three arrays (...) [m].
        received: (...) bool, a ranging exchange completed this step (False for own entries).
        rng: generator of the range and phase noise.
    """
    u = cfg.uwb
    x, y, z = rel
    shape = x.shape
    dist = np.sqrt(x * x + y * y + z * z)
    d_hat = dist + rng.standard_normal(shape) * u.range_sigma_m
    if u.range_bias_m or u.range_bias_per_m:  # a fitted bias (i2sl radio-fit); the default profiles have none
        d_hat = d_hat + u.range_bias_m + u.range_bias_per_m * dist
    if u.range_outlier_rate > 0:
        hit = rng.random(shape) < u.range_outlier_rate
        d_hat = d_hat + np.where(hit, rng.uniform(u.range_outlier_min_m, u.range_outlier_max_m, shape), 0.0)
    rss = radio.p0_dbm - 10.0 * radio.n_los * np.log10(np.maximum(d_hat, radio.floor_m))
    if not u.angles:  # range only (two-way ranging without PDoA boards): no angle, no field of view
        zero = np.zeros(shape)
        return pack(cfg, rss, zero, zero, received & (rss >= cfg.sensitivity_dbm))
    az = np.arctan2(y, x)
    el = np.arcsin(np.clip(z / np.maximum(dist, 1e-9), -1.0, 1.0))
    bores = np.radians(np.asarray(u.boresights_deg, dtype=float))  # (B,)
    off = wrap_pi(az[..., None] - bores)  # (..., B) angle from each boresight
    pick = np.argmin(np.abs(off), axis=-1)  # (...) nearest board
    theta = np.take_along_axis(off, pick[..., None], axis=-1)[..., 0]
    bore = bores[pick]
    s = np.pi * np.radians(u.pdoa_sigma_deg)  # phase noise [rad]
    ph_h = wrap_pi(np.pi * np.cos(el) * np.sin(theta) + rng.standard_normal(shape) * s)
    ph_v = wrap_pi(np.pi * np.sin(el) + rng.standard_normal(shape) * s)
    el_hat = np.arcsin(np.clip(ph_v / np.pi, -1.0, 1.0))
    th_hat = np.arcsin(np.clip(ph_h / (np.pi * np.maximum(np.cos(el_hat), 1e-6)), -1.0, 1.0))
    az_hat = np.mod(bore + th_hat, 2 * np.pi)
    valid = received & (rss >= cfg.sensitivity_dbm)
    if u.outside_fov == "lost":
        valid &= np.abs(theta) <= np.radians(u.fov_deg)
    return pack(cfg, rss, az_hat, el_hat, valid)


class UwbRadio(Radio):
    """``sensor.family=uwb``: two-way ranging plus PDoA, per link or on a shared TDMA channel."""

    def readings(self, cfg: SensorConfig, radio: RadioModel, step: RadioStep, rng: np.random.Generator) -> np.ndarray:
        """Ranges (in the RSS channel) and PDoA angles of the received exchanges."""
        return uwb_readings(cfg, radio, step.rel, step.received, rng)

    def tdma(self, cfg: SensorConfig) -> bool:
        """``sensor.uwb.channel=tdma``: one shared channel, every pair in turn."""
        return cfg.uwb.channel == "tdma"

    def pair_rate_hz(self, cfg: SensorConfig, agents: int) -> float:
        """Exchanges per second of one pair (the TDMA schedule's share, or ``sensor.rate_hz``)."""
        return cfg.uwb.pair_rate_hz(agents) if self.tdma(cfg) else cfg.rate_hz

    def check_swarm(self, cfg: SensorConfig, followers: int) -> None:
        """Refuse a TDMA schedule that ranges a pair less often than ``sensor.uwb.max_age_s``."""
        cfg.uwb.check_swarm(followers)

    def carries_messages(self, cfg: SensorConfig) -> bool:
        """A two-way ranging exchange carries a payload (Li et al. send velocity, yaw rate and height on it)."""
        return True


UWB = UwbRadio()
