"""What a follower knows of its own state: a Crazyflie with the Flow deck v2 and the Kalman estimator.

The numbers are the firmware's own noise model (Bitcraze ``crazyflie-firmware``, as the version
Li et al. forked and flew, ``shushuai3/cf_onboard_swarm`` branch ``master``, Feb 2021):

- optical flow (PMW3901): ``flowdeck_v1v2.c`` pushes one flow sample every 10 ms with a fixed
  ``flowStdFixed = 2.0`` pixels (newer Bitcraze releases turn on an adaptive σ = 0.0007984
  shutter + 0.4335 px); ``kalman_core/mm_flow.c`` predicts the pixel count as
  dt N_pix / theta_pix (v / z - 1.25 omega) with N_pix = 30 and theta_pix = 4.2 deg, so one
  sample's pixel σ is a velocity σ of sigma_px theta_pix z / (N_pix dt) [m/s];
- the Kalman prediction at 100 Hz (``estimator_kalman.c`` ``PREDICT_RATE``) adds a velocity
  process noise of ``procNoiseAcc_xy`` = 0.5 m/s^2 times dt (``kalman_core.c``);
- height from the VL53L1x time-of-flight ranger (``zranger2.c``): σ(d) = 0.0025 (1 + exp(c (d -
  2.5))) m with c = ln(0.2 / 0.0025) / (4.0 - 2.5) (``expStdA``, ``expStdB`` at 2.5 and 4 m):
  2.5 mm at low height, 5 mm at 2.5 m (the formula's ``1 +`` doubles ``expStdA`` there), 0.2025 m at 4 m.

Velocity error: the steady state of that filter on one horizontal axis (a random-walk velocity
seen through the flow samples) gives a stationary error σ and the AR(1) correlation time of
the estimate, both from :func:`flow_velocity_error`: at 1 m, σ = 0.049 m/s with tau = 0.98 s.
This is the estimator's own claim (its model taken as true): texture, tilt and vibration make
real errors larger, so ``vel_sigma_scale`` scales it, and ``vel_white_sigma_mps`` adds Li et
al.'s simulation noise (0.25 m/s white per 10 ms input, ``main_simulation.py`` ``devInput``).

Frame: the velocity is in the drone's own yaw frame; in i2sl yaw is fixed, so that is the world
frame (Li et al.'s firmware sends R v, the estimator-frame velocity, ``estimator_kalman.c``).
Height cross-check (measured, another platform): MILUV's downward range finder against motion
capture has σ 0.03-0.10 m per robot (``bench/miluv_height.py``), far above the firmware's 2.5 mm
at 1 m; ``height_extra_sigma_m`` adds such a term.

Valid for heights 0.1-4 m (mm_flow.c saturates z below 0.1 m; the ToF reads up to about 4 m).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from i2sl.errors import check

# Firmware constants (sources in the module docstring).
FLOW_STD_PX = 2.0  # flowdeck_v1v2.c flowStdFixed [pixel]
FLOW_DT_S = 0.01  # flowdeck_v1v2.c: one sample per 10 ms (vTaskDelay(10), flowData.dt = 0.01) [s]
FLOW_NPIX = 30.0  # mm_flow.c Npix [pixel]
FLOW_THETA_PIX_RAD = float(np.radians(4.2))  # mm_flow.c thetapix [rad]
FLOW_MIN_HEIGHT_M = 0.1  # mm_flow.c saturates z_g at 0.1 m
KALMAN_ACC_NOISE_XY = 0.5  # kalman_core.c procNoiseAcc_xy [m/s^2]
KALMAN_DT_S = 0.01  # estimator_kalman.c PREDICT_RATE = 100 Hz [s]
TOF_STD_A_M, TOF_POINT_A_M = 0.0025, 2.5  # zranger2.c expStdA at expPointA [m]
TOF_STD_B_M, TOF_POINT_B_M = 0.2, 4.0  # zranger2.c expStdB at expPointB [m]
GYRO_SIGMA_LI_SIM_RADPS = 0.01  # Li et al. main_simulation.py devInput yaw rate [rad/s]


def flow_velocity_error(height_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Stationary σ [m/s] and correlation time [s] of the Kalman's velocity estimate, per axis.

    A scalar Kalman filter on a random-walk velocity (q = (procNoiseAcc_xy dt)^2 per 10 ms step)
    measured by one flow sample per step (r = (sigma_px theta_pix z / (N_pix dt))^2). Its
    steady-state prior P- solves P-^2 - q P- - q r = 0; the posterior is P+ = P- r / (P- + r),
    the gain K = P- / (P- + r), and the estimate's error decays by (1 - K) per step, so
    tau = -dt / ln(1 - K).

    Args:
        height_m: (...) height above the floor [m] (clipped below at 0.1 m).

    Returns:
        (sigma_mps, tau_s), each (...).
    """
    z = np.maximum(np.asarray(height_m, dtype=float), FLOW_MIN_HEIGHT_M)
    r = (FLOW_STD_PX * FLOW_THETA_PIX_RAD * z / (FLOW_NPIX * FLOW_DT_S)) ** 2  # one flow sample's velocity variance
    q = (KALMAN_ACC_NOISE_XY * KALMAN_DT_S) ** 2  # velocity process variance per prediction
    prior = 0.5 * (q + np.sqrt(q * q + 4.0 * q * r))
    gain = prior / (prior + r)
    return np.sqrt(prior * r / (prior + r)), -KALMAN_DT_S / np.log1p(-gain)


