"""Li et al. 2020's range-based relative-localisation EKF, one filter per (observer, neighbour).

Source: S. Li, F. Shan, J. Liu, M. Coppola, C. de Wagter, G. de Croon, "Onboard Ranging-based
Relative Localization and Stability for Lightweight Aerial Swarms" (arXiv 2003.05853), and the
authors' code: ``shushuai3/multi-robot-localization`` ``relativeEKF.py`` (``EKFonSimData.EKF``,
their simulation) and ``shushuai3/cf_onboard_swarm`` branch ``swarm``
``src/modules/src/relative_localization.c`` (``relativeEKF``, the Crazyflie firmware they flew)
with ``src/deck/drivers/src/lpsTwrTag.c`` (the range pre-filter). The equations below are the
ones those two files implement; the paper's own equation numbers were not available to check.

State of the pair (i, j), in observer i's horizontal yaw frame: s = [x_ij, y_ij, psi_ij], the
position of j relative to i [m] and the yaw of j's frame relative to i's [rad]. Heights are not
estimated: the range model uses h_j (sent by j) minus h_i (i's own estimate).

Inputs u = [v_ix, v_iy, r_i, v_jx, v_jy, r_j]: each drone's horizontal velocity in its own yaw
frame [m/s] and yaw rate [rad/s]; j's come from its last message, carried on the ranging exchange.

Process (continuous, then Euler over dt):
    dx/dt   = cos(psi) v_jx - sin(psi) v_jy - v_ix + r_i y
    dy/dt   = sin(psi) v_jx + cos(psi) v_jy - v_iy - r_i x
    dpsi/dt = r_j - r_i
    P <- F P F^T + B Q B^T,  F = I + dt df/ds,  B = dt df/du,  Q = diag(sigma_u^2)
    (B Q B^T in the firmware's closed form: dt^2 [[2 s_v + s_r y^2, -s_r x y, -s_r y],
    [-s_r x y, 2 s_v + s_r x^2, s_r x], [-s_r y, s_r x, 2 s_r]], s_v = sigma_v^2, s_r = sigma_r^2)
Measurement: d = sqrt(x^2 + y^2 + (h_j - h_i)^2) (+ a small floor), H = [x/d, y/d, 0], a scalar
update with R = sigma_d^2, the covariance in Joseph form.

Yaw in i2sl: every drone flies world-frame velocity setpoints at a fixed yaw, so psi_ij = 0 and
r = 0 hold exactly. With ``estimate_yaw=False`` (yaw rates ignored), ``init_yaw_var_rad2=0``
and ``yaw_rate_sigma_radps=0`` (see :func:`fixed_yaw_params`) psi stays 0 with zero variance, F
acts as I on (x, y) (its yaw column meets a zero yaw covariance), and the filter is a linear
prediction x += (v_j - v_i) dt plus one nonlinear range update on (x, y). It keeps the yaw state anyway, because a
real Crazyflie's estimator frame drifts in yaw (no magnetometer): then psi_ij is the offset
between two drones' estimator frames, which is what Li et al. estimate.

Where this differs from their firmware (each deliberate, each named in ``docs/ekf.md``): it
predicts every step with the last message held (the firmware predicts only when a range arrives,
over the whole gap, with the newest inputs); the Joseph update adds K R K^T (the firmware's
(I - KH) P (I - KH)^T omits it); the median pre-filter passes the first two ranges through (the
firmware's zero-initialised history replaces them by its median); the innovation gate is ours
and off by default (Li et al. have none).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from i2sl.contracts.readings import (
    MSG_HEIGHT,
    MSG_VX,
    MSG_VY,
    MSG_YAW_RATE,
    OWN_HEIGHT,
    OWN_VX,
    OWN_VY,
    OWN_YAW_RATE,
    VALID,
)
from i2sl.errors import check

STATE_DIM = 3  # [x_ij m, y_ij m, psi_ij rad]
X, Y, YAW = 0, 1, 2
HISTORY = 3  # ranges kept per pair by the median pre-filter (lpsTwrTag.c ``median_filter_3``)


@dataclass(frozen=True, slots=True, kw_only=True)
class RelativeEkfParams:
    """Noise model and options of the relative EKF (defaults: Li et al.'s simulation, MILUV's range σ)."""

    estimate_yaw: bool = True  # False: i2sl's fixed yaw, psi_ij = 0 and yaw rates ignored (r_i = r_j = 0)
    vel_sigma_mps: float = 0.25  # σ of each velocity input, own and sent, per step [m/s] (relativeEKF.py sim: Qxy = 0.25)
    yaw_rate_sigma_radps: float = 0.4  # σ of each yaw-rate input per step [rad/s] (sim: Qr = 0.4; firmware Qr = 0.7 as a variance)
    range_sigma_m: float = 0.18  # σ of one range [m] (MILUV inter-drone fit 0.175-0.185 m; Li sim Rd = 0.1, firmware Ruwb = 2.0)
    init_pos_var_m2: float = 10.0  # prior variance of x_ij and y_ij [m^2] about 0 (sim Pxy = 10; firmware InitCovPos = 1000)
    init_yaw_var_rad2: float = 0.1  # prior variance of psi_ij [rad^2] about 0 (sim Pr = 0.1; firmware InitCovYaw = 1); 0 pins yaw
    range_bias_slope: float = 0.0  # d_used = d - (slope d + offset) (firmware: 0.048)
    range_bias_offset_m: float = 0.0  # [m] (firmware: 0.65 m, their Loco decks' fit; 0 for a bias-free radio)
    median_jump_m: float | None = 0.5  # replace a range by the median of the last 3 when they differ by more [m] (lpsTwrTag.c: 500 mm); None: off
    gate_nis: float | None = None  # skip an update whose normalised innovation squared exceeds this (not Li et al.'s; None: off)
    stale_after_s: float = 1.0  # a pair is stale without an exchange this long [s] (firmware: no control after 1 s without ranging)
    min_range_m: float = 1e-4  # added to the predicted range so H is finite at the origin [m] (firmware: +0.0001 f)

    def __post_init__(self) -> None:
        for key in ("vel_sigma_mps", "yaw_rate_sigma_radps", "init_yaw_var_rad2"):
            value = getattr(self, key)
            check(bool(np.isfinite(value)) and value >= 0, f"ekf.{key}", value, "must be finite and >= 0")
        check(bool(np.isfinite(self.range_bias_offset_m)), "ekf.range_bias_offset_m", self.range_bias_offset_m,
              "must be finite")
        check(bool(np.isfinite(self.range_sigma_m)) and self.range_sigma_m > 0, "ekf.range_sigma_m",
              self.range_sigma_m, "must be > 0")
        check(bool(np.isfinite(self.init_pos_var_m2)) and self.init_pos_var_m2 > 0, "ekf.init_pos_var_m2",
              self.init_pos_var_m2, "must be finite and > 0")
        check(bool(np.isfinite(self.range_bias_slope)) and -1 < self.range_bias_slope < 1, "ekf.range_bias_slope",
              self.range_bias_slope, "must be in (-1, 1)")
        check(self.median_jump_m is None or self.median_jump_m > 0, "ekf.median_jump_m", self.median_jump_m,
              "must be > 0 or None")
        check(self.gate_nis is None or self.gate_nis > 0, "ekf.gate_nis", self.gate_nis, "must be > 0 or None")
        check(self.stale_after_s > 0, "ekf.stale_after_s", self.stale_after_s, "must be > 0")
        check(self.min_range_m > 0, "ekf.min_range_m", self.min_range_m, "must be > 0")


def fixed_yaw_params(**overrides: object) -> RelativeEkfParams:
    """Params for i2sl's fixed-yaw world-frame flight: psi_ij pinned at 0 with zero variance, yaw rates ignored."""
    return RelativeEkfParams(**{"estimate_yaw": False, "init_yaw_var_rad2": 0.0, "yaw_rate_sigma_radps": 0.0,
                                **overrides})


