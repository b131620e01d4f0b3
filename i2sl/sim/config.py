"""Structured configs of the swarm world (vehicle, wind, simulator, swarm). Stdlib only."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from i2sl.errors import check
from i2sl.sim.downwash import DownwashConfig

VEHICLE_MODELS = ("px4", "first_order")
SPAWNS = ("line", "random", "mixed", "grid")
TAKEOFF_MODES = ("fly", "instant")
ENGINES = ("reduced", "rotorpy")
RIGID_VEHICLES = ("iris", "hummingbird", "crazyflie")
RIGID_INTEGRATORS = ("rk4", "dopri5")
COLLISION_SHAPES = ("sphere", "ellipsoid")


@dataclass(kw_only=True)
class VehicleConfig:
    """A reduced PX4-like multicopter (IRIS-like defaults: paper §4.3)."""

    model: str = "px4"  # "px4" (velocity loop, tilt/thrust lags) or "first_order" (velocity lag)
    mass_kg: float = 1.5  # IRIS take-off mass [kg]
    width_m: float = 0.47  # IRIS width [m] (informative; collision uses sim.collision_distance_m)
    drag_n_per_ms: float = 0.35  # linear drag coefficient [N/(m/s)]
    # The velocity gains and lags are fitted to RotorPy's IRIS-like rigid body (i2sl fidelity: worst
    # rise-time gap 35 % -> 9 %); sim=px4_v1 is the earlier nominal set (1.8, 4.0, 0.10, 0.05).
    vel_p_xy: float = 1.3026  # horizontal velocity-loop gain [1/s] (fitted; PX4 MPC_XY_VEL_P_ACC 1.8)
    vel_p_z: float = 5.4903  # vertical velocity-loop gain [1/s] (fitted; PX4 MPC_Z_VEL_P_ACC 4.0)
    tau_attitude_s: float = 0.0602  # first-order lag of the tilt (horizontal acceleration) [s] (fitted; was 0.10)
    tau_thrust_s: float = 0.0172  # first-order lag of the collective thrust [s] (fitted; was 0.05)
    tilt_max_deg: float = 35.0  # tilt limit [deg] (PX4 MPC_TILTMAX_AIR)
    acc_max_xy: float = 3.0  # horizontal acceleration limit [m/s^2] (PX4 MPC_ACC_HOR)
    acc_max_up: float = 4.0  # upward acceleration limit [m/s^2] (PX4 MPC_ACC_UP_MAX)
    acc_max_down: float = 3.0  # downward acceleration limit [m/s^2] (PX4 MPC_ACC_DOWN_MAX)
    tau_first_order_s: float = 0.3  # velocity time constant of the first-order model [s]

    def __post_init__(self) -> None:
        check(self.model in VEHICLE_MODELS, "sim.vehicle.model", self.model, f"must be one of {VEHICLE_MODELS}")
        for name in ("mass_kg", "width_m", "vel_p_xy", "vel_p_z", "tau_attitude_s", "tau_thrust_s",
                     "acc_max_xy", "acc_max_up", "acc_max_down", "tau_first_order_s"):
            check(getattr(self, name) > 0, f"sim.vehicle.{name}", getattr(self, name), "must be > 0")
        check(self.drag_n_per_ms >= 0, "sim.vehicle.drag_n_per_ms", self.drag_n_per_ms, "must be >= 0")
        check(0 < self.tilt_max_deg < 90, "sim.vehicle.tilt_max_deg", self.tilt_max_deg, "must be in (0, 90)")


@dataclass(kw_only=True)
class WindConfig:
    """Ornstein–Uhlenbeck wind gusts, one wind vector per world."""

    enabled: bool = False  # switch the wind on
    mean_ms: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # mean wind [m/s], world frame
    sigma_ms: float = 0.5  # stationary standard deviation of each gust component [m/s]
    tau_s: float = 3.0  # gust correlation time [s]

    def __post_init__(self) -> None:
        check(len(self.mean_ms) == 3, "sim.wind.mean_ms", self.mean_ms, "must have 3 components")
        check(self.sigma_ms >= 0, "sim.wind.sigma_ms", self.sigma_ms, "must be >= 0")
        check(self.tau_s > 0, "sim.wind.tau_s", self.tau_s, "must be > 0")


@dataclass(kw_only=True)
class RotorPyConfig:
    """The rigid-body reference engine (RotorPy, ``sim.engine=rotorpy``) and its PX4-like velocity loop.

    The autopilot gains default to PX4's multicopter velocity controller (MPC_*), independent of
    ``sim.vehicle`` so that fitting the reduced model never moves the reference.
    """

    vehicle: str = "iris"  # rigid-body parameter set: "iris" (PX4 Gazebo Iris), "hummingbird" or "crazyflie" (RotorPy's)
    dt_s: float = 0.01  # rigid-body integration step [s]; <= 0.01 and dividing the control period
    integrator: str = "rk4"  # RotorPy integrator: "rk4" (fixed step) or "dopri5" (adaptive)
    aero: bool = True  # parasitic drag, rotor drag and translational lift on
    motor_noise_rad_s: float = 0.0  # rotor-speed noise std [rad/s] (RotorPy's default is 100; 0 = deterministic)
    vel_p_xy: float = 1.8  # horizontal velocity P gain [1/s] (PX4 MPC_XY_VEL_P_ACC)
    vel_i_xy: float = 0.4  # horizontal velocity I gain [1/s^2] (PX4 MPC_XY_VEL_I_ACC)
    vel_p_z: float = 4.0  # vertical velocity P gain [1/s] (PX4 MPC_Z_VEL_P_ACC)
    vel_i_z: float = 2.0  # vertical velocity I gain [1/s^2] (PX4 MPC_Z_VEL_I_ACC)
    tilt_max_deg: float = 35.0  # tilt limit [deg] (PX4 MPC_TILTMAX_AIR)
    acc_max_xy: float = 3.0  # horizontal acceleration limit [m/s^2] (PX4 MPC_ACC_HOR)
    acc_max_up: float = 4.0  # upward acceleration limit [m/s^2] (PX4 MPC_ACC_UP_MAX)
    acc_max_down: float = 3.0  # downward acceleration limit [m/s^2] (PX4 MPC_ACC_DOWN_MAX)
    gust: bool = False  # RotorPy's batched Dryden gusts (one gust per world, shared by its agents)
    gust_mean_ms: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # mean wind [m/s], world frame
    gust_sigma_ms: float = 0.5  # stationary std of each Dryden gust component [m/s] (RotorPy's intensity is scaled to it)
    gust_altitude_m: float = 2.0  # altitude of the Dryden length scales [m] (RotorPy's default: 2-15 m, seconds at 1 m/s)

    def __post_init__(self) -> None:
        check(self.vehicle in RIGID_VEHICLES, "sim.rotorpy.vehicle", self.vehicle, f"must be one of {RIGID_VEHICLES}")
        check(self.integrator in RIGID_INTEGRATORS, "sim.rotorpy.integrator", self.integrator,
              f"must be one of {RIGID_INTEGRATORS}")
        check(0 < self.dt_s <= 0.01, "sim.rotorpy.dt_s", self.dt_s, "must be in (0, 0.01]")
        check(self.motor_noise_rad_s >= 0, "sim.rotorpy.motor_noise_rad_s", self.motor_noise_rad_s, "must be >= 0")
        for name in ("vel_p_xy", "vel_p_z", "acc_max_xy", "acc_max_up", "acc_max_down", "gust_altitude_m"):
            check(getattr(self, name) > 0, f"sim.rotorpy.{name}", getattr(self, name), "must be > 0")
        for name in ("vel_i_xy", "vel_i_z"):
            check(getattr(self, name) >= 0, f"sim.rotorpy.{name}", getattr(self, name), "must be >= 0")
        check(0 < self.tilt_max_deg < 90, "sim.rotorpy.tilt_max_deg", self.tilt_max_deg, "must be in (0, 90)")
        check(len(self.gust_mean_ms) == 3, "sim.rotorpy.gust_mean_ms", self.gust_mean_ms, "must have 3 components")
        check(self.gust_sigma_ms >= 0, "sim.rotorpy.gust_sigma_ms", self.gust_sigma_ms, "must be >= 0")


@dataclass(kw_only=True)
class SimConfig:
    """Rates, take-off and the collision/separation rules of the world."""

    physics_hz: int = 200  # physics integration rate [Hz]; a multiple of control_hz
    control_hz: int = 10  # control (and sensing) rate [Hz]
    takeoff_altitude_m: float = 45.0  # take-off altitude [m] (paper §4.3)
    takeoff: str = "fly"  # "fly" (climb from the ground under a position loop) or "instant" (start hovering)
    takeoff_speed_ms: float = 2.0  # climb speed during take-off [m/s]
    takeoff_timeout_s: float = 60.0  # give up the climb after this long [s]
    # the followers' take-off altitudes spread by id: follower i of F to takeoff_altitude_m + spread (i/(F-1) - 1/2),
    # the leader to takeoff_altitude_m (0: every agent at one altitude, the paper)
    takeoff_spread_m: float = 0.0
    collision_distance_m: float = 0.5  # two centres closer than this collide [m] (about one IRIS width)
    # the platform's collision model: "sphere" (collision_distance_m) or "ellipsoid" (a pair collides when
    # |(dx / ellipsoid_xy_m, dy / ellipsoid_xy_m, dz / ellipsoid_z_m)| < 1: taller than wide, for downwash)
    collision_shape: str = "sphere"
    ellipsoid_xy_m: float = 0.12  # horizontal radius of the collision ellipsoid [m] (platform=crazyflie)
    ellipsoid_z_m: float = 0.30  # vertical radius of the collision ellipsoid [m] (platform=crazyflie)
    separation_distance_m: float = 30.0  # a follower pair farther than this is separated [m] (paper §2.1)
    # a follower whose centre comes this close to the floor (z = 0) touches it [m] (0: where the floor
    # stops a descent); a floor contact is a bad flight like a collision (platform=crazyflie: half its height)
    floor_contact_m: float = 0.0
    # the followers' floor guard, below the controller (as a vehicle's altitude limiter): under floor_guard_m
    # a follower climbs at least floor_guard_k (1/h - 1/floor_guard_m) [m/s] at height h, whatever it is
    # commanded (at most its speed limit). 0: off (the paper; IRIS). platform=crazyflie: 0.5 m, 0.45 m^2/s
    floor_guard_m: float = 0.0
    floor_guard_k: float = 0.45
    # a follower within collision_distance_m of the leader ends a flight or episode like any collision;
    # False: only follower pairs end it (the paper's rule; both are still counted in the metrics)
    stop_at_leader_contact: bool = True
    vehicle: VehicleConfig = field(default_factory=VehicleConfig)
    wind: WindConfig = field(default_factory=WindConfig)
    downwash: DownwashConfig = field(default_factory=DownwashConfig)  # the push below another agent (platform=crazyflie)
    engine: str = "reduced"  # physics: "reduced" (vehicle above, numpy) or "rotorpy" (rigid body, below)
    rotorpy: RotorPyConfig = field(default_factory=RotorPyConfig)

    def __post_init__(self) -> None:
        check(self.control_hz > 0, "sim.control_hz", self.control_hz, "must be > 0")
        check(self.physics_hz > 0, "sim.physics_hz", self.physics_hz, "must be > 0")
        check(self.physics_hz % self.control_hz == 0, "sim.physics_hz", self.physics_hz,
              f"must be a whole multiple of sim.control_hz={self.control_hz}")
        check(self.engine in ENGINES, "sim.engine", self.engine, f"must be one of {ENGINES}")
        check(not (self.downwash.enabled and self.engine == "reduced" and self.vehicle.model == "first_order"),
              "sim.downwash.enabled", self.downwash.enabled, "needs sim.vehicle.model=px4 (the first-order model has no forces)")
        if self.engine == "rotorpy":
            ratio = 1.0 / (self.control_hz * self.rotorpy.dt_s)
            check(abs(ratio - round(ratio)) < 1e-9, "sim.rotorpy.dt_s", self.rotorpy.dt_s,
                  f"must divide the control period 1/sim.control_hz={1.0 / self.control_hz}")
        check(self.takeoff in TAKEOFF_MODES, "sim.takeoff", self.takeoff, f"must be one of {TAKEOFF_MODES}")
        check(self.takeoff_altitude_m > 0, "sim.takeoff_altitude_m", self.takeoff_altitude_m, "must be > 0")
        check(self.takeoff_speed_ms > 0, "sim.takeoff_speed_ms", self.takeoff_speed_ms, "must be > 0")
        check(self.takeoff_timeout_s > 0, "sim.takeoff_timeout_s", self.takeoff_timeout_s, "must be > 0")
        check(0 <= self.takeoff_spread_m < 2 * self.takeoff_altitude_m, "sim.takeoff_spread_m", self.takeoff_spread_m,
              f"must be >= 0 (0: off) and below twice sim.takeoff_altitude_m={self.takeoff_altitude_m} (the lowest follower above the ground)")
        check(self.floor_guard_m >= 0, "sim.floor_guard_m", self.floor_guard_m, "must be >= 0 (0: off)")
        check(self.floor_guard_k > 0, "sim.floor_guard_k", self.floor_guard_k, "must be > 0")
        check(self.floor_contact_m >= 0, "sim.floor_contact_m", self.floor_contact_m, "must be >= 0")
        check(self.collision_distance_m > 0, "sim.collision_distance_m", self.collision_distance_m, "must be > 0")
        check(self.collision_shape in COLLISION_SHAPES, "sim.collision_shape", self.collision_shape,
              f"must be one of {COLLISION_SHAPES}")
        check(self.ellipsoid_xy_m > 0, "sim.ellipsoid_xy_m", self.ellipsoid_xy_m, "must be > 0 (a radius)")
        check(self.ellipsoid_z_m > 0, "sim.ellipsoid_z_m", self.ellipsoid_z_m, "must be > 0 (a radius)")
        check(self.separation_distance_m > self.collision_distance_m, "sim.separation_distance_m",
              self.separation_distance_m, "must be > sim.collision_distance_m")

    @property
    def ellipsoid(self) -> tuple[float, float] | None:
        """(horizontal, vertical) radii of the collision ellipsoid [m], None for the sphere."""
        return (self.ellipsoid_xy_m, self.ellipsoid_z_m) if self.collision_shape == "ellipsoid" else None

    @property
    def substeps(self) -> int:
        """Physics steps per control step."""
        return self.physics_hz // self.control_hz

    @property
    def control_dt(self) -> float:
        """Control period [s]."""
        return 1.0 / self.control_hz


@dataclass(kw_only=True)
class SwarmConfig:
    """How many followers, their speed limit and where they spawn."""

    followers: int = 6  # follower count (paper: 6 followers + 1 leader)
    follower_max_speed_ms: float = 1.0  # follower speed limit [m/s] (paper §4.3)
    spawn: str = "line"  # "line" (x=0, y=0,1,..; leader at y=0), "random", "mixed", or "grid" (big swarms)
    line_spacing_m: float = 1.0  # spacing of the line spawn [m] (original code: 1 m)
    random_radius_m: float = 8.0  # random spawn: followers uniform in a disc of this radius around the leader [m]
    random_min_gap_m: float = 1.0  # random spawn: minimum distance between any two agents [m]
    random_area_m2: float = 4.0  # random spawn: the disc grows past random_radius_m to give each follower this area [m^2] (0: fixed)
    path_clearance_m: float = 3.0  # random spawn and random pilot: no follower this close to the leader's first path [m] (2 m: a sensor-only follower was still hit)
    line_share: float = 0.0  # spawn="mixed": share of worlds that start from the line spawn
    grid_spacing_m: float = 2.5  # spawn="grid": followers on a square grid behind the leader, this far apart [m]

    def __post_init__(self) -> None:
        check(self.followers >= 2, "swarm.followers", self.followers, "must be >= 2")
        check(self.follower_max_speed_ms > 0, "swarm.follower_max_speed_ms", self.follower_max_speed_ms, "must be > 0")
        check(self.spawn in SPAWNS, "swarm.spawn", self.spawn, f"must be one of {SPAWNS}")
        check(self.line_spacing_m > 0, "swarm.line_spacing_m", self.line_spacing_m, "must be > 0")
        check(self.random_min_gap_m > 0, "swarm.random_min_gap_m", self.random_min_gap_m, "must be > 0")
        check(self.path_clearance_m >= 0, "swarm.path_clearance_m", self.path_clearance_m, "must be >= 0")
        check(self.random_radius_m > self.random_min_gap_m, "swarm.random_radius_m", self.random_radius_m,
              "must be > swarm.random_min_gap_m")
        check(self.random_area_m2 >= 0, "swarm.random_area_m2", self.random_area_m2, "must be >= 0 (0: fixed radius)")
        check(0.0 <= self.line_share <= 1.0, "swarm.line_share", self.line_share, "must be in [0, 1]")
        check(self.grid_spacing_m > 0, "swarm.grid_spacing_m", self.grid_spacing_m, "must be > 0")

    @property
    def agents(self) -> int:
        """Leader plus followers."""
        return self.followers + 1

    @property
    def spawn_radius_m(self) -> float:
        """Radius of the random spawn's disc [m]: ``random_radius_m``, grown for big swarms so that
        pi r^2 >= followers * ``random_area_m2`` (unchanged up to 50 followers at the defaults)."""
        return max(self.random_radius_m, float(np.sqrt(self.followers * self.random_area_m2 / np.pi)))