def tof_height_sigma(height_m: np.ndarray) -> np.ndarray:
    """(...) σ of one VL53L1x height reading [m], zranger2.c's exponential model.

    Above the ranger's 4 m the model is held at its 4 m value (its exponential would overflow at
    the IRIS's 45 m: a drone that high has no ToF height, and the figure is a placeholder there).
    """
    coeff = np.log(TOF_STD_B_M / TOF_STD_A_M) / (TOF_POINT_B_M - TOF_POINT_A_M)
    h = np.minimum(np.asarray(height_m, dtype=float), TOF_POINT_B_M)
    return TOF_STD_A_M * (1.0 + np.exp(coeff * (h - TOF_POINT_A_M)))


@dataclass(frozen=True, slots=True, kw_only=True)
class OwnStateNoise:
    """Noise of a follower's own velocity, height and yaw-rate estimates (defaults: the firmware's model)."""

    vel_sigma_scale: float = 1.0  # multiplies flow_velocity_error's σ (1: the Kalman's own model) [-]
    vel_white_sigma_mps: float = 0.0  # extra white noise per sample and axis [m/s] (Li et al.'s simulation: 0.25)
    height_sigma_scale: float = 1.0  # multiplies tof_height_sigma [-]
    height_extra_sigma_m: float = 0.0  # white σ added in quadrature [m] (MILUV's downward ranger vs mocap: 0.03-0.10 m)
    yaw_rate_sigma_radps: float = GYRO_SIGMA_LI_SIM_RADPS  # white gyro-z noise [rad/s] (Li et al. sim; firmware assumes 0.1)

    def __post_init__(self) -> None:
        for key in ("vel_sigma_scale", "vel_white_sigma_mps", "height_sigma_scale", "height_extra_sigma_m",
                    "yaw_rate_sigma_radps"):
            value = getattr(self, key)
            check(bool(np.isfinite(value)) and value >= 0, f"own_state.{key}", value, "must be finite and >= 0")


@dataclass(frozen=True, slots=True)
class OwnStateNoiseState:
    """The correlated part of the velocity error. vel_err_mps: (E, N, 2) [m/s]."""

    vel_err_mps: np.ndarray


@dataclass(frozen=True, slots=True)
class OwnStateEstimate:
    """What each drone believes of itself (and sends to its neighbours).

    Attributes:
        vel_mps: (E, N, 2) horizontal velocity, own yaw frame [m/s].
        height_m: (E, N) height above the floor [m].
        yaw_rate_radps: (E, N) yaw rate [rad/s].
    """

    vel_mps: np.ndarray
    height_m: np.ndarray
    yaw_rate_radps: np.ndarray


def init_noise_state(cfg: OwnStateNoise, height_m: np.ndarray, rng: np.random.Generator) -> OwnStateNoiseState:
    """Draw the velocity error from its stationary distribution at ``height_m`` (E, N) [m]."""
    sigma, _ = flow_velocity_error(height_m)  # (E, N)
    err = rng.standard_normal((*np.shape(height_m), 2)) * (cfg.vel_sigma_scale * sigma)[..., None]
    return OwnStateNoiseState(vel_err_mps=err)


def sample_own_state(cfg: OwnStateNoise, state: OwnStateNoiseState, vel_mps: np.ndarray, height_m: np.ndarray,
                     yaw_rate_radps: np.ndarray, dt_s: float,
                     rng: np.random.Generator) -> tuple[OwnStateNoiseState, OwnStateEstimate]:
    """One step of the estimator's errors: AR(1) velocity error, white height and yaw-rate noise.

    The velocity error follows e <- phi e + sqrt(1 - phi^2) sigma xi with phi = exp(-dt / tau),
    sigma and tau from :func:`flow_velocity_error` at the true height (so the error stays
    stationary for any dt).

    Args:
        state: the correlated error from the previous step.
        vel_mps: (E, N, 2) true horizontal velocity [m/s]; height_m: (E, N) true height [m];
        yaw_rate_radps: (E, N) true yaw rate [rad/s] (0 in i2sl's fixed-yaw flight).
        dt_s: time since the previous sample [s].
        rng: generator of every noise term (drawn in a fixed order: velocity, white, height, yaw rate).

    Returns:
        (next noise state, the estimate).
    """
    check(dt_s > 0, "own_state.dt_s", dt_s, "must be > 0")
    sigma, tau = flow_velocity_error(height_m)  # (E, N) each
    phi = np.exp(-dt_s / tau)[..., None]  # (E, N, 1)
    scale = (cfg.vel_sigma_scale * sigma)[..., None]  # (E, N, 1)
    shape = np.shape(vel_mps)
    err = phi * state.vel_err_mps + np.sqrt(1.0 - phi * phi) * scale * rng.standard_normal(shape)
    white = cfg.vel_white_sigma_mps * rng.standard_normal(shape)
    h_sigma = np.hypot(cfg.height_sigma_scale * tof_height_sigma(height_m), cfg.height_extra_sigma_m)  # (E, N)
    height = height_m + h_sigma * rng.standard_normal(np.shape(height_m))
    yaw_rate = yaw_rate_radps + cfg.yaw_rate_sigma_radps * rng.standard_normal(np.shape(yaw_rate_radps))
    return OwnStateNoiseState(vel_err_mps=err), OwnStateEstimate(vel_mps=vel_mps + err + white, height_m=height,
                                                                  yaw_rate_radps=yaw_rate)