def ekf_params(range_sigma_m: float, range_bias_m: float = 0.0, range_bias_per_m: float = 0.0) -> RelativeEkfParams:
    """The filters for i2sl's fixed-yaw flight under a radio of this range error (bias b0 + b1 d, σ)."""
    return fixed_yaw_params(range_sigma_m=max(range_sigma_m, 1e-3), range_bias_offset_m=range_bias_m,
                            range_bias_slope=range_bias_per_m)


@dataclass(frozen=True, slots=True)
class RelativeEkfState:
    """Every pair's filter. Row i is the observer, column j the neighbour; the diagonal is unused.

    Attributes:
        mean: (E, N, N, 3) [x_ij m, y_ij m, psi_ij rad] in i's yaw frame.
        cov: (E, N, N, 3, 3) its covariance [m^2, m rad, rad^2].
        msg_vel_mps: (E, N, N, 2) j's last sent velocity, in j's yaw frame [m/s] (0 before any).
        msg_yaw_rate_radps: (E, N, N) j's last sent yaw rate [rad/s].
        msg_height_m: (E, N, N) j's last sent height [m].
        height_diff_m: (E, N, N) h_j - h_i at the last step [m] (sent height minus own).
        age_s: (E, N, N) time since the last exchange [s] (inf before any).
        heard: (E, N, N) bool, at least one exchange (range and message) arrived.
        range_hist_m: (E, N, N, 3) the last raw ranges [m] (median pre-filter).
        range_count: (E, N, N) int64 ranges received so far.
        updated: (E, N, N) bool, a range update was applied at the last step.
        nis: (E, N, N) normalised innovation squared of the last step's range (nan where none).
    """

    mean: np.ndarray
    cov: np.ndarray
    msg_vel_mps: np.ndarray
    msg_yaw_rate_radps: np.ndarray
    msg_height_m: np.ndarray
    height_diff_m: np.ndarray
    age_s: np.ndarray
    heard: np.ndarray
    range_hist_m: np.ndarray
    range_count: np.ndarray
    updated: np.ndarray
    nis: np.ndarray


