"""Structured config of the wireless sensor (RSS + angle of arrival). Stdlib only."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from i2sl.errors import check
from i2sl.sensors.spec_config import SpecConfig

NOISE_MODELS = ("none", "folded", "gaussian", "correlated")
FADING = ("none", "rician")
OUTSIDE_FOV = ("lost", "wrapped")
ARRAY_AXES = ("x", "y", "z", "h<deg>")


def array_axis(name: str) -> tuple[float, float, float] | None:
    """Unit axis of a linear array: "z" vertical, "x" / "y" / "h<deg>" horizontal at azimuth deg; None if bad."""
    if name == "z":
        return (0.0, 0.0, 1.0)
    deg = {"x": 0.0, "y": 90.0}.get(name)
    if deg is None and name.startswith("h"):
        try:
            deg = float(name[1:])
        except ValueError:
            return None
    if deg is None or not np.isfinite(deg):
        return None
    return (float(np.cos(np.radians(deg))), float(np.sin(np.radians(deg))), 0.0)


def parse_subcarriers(text: str) -> list[int]:
    """Subcarrier indices from ``"a:s:b, c, ..."`` (MATLAB-style ranges, inclusive), e.g. ``"-58:4:58"``.

    Raises:
        ConfigError: when an item is neither an integer nor ``start:step:stop`` with step != 0.
    """
    out: list[int] = []
    try:
        for item in text.split(","):
            parts = [int(p) for p in item.strip().split(":")]
            if len(parts) == 1:
                out.append(parts[0])
            elif len(parts) == 3 and parts[1] != 0:
                a, s, b = parts
                out.extend(range(a, b + (1 if s > 0 else -1), s))
            else:
                raise ValueError(item)
    except ValueError:
        check(False, "sensor.csi.subcarriers", text, "must be integers or start:step:stop ranges, comma separated")
    return out


UWB_CHANNELS = ("per_link", "tdma")


@dataclass(kw_only=True)
class UwbConfig:
    """UWB two-way ranging plus phase-difference-of-arrival angles (``sensor.family=uwb``).

    The receiver carries one PDoA board per boresight: a horizontal antenna pair (azimuth) and a
    vertical pair (elevation), each at half a wavelength. Yaw is held fixed in this simulator, so
    body +x is world +x and a boresight is a world azimuth.
    """

    range_sigma_m: float = 0.25  # two-way-ranging noise standard deviation [m]
    range_bias_m: float = 0.0  # range bias at 0 m [m] (bias = range_bias_m + range_bias_per_m d; i2sl radio-fit)
    range_bias_per_m: float = 0.0  # range bias growth with the true range [m/m]
    range_outlier_rate: float = 0.01  # probability that a range is a multipath outlier
    range_outlier_min_m: float = 0.5  # outlier excess range, lower bound [m] (always positive: a longer path)
    range_outlier_max_m: float = 3.0  # outlier excess range, upper bound [m]
    angles: bool = True  # PDoA boards measure azimuth and elevation; false: range only (DW1000 two-way ranging,
    # the Crazyflie's Loco deck), both angle channels 0 and no field of view
    pdoa_sigma_deg: float = 6.1  # angle noise at boresight [deg]; the phase noise is pi cos(0) times it
    fov_deg: float = 60.0  # half-width of each board's field of view [deg]
    outside_fov: str = "lost"  # "lost" (reading invalid) or "wrapped" (mirrored into the front, as the phase gives)
    boresights_deg: list[float] = field(default_factory=lambda: [0.0])  # world azimuths of the boards [deg]
    # Channel access. "per_link": every link ranges at sensor.rate_hz on its own clock (one packet per
    # control step at 0). "tdma": one shared channel, twr_rate_hz two-way-ranging exchanges per second
    # taken in turn by every pair of agents (the leader included), round-robin: each pair is ranged at
    # twr_rate_hz / (N (N - 1) / 2), both ends read the exchange, and a step without it reads as lost.
    channel: str = "per_link"
    twr_rate_hz: float = 250.0  # exchanges per second of the shared channel (Bitcraze TWR-TDMA: 4 ms slots)
    max_age_s: float = 1.0  # tdma: a pair must be ranged at least this often (Li et al.'s firmware stops at ~1 s without a range)

    def pair_rate_hz(self, agents: int) -> float:
        """Exchanges per second of one pair under ``channel=tdma`` among ``agents`` agents."""
        return self.twr_rate_hz / (agents * (agents - 1) / 2)

    def check_swarm(self, followers: int) -> None:
        """Refuse a TDMA schedule that ranges a pair of this swarm less often than every ``max_age_s``."""
        if self.channel != "tdma":
            return
        n = followers + 1
        rate = self.pair_rate_hz(n)
        check(1.0 / rate <= self.max_age_s, "sensor.uwb.twr_rate_hz", self.twr_rate_hz,
              f"cannot serve {followers} followers: {n * (n - 1) // 2} pairs share it, so each is ranged every "
              f"{1.0 / rate:.2f} s, beyond sensor.uwb.max_age_s={self.max_age_s:g} s (raise the rate or shrink the swarm)")

    def __post_init__(self) -> None:
        check(self.channel in UWB_CHANNELS, "sensor.uwb.channel", self.channel, f"must be one of {UWB_CHANNELS}")
        check(self.twr_rate_hz > 0, "sensor.uwb.twr_rate_hz", self.twr_rate_hz, "must be > 0")
        check(self.max_age_s > 0, "sensor.uwb.max_age_s", self.max_age_s, "must be > 0")
        check(self.range_sigma_m >= 0, "sensor.uwb.range_sigma_m", self.range_sigma_m, "must be >= 0")
        check(0 <= self.range_outlier_rate <= 1, "sensor.uwb.range_outlier_rate", self.range_outlier_rate,
              "must be in [0, 1]")
        check(0 <= self.range_outlier_min_m <= self.range_outlier_max_m, "sensor.uwb.range_outlier_min_m",
              self.range_outlier_min_m, "must be in [0, sensor.uwb.range_outlier_max_m]")
        check(self.pdoa_sigma_deg >= 0, "sensor.uwb.pdoa_sigma_deg", self.pdoa_sigma_deg, "must be >= 0")
        check(0 < self.fov_deg <= 90, "sensor.uwb.fov_deg", self.fov_deg, "must be in (0, 90]")
        check(self.outside_fov in OUTSIDE_FOV, "sensor.uwb.outside_fov", self.outside_fov,
              f"must be one of {OUTSIDE_FOV}")
        check(len(self.boresights_deg) >= 1, "sensor.uwb.boresights_deg", self.boresights_deg, "must hold >= 1 board")


@dataclass(kw_only=True)
class CsiConfig:
    """Simulated Intel-5300 CSI, SpotFi smoothing and MUSIC (``sensor.family=csi``).

    Each array is one 3-antenna card, a uniform linear array along an axis (``arrays``: "z"
    vertical, "x", "y" or "h<deg>" horizontal at that azimuth). One horizontal array measures a
    cone angle: azimuth with a front/back ambiguity. Two at 90 deg still cannot tell +x from -x
    (a lambda/2 array is ambiguous at endfire, where the other is at broadside); three at 60 deg
    resolve every direction. A vertical array gives the elevation.
    """

    antennas: int = 3  # antennas per linear array (Intel 5300: 3)
    spacing_wavelengths: float = 0.5  # antenna spacing [carrier wavelengths]
    arrays: list[str] = field(default_factory=lambda: ["h0", "h60", "h120", "z"])  # array axes, one card each
    subcarriers: str = "-58:4:58"  # reported subcarrier indices (Intel 5300, 40 MHz: 30 groups)
    subcarrier_spacing_khz: float = 312.5  # OFDM subcarrier spacing [kHz] (802.11n)
    smooth_antennas: int = 2  # antennas per smoothing sub-array (SpotFi: 2)
    smooth_subcarriers: int = 15  # subcarriers per smoothing sub-array (SpotFi: 15)
    packets: int = 3  # packets per fix (their smoothed matrices are stacked)
    scatterers: int = 3  # static point scatterers per world, besides the ground reflection
    scatter_region_m: float = 60.0  # scatterers uniform in a square of this side around the origin, on the ground [m]
    scatter_rel_db: float = -10.0  # scattered path power relative to the LOS path at the same length [dB]
    ground_reflection: float = 0.6  # ground reflection coefficient magnitude (sign -1) (0: no ground path)
    phase_error_deg: float = 29.7  # per-RF-chain residual phase offset, standard deviation [deg] (median |.| 20)
    noise_floor_dbm: float = -91.0  # receiver noise power over the band [dBm]
    max_snr_db: float = 30.0  # SNR cap (8-bit CSI quantisation) [dB]
    aoa_step_deg: float = 1.0  # MUSIC angle grid step [deg]
    tof_step_ns: float = 10.0  # MUSIC time-of-flight grid step [ns]
    tof_max_ns: float = 400.0  # MUSIC time-of-flight grid end [ns] (a direct path of 120 m)
    paths: int = 1  # signal-subspace dimension of MUSIC (paths assumed)

    def __post_init__(self) -> None:
        check(self.antennas >= 2, "sensor.csi.antennas", self.antennas, "must be >= 2")
        check(self.spacing_wavelengths > 0, "sensor.csi.spacing_wavelengths", self.spacing_wavelengths, "must be > 0")
        axes = [array_axis(str(a)) for a in self.arrays]
        check(len(axes) >= 1 and None not in axes, "sensor.csi.arrays", self.arrays,
              f"must be a non-empty list of {ARRAY_AXES}")
        check(any(a[2] == 0 for a in axes) and len(set(axes)) == len(axes), "sensor.csi.arrays", self.arrays,
              "must hold a horizontal array for the azimuth, each axis once")
        sc = parse_subcarriers(self.subcarriers)
        check(len(sc) >= 2 and len(set(np.diff(sc))) == 1, "sensor.csi.subcarriers", self.subcarriers,
              "must list >= 2 uniformly spaced subcarriers (SpotFi smoothing shifts along them)")
        check(self.subcarrier_spacing_khz > 0, "sensor.csi.subcarrier_spacing_khz", self.subcarrier_spacing_khz,
              "must be > 0")
        check(2 <= self.smooth_antennas <= self.antennas, "sensor.csi.smooth_antennas", self.smooth_antennas,
              f"must be in [2, sensor.csi.antennas={self.antennas}]")
        check(1 <= self.smooth_subcarriers <= len(sc), "sensor.csi.smooth_subcarriers", self.smooth_subcarriers,
              f"must be in [1, {len(sc)} subcarriers]")
        check(self.packets >= 1, "sensor.csi.packets", self.packets, "must be >= 1")
        check(self.scatterers >= 0, "sensor.csi.scatterers", self.scatterers, "must be >= 0")
        check(self.scatter_region_m > 0, "sensor.csi.scatter_region_m", self.scatter_region_m, "must be > 0")
        check(0 <= self.ground_reflection <= 1, "sensor.csi.ground_reflection", self.ground_reflection,
              "must be in [0, 1]")
        check(self.phase_error_deg >= 0, "sensor.csi.phase_error_deg", self.phase_error_deg, "must be >= 0")
        check(self.aoa_step_deg > 0, "sensor.csi.aoa_step_deg", self.aoa_step_deg, "must be > 0")
        check(self.tof_step_ns > 0, "sensor.csi.tof_step_ns", self.tof_step_ns, "must be > 0")
        check(self.tof_max_ns > self.tof_step_ns, "sensor.csi.tof_max_ns", self.tof_max_ns,
              f"must be > sensor.csi.tof_step_ns={self.tof_step_ns}")
        m = self.smooth_antennas * self.smooth_subcarriers
        check(1 <= self.paths < m, "sensor.csi.paths", self.paths, f"must be in [1, {m - 1}] (sub-array size - 1)")

    @property
    def subcarrier_list(self) -> list[int]:
        """The parsed subcarrier indices."""
        return parse_subcarriers(self.subcarriers)


@dataclass(kw_only=True)
class SensorConfig:
    """One receiver model for every follower.

    The RSS follows Gazebo classic's ``WirelessTransmitter::SignalStrength`` (gazebo/sensors/WirelessTransmitter.cc)::

        P_rx = P_tx + G_tx + G_rx - noise + 20 log10(lambda) - 20 log10(4 pi)
               - 10 n log10(max(d, floor_m))

    with ``n = path_loss_exp`` in line of sight and ``nlos_path_loss_exp`` when the straight link
    crosses an obstacle box. The profiles under ``conf/sensor/`` set ``paper``, ``ideal``,
    ``realistic_v1`` (memoryless), and ``realistic`` (air-to-air Wi-Fi), ``uwb`` and ``csi``
    (stateful: see :mod:`i2sl.sensors.step`).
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
    noise_model: str = "folded"  # "folded" (|N(0, s)|, always a loss: Gazebo), "gaussian" (zero mean, i.i.d.),
    # "correlated" (zero mean, Gudmundson AR(1) over each link's relative displacement), "none"
    noise_sigma_db: float = 6.0  # shadowing standard deviation [dB]
    aoa_sigma_deg: float = 0.0  # azimuth/elevation noise standard deviation [deg] (paper: exact ray sensor)
    aoa_outlier_rate: float = 0.0  # probability that a reading's angles are NLOS outliers
    aoa_outlier_min_deg: float = 70.0  # outlier error magnitude, lower bound [deg]
    aoa_outlier_max_deg: float = 80.0  # outlier error magnitude, upper bound [deg]
    obstacles: list[list[float]] = field(default_factory=list)  # boxes [xmin, ymin, zmin, xmax, ymax, zmax] [m]
    family: str = "wifi"  # radio family, a name in i2sl.sensors.radios.RADIOS: "wifi" (RSS + AoA), "uwb" (ranging
    # + PDoA), "csi" (CSI + MUSIC), "spec" (range and AoA errors set directly: sensor.spec); the root schema checks it
    shadowing_decorr_m: float = 10.0  # "correlated" noise: Gudmundson decorrelation distance [m]
    fading: str = "none"  # small-scale fading per packet: "none" or "rician"
    rician_k: float = 10.0  # Rician K factor, LOS over scattered power (linear, >= 0; 0 is Rayleigh)
    packet_loss: float = 0.0  # probability that a packet is lost
    rate_hz: float = 0.0  # packets per second per link; 0: exactly one per control step
    uwb: UwbConfig = field(default_factory=UwbConfig)  # used by family=uwb
    csi: CsiConfig = field(default_factory=CsiConfig)  # used by family=csi
    k_strongest: int = 0  # a sensor-only follower keeps the leader and its k strongest follower readings (RSS) per step (0: all)
    hear_nearest: int = 32  # under flocking.max_neighbours with k_strongest: followers each receiver hears, nearest first
    spec: SpecConfig = field(default_factory=SpecConfig)  # used by family=spec
    messages: bool = False  # each ranging exchange also carries the sender's velocity, yaw rate and height, and each
    # reading the follower's own estimate of them: 8 more reading channels (i2sl.contracts.readings); family=uwb only
    relative_ekf: bool = False  # each follower runs Li et al.'s relative EKF on these readings (needs messages) and
    # every reading carries its estimate of that agent: x, y and σ, 3 more channels (i2sl.rollout.perception)
    relative_filter: str = "ekf"  # the filter behind those channels (i2sl.estimation.filters): ekf (Li et al.'s)
    # or gsf (a Gaussian sum of 8 of those EKFs on the first range circle: finds the bearing sooner)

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
        check(self.shadowing_decorr_m > 0, "sensor.shadowing_decorr_m", self.shadowing_decorr_m, "must be > 0")
        check(self.fading in FADING, "sensor.fading", self.fading, f"must be one of {FADING}")
        check(self.rician_k >= 0, "sensor.rician_k", self.rician_k, "must be >= 0 (linear K factor)")
        check(0 <= self.packet_loss <= 1, "sensor.packet_loss", self.packet_loss, "must be in [0, 1]")
        check(self.rate_hz >= 0, "sensor.rate_hz", self.rate_hz, "must be >= 0 (0: one packet per control step)")
        check(self.k_strongest >= 0, "sensor.k_strongest", self.k_strongest, "must be >= 1 (0: every reading)")
        check(self.hear_nearest >= 1, "sensor.hear_nearest", self.hear_nearest, "must be >= 1")
        for k, box in enumerate(self.obstacles):
            ok = len(box) == 6 and all(box[a] < box[a + 3] for a in range(3))
            check(ok, f"sensor.obstacles[{k}]", box, "must be [xmin, ymin, zmin, xmax, ymax, zmax] with min < max")
