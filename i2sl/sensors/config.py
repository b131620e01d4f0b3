"""Structured config of the wireless sensor (RSS + angle of arrival). Stdlib only."""

from __future__ import annotations

from dataclasses import dataclass, field

from i2sl.errors import check

NOISE_MODELS = ("none", "folded", "gaussian")


@dataclass(kw_only=True)
class SensorConfig:
    """One receiver model for every follower.

    The RSS follows Gazebo classic's ``WirelessTransmitter::SignalStrength`` (FACTS.md)::

        P_rx = P_tx + G_tx + G_rx - noise + 20 log10(lambda) - 20 log10(4 pi)
               - 10 n log10(max(d, floor_m))

    with ``n = path_loss_exp`` in line of sight and ``nlos_path_loss_exp`` when the straight link
    crosses an obstacle box. The profiles under ``conf/sensor/`` set ``paper``, ``realistic`` and
    ``ideal`` values.
    """

    profile: str = "paper"  # profile name, informative (the numbers below are what count)
    frequency_mhz: float = 2442.0  # carrier frequency [MHz] (original world)
    tx_power_dbm: float = 15.0  # transmit power [dBm]
    tx_gain_dbi: float = 10.0  # transmitter antenna gain [dBi]
    rx_gain_dbi: float = 10.0  # receiver antenna gain [dBi]
    sensitivity_dbm: float = -105.0  # readings below this are lost (valid = 0) [dBm]
    path_loss_exp: float = 6.0  # path-loss exponent n in line of sight (Gazebo: 6)
    nlos_path_loss_exp: float = 12.0  # path-loss exponent when an obstacle blocks the link (Gazebo: 12)
    floor_m: float = 1.0  # distances below this read as this (Gazebo: max(d, 1)) [m]
    noise_model: str = "folded"  # "folded" (|N(0, s)|, always a loss: Gazebo), "gaussian" (zero mean), "none"
    noise_sigma_db: float = 6.0  # shadowing standard deviation [dB]
    aoa_sigma_deg: float = 0.0  # azimuth/elevation noise standard deviation [deg] (paper: exact ray sensor)
    aoa_outlier_rate: float = 0.0  # probability that a reading's angles are NLOS outliers
    aoa_outlier_min_deg: float = 70.0  # outlier error magnitude, lower bound [deg]
    aoa_outlier_max_deg: float = 80.0  # outlier error magnitude, upper bound [deg]
    obstacles: list[list[float]] = field(default_factory=list)  # boxes [xmin, ymin, zmin, xmax, ymax, zmax] [m]

    def __post_init__(self) -> None:
        check(self.frequency_mhz > 0, "sensor.frequency_mhz", self.frequency_mhz, "must be > 0")
        check(self.path_loss_exp > 0, "sensor.path_loss_exp", self.path_loss_exp, "must be > 0")
        check(self.nlos_path_loss_exp > 0, "sensor.nlos_path_loss_exp", self.nlos_path_loss_exp, "must be > 0")
        check(self.floor_m > 0, "sensor.floor_m", self.floor_m, "must be > 0")
        check(self.noise_model in NOISE_MODELS, "sensor.noise_model", self.noise_model, f"must be one of {NOISE_MODELS}")
        check(self.noise_sigma_db >= 0, "sensor.noise_sigma_db", self.noise_sigma_db, "must be >= 0")
        check(self.aoa_sigma_deg >= 0, "sensor.aoa_sigma_deg", self.aoa_sigma_deg, "must be >= 0")
        check(0 <= self.aoa_outlier_rate <= 1, "sensor.aoa_outlier_rate", self.aoa_outlier_rate, "must be in [0, 1]")
        check(0 <= self.aoa_outlier_min_deg <= self.aoa_outlier_max_deg, "sensor.aoa_outlier_min_deg",
              self.aoa_outlier_min_deg, "must be in [0, sensor.aoa_outlier_max_deg]")
        for k, box in enumerate(self.obstacles):
            ok = len(box) == 6 and all(box[a] < box[a + 3] for a in range(3))
            check(ok, f"sensor.obstacles[{k}]", box, "must be [xmin, ymin, zmin, xmax, ymax, zmax] with min < max")