@dataclass(frozen=True, slots=True)
class EkfInputs:
    """One step's inputs. Where ``received`` is False the range and message entries are ignored (may be nan).

    Attributes:
        own_vel_mps: (E, N, 2) each observer's own horizontal velocity estimate, own yaw frame [m/s].
        own_yaw_rate_radps: (E, N) own yaw rate [rad/s].
        own_height_m: (E, N) own height estimate [m].
        received: (E, N, N) bool, i completed a ranging exchange with j this step (range and j's message).
        range_m: (E, N, N) the measured range [m].
        msg_vel_mps: (E, N, N, 2) j's velocity as its message to i says, j's yaw frame [m/s].
        msg_yaw_rate_radps: (E, N, N) j's sent yaw rate [rad/s].
        msg_height_m: (E, N, N) j's sent height [m].
    """

    own_vel_mps: np.ndarray
    own_yaw_rate_radps: np.ndarray
    own_height_m: np.ndarray
    received: np.ndarray
    range_m: np.ndarray
    msg_vel_mps: np.ndarray
    msg_yaw_rate_radps: np.ndarray
    msg_height_m: np.ndarray


def init_state(params: RelativeEkfParams, worlds: int, agents: int) -> RelativeEkfState:
    """Li et al.'s initialisation: every pair at s = 0 with P = diag(P_xy, P_xy, P_psi), nothing heard.

    A pair at the exact origin has H = 0 (range blind to a bearing), so its first updates move
    nothing; relative motion moves the prediction off the origin and the ranges take over (the
    paper's observability argument: drift makes the state observable again).
    """
    e, n = worlds, agents
    cov = np.zeros((e, n, n, STATE_DIM, STATE_DIM))
    cov[..., X, X] = cov[..., Y, Y] = params.init_pos_var_m2
    cov[..., YAW, YAW] = params.init_yaw_var_rad2
    z = np.zeros((e, n, n))
    return RelativeEkfState(mean=np.zeros((e, n, n, STATE_DIM)), cov=cov, msg_vel_mps=np.zeros((e, n, n, 2)),
                            msg_yaw_rate_radps=z.copy(), msg_height_m=z.copy(), height_diff_m=z.copy(),
                            age_s=np.full((e, n, n), np.inf), heard=np.zeros((e, n, n), dtype=bool),
                            range_hist_m=np.zeros((e, n, n, HISTORY)), range_count=np.zeros((e, n, n), dtype=np.int64),
                            updated=np.zeros((e, n, n), dtype=bool), nis=np.full((e, n, n), np.nan))


def wrap_pi(a: np.ndarray) -> np.ndarray:
    """Angles [rad] wrapped to [-pi, pi)."""
    return np.mod(a + np.pi, 2 * np.pi) - np.pi


def predict(params: RelativeEkfParams, mean: np.ndarray, cov: np.ndarray, own_vel: np.ndarray,
            own_yaw_rate: np.ndarray, msg_vel: np.ndarray, msg_yaw_rate: np.ndarray,
            dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Euler prediction of every pair over dt (relativeEKF.py ``dotXij``, ``jacoF``; B Q B^T as relative_localization.c).

    Args:
        mean: (E, N, N, 3); cov: (E, N, N, 3, 3).
        own_vel: (E, N, 2) [m/s]; own_yaw_rate: (E, N) [rad/s] (observer i's).
        msg_vel: (E, N, N, 2) [m/s]; msg_yaw_rate: (E, N, N) [rad/s] (neighbour j's, as held by i).
        dt_s: step [s].

    Returns:
        (mean, cov) predicted, same shapes.
    """
    x, y, psi = mean[..., X], mean[..., Y], mean[..., YAW]  # (E, N, N) each
    vix, viy = own_vel[..., :, None, 0], own_vel[..., :, None, 1]  # (E, N, 1): observer on rows
    use_yaw = 1.0 if params.estimate_yaw else 0.0  # fixed yaw: the yaw rates are known to be 0
    ri = use_yaw * own_yaw_rate[..., :, None]  # (E, N, 1)
    vjx, vjy, rj = msg_vel[..., 0], msg_vel[..., 1], use_yaw * msg_yaw_rate  # (E, N, N)
    c, s = np.cos(psi), np.sin(psi)
    rot_x = c * vjx - s * vjy  # (E, N, N) j's velocity in i's frame, x
    rot_y = s * vjx + c * vjy  # (E, N, N) y
    x_new = x + (rot_x - vix + ri * y) * dt_s  # dx/dt = R(psi) v_j - v_i + r_i y
    y_new = y + (rot_y - viy - ri * x) * dt_s  # dy/dt = ... - r_i x
    psi_new = wrap_pi(psi + (rj - ri) * dt_s)  # dpsi/dt = r_j - r_i
    one, zero = np.ones_like(x), np.zeros_like(x)
    rdt = ri * dt_s * one  # (E, N, N)
    f = np.stack([np.stack([one, rdt, -rot_y * dt_s], -1),  # jacoF: d(s + f dt)/ds
                  np.stack([-rdt, one, rot_x * dt_s], -1),
                  np.stack([zero, zero, one], -1)], -2)  # (E, N, N, 3, 3)
    # B Q B^T with B = dt d f / d u and Q = diag(sv, sv, sr, sv, sv, sr), in closed form (c^2 + s^2 = 1),
    # as relative_localization.c writes it: dt^2 [[2sv + sr y^2, -sr x y, -sr y], [., 2sv + sr x^2, sr x], [., ., 2sr]]
    sv, sr = params.vel_sigma_mps ** 2, params.yaw_rate_sigma_radps ** 2
    dt2 = dt_s * dt_s
    q00, q11 = (2 * sv + sr * y * y) * dt2, (2 * sv + sr * x * x) * dt2  # (E, N, N)
    q01, q02, q12 = -(sr * x * y) * dt2, -(sr * y) * dt2, (sr * x) * dt2
    q22 = 2 * sr * dt2 * one
    bqb = np.stack([np.stack([q00, q01, q02], -1), np.stack([q01, q11, q12], -1),
                    np.stack([q02, q12, q22], -1)], -2)  # (E, N, N, 3, 3)
    cov_new = np.einsum("...ab,...bc,...dc->...ad", f, cov, f) + bqb  # F P F^T + B Q B^T
    return np.stack([x_new, y_new, psi_new], -1), cov_new


def range_update(params: RelativeEkfParams, mean: np.ndarray, cov: np.ndarray, range_m: np.ndarray,
                 height_diff_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One scalar range update of every pair (relative_localization.c ``relativeEKF``, second half).

    Args:
        mean: (E, N, N, 3); cov: (E, N, N, 3, 3).
        range_m: (E, N, N) the (pre-filtered, bias-corrected) range [m].
        height_diff_m: (E, N, N) h_j - h_i [m].

    Returns:
        (mean, cov, nis): the updated pairs and each innovation's nu^2 / S.
    """
    x, y = mean[..., X], mean[..., Y]
    d = np.sqrt(x * x + y * y + height_diff_m * height_diff_m) + params.min_range_m  # (E, N, N) predicted range
    zero = np.zeros_like(d)
    h = np.stack([x / d, y / d, zero], -1)  # (E, N, N, 3) d(range)/ds
    ph = np.einsum("...ab,...b->...a", cov, h)  # (E, N, N, 3) P H^T
    s = np.einsum("...a,...a->...", h, ph) + params.range_sigma_m ** 2  # (E, N, N) H P H^T + R
    k = ph / s[..., None]  # (E, N, N, 3) Kalman gain
    nu = range_m - d  # (E, N, N) innovation
    upd = mean + k * nu[..., None]
    upd[..., YAW] = wrap_pi(upd[..., YAW])
    a = np.eye(STATE_DIM) - k[..., :, None] * h[..., None, :]  # (E, N, N, 3, 3) I - K H
    cov_new = (np.einsum("...ab,...bc,...dc->...ad", a, cov, a)  # Joseph form: A P A^T + K R K^T
               + params.range_sigma_m ** 2 * k[..., :, None] * k[..., None, :])
    cov_new = 0.5 * (cov_new + np.swapaxes(cov_new, -1, -2))  # keep it symmetric in floating point
    return upd, cov_new, nu * nu / s


def prefilter_range(params: RelativeEkfParams, hist: np.ndarray, count: np.ndarray, range_m: np.ndarray,
                    received: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """lpsTwrTag.c's jump filter, then the firmware's linear bias model.

    A new range farther than ``median_jump_m`` from the median of the last three raw ranges is
    replaced by that median; the raw range enters the history either way. With fewer than three
    ranges it passes through. Then d_used = d - (slope d + offset).

    Args:
        hist: (E, N, N, 3) raw range history [m]; count: (E, N, N) ranges so far.
        range_m: (E, N, N) raw ranges [m]; received: (E, N, N) bool.

    Returns:
        (d_used (E, N, N) [m], hist, count) the ranges to fuse and the advanced history.
    """
    d = range_m
    if params.median_jump_m is not None:
        med = np.median(hist, axis=-1)  # (E, N, N)
        jump = (count >= HISTORY) & (np.abs(d - med) > params.median_jump_m)
        d = np.where(jump, med, d)
    slot = np.arange(HISTORY) == (count % HISTORY)[..., None]  # (E, N, N, 3) one-hot insertion slot
    hist = np.where(slot & received[..., None], range_m[..., None], hist)
    count = count + received
    d = d - (params.range_bias_slope * d + params.range_bias_offset_m)
    return d, hist, count


def step(params: RelativeEkfParams, state: RelativeEkfState, inputs: EkfInputs, dt_s: float) -> RelativeEkfState:
    """Advance every pair's filter by one step of ``dt_s`` seconds (deterministic: no rng).

    Order: take each new message (it rides on the range), predict every heard pair with the
    messages held, then fuse the ranges that arrived. A lost exchange (``received`` False) means
    no update and the last message held; a pair never heard stays at its prior.
    """
    n = state.mean.shape[1]
    rec = np.asarray(inputs.received, dtype=bool) & ~np.eye(n, dtype=bool)  # (E, N, N), never the diagonal
    msg_vel = np.where(rec[..., None], inputs.msg_vel_mps, state.msg_vel_mps)  # (E, N, N, 2)
    msg_r = np.where(rec, inputs.msg_yaw_rate_radps, state.msg_yaw_rate_radps)  # (E, N, N)
    msg_h = np.where(rec, inputs.msg_height_m, state.msg_height_m)  # (E, N, N)
    heard = state.heard | rec
    mean_p, cov_p = predict(params, state.mean, state.cov, inputs.own_vel_mps, inputs.own_yaw_rate_radps,
                            msg_vel, msg_r, dt_s)
    mean = np.where(heard[..., None], mean_p, state.mean)
    cov = np.where(heard[..., None, None], cov_p, state.cov)
    height_diff = msg_h - np.asarray(inputs.own_height_m)[..., :, None]  # (E, N, N) h_j - h_i
    raw = np.where(rec, inputs.range_m, 0.0)  # lost entries may be nan: keep them out of the arithmetic
    d, hist, count = prefilter_range(params, state.range_hist_m, state.range_count, raw, rec)
    mean_u, cov_u, nis = range_update(params, mean, cov, d, height_diff)
    ok = rec if params.gate_nis is None else rec & (nis <= params.gate_nis)
    return replace(state, mean=np.where(ok[..., None], mean_u, mean), cov=np.where(ok[..., None, None], cov_u, cov),
                   msg_vel_mps=msg_vel, msg_yaw_rate_radps=msg_r, msg_height_m=msg_h,
                   height_diff_m=np.where(heard, height_diff, state.height_diff_m),
                   age_s=np.where(rec, 0.0, state.age_s + dt_s), heard=heard, range_hist_m=hist, range_count=count,
                   updated=ok, nis=np.where(rec, nis, np.nan))


def relative_position(state: RelativeEkfState) -> np.ndarray:
    """(E, N, N, 3) estimated p_j - p_i in i's yaw frame [m]: [x_ij, y_ij, h_j - h_i]."""
    return np.concatenate([state.mean[..., :2], state.height_diff_m[..., None]], -1)


def fresh(params: RelativeEkfParams, state: RelativeEkfState) -> np.ndarray:
    """(E, N, N) bool: heard, and an exchange within the last ``stale_after_s`` seconds."""
    return state.heard & (state.age_s <= params.stale_after_s)


def inputs_from_readings(readings: np.ndarray, range_m: np.ndarray) -> EkfInputs:
    """One step's inputs of every follower's filters from its newest readings (E, F, N, >= 12), agent-indexed.

    The readings carry the messages and the own state (:mod:`i2sl.contracts.readings`); ``range_m``
    (E, F, N) is each reading's range [m] (the radio's inversion of its RSS; ignored where lost).
    Row 0 of the filter grid, the leader as observer, receives nothing.
    """
    e, f, n, _ = readings.shape
    own = readings[:, :, 0]  # (E, F, C): the own-state channels are the same in every slot
    rows = np.zeros((e, n, 4))
    rows[:, 1:] = own[..., [OWN_VX, OWN_VY, OWN_YAW_RATE, OWN_HEIGHT]]
    grid = np.zeros((e, n, n, 4))
    grid[:, 1:] = readings[..., [MSG_VX, MSG_VY, MSG_YAW_RATE, MSG_HEIGHT]]
    received = np.zeros((e, n, n), dtype=bool)
    received[:, 1:] = readings[..., VALID] > 0.5
    ranges = np.zeros((e, n, n))
    ranges[:, 1:] = range_m
    return EkfInputs(own_vel_mps=rows[..., :2], own_yaw_rate_radps=rows[..., 2], own_height_m=rows[..., 3],
                     received=received, range_m=ranges, msg_vel_mps=grid[..., :2],
                     msg_yaw_rate_radps=grid[..., 2], msg_height_m=grid[..., 3])
