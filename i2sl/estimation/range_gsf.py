"""A Gaussian-sum range-only filter: K EKFs spread round the first range circle, weighted by the ranges.

Li et al.'s EKF (:mod:`i2sl.estimation.relative_ekf`) starts every pair at the origin, where a
range says nothing of the bearing (H = 0). The first relative motion pushes the estimate onto the
range circle along that motion, on the right side or the mirror one, and one linearised filter
leaves a wrong side slowly: in i2sl's flights from random spawns its error at 10 s is about the
range itself (1.7 m, median over pairs, ``docs/platform.md``). The standard cure for range-only
localisation from an uninformative prior is a Gaussian sum (Alspach and Sorenson 1972; for range
beacons Djugash, Singh and Kantor, ICRA 2008): at a pair's first range d, K components sit on the
horizontal circle of radius rho = sqrt(d^2 - dh^2) at bearings 2 pi k / K, each elongated
along the circle (σ_t = pi rho / K, half their spacing) and as thin as the range across it. Every
component is then predicted and updated exactly as Li et al.'s filter is (the same inputs, the
same range pre-filter and bias model, :class:`~i2sl.estimation.relative_ekf.RelativeEkfParams`),
and its weight multiplies by the likelihood of each range. Relative motion makes the wrong
components' predicted ranges drift from the measured ones, so their weights fall.

The estimate is the mixture's mean and its horizontal σ is sqrt(trace) of the mixture's
covariance (the spread of the components included): two mirror components of equal weight give a
mean between them and a σ as large as their distance, which is what the network should know.

Scope: i2sl's fixed-yaw flight only (the state is (x, y); Li et al.'s filter also estimates the
relative yaw of two estimator frames). A weight floor ``WEIGHT_FLOOR`` per component keeps a
wrong-but-lucky swarm of components from starving the right one for good. No C port yet.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from i2sl.estimation.relative_ekf import EkfInputs, RelativeEkfParams, prefilter_range

COMPONENTS = 8  # K, the components per pair (8 and 16 gave the same error in i2sl's flights)
WEIGHT_FLOOR = 1e-3  # each weight is mixed with this share of the uniform one after every update
MIN_SPREAD_M = 0.05  # smallest σ_t along the circle and smallest circle radius [m]


@dataclass(frozen=True, slots=True)
class RangeGsfState:
    """Every pair's mixture. Row i is the observer, column j the neighbour; the diagonal is unused.

    Attributes:
        mean: (E, N, N, K, 2) each component's [x_ij, y_ij] [m] (observer i's frame, yaw fixed).
        cov: (E, N, N, K, 3) each component's covariance as (P_xx, P_xy, P_yy) [m^2].
        log_w: (E, N, N, K) log weights, normalised (max 0 after each update).
        started: (E, N, N) bool, the mixture was placed on a first range.
        msg_vel_mps: (E, N, N, 2) j's last sent velocity [m/s]; msg_height_m: (E, N, N) its height [m].
        height_diff_m: (E, N, N) h_j - h_i at the last step [m].
        range_hist_m, range_count: the median pre-filter's history (as Li et al.'s filter).
        prior_var_m2: the variance reported for a pair never heard (Li et al.'s P_xy).
    """

    mean: np.ndarray
    cov: np.ndarray
    log_w: np.ndarray
    started: np.ndarray
    msg_vel_mps: np.ndarray
    msg_height_m: np.ndarray
    height_diff_m: np.ndarray
    range_hist_m: np.ndarray
    range_count: np.ndarray
    prior_var_m2: float


def init_state(params: RelativeEkfParams, worlds: int, agents: int, components: int = COMPONENTS) -> RangeGsfState:
    """Every pair unplaced: it reports (0, 0) and Li et al.'s prior σ until its first range."""
    e, n, k = worlds, agents, components
    z = np.zeros((e, n, n))
    return RangeGsfState(mean=np.zeros((e, n, n, k, 2)), cov=np.zeros((e, n, n, k, 3)), log_w=np.zeros((e, n, n, k)),
                         started=np.zeros((e, n, n), dtype=bool), msg_vel_mps=np.zeros((e, n, n, 2)),
                         msg_height_m=z.copy(), height_diff_m=z.copy(),
                         range_hist_m=np.zeros((e, n, n, 3)), range_count=np.zeros((e, n, n), dtype=np.int64),
                         prior_var_m2=params.init_pos_var_m2)


def _placed(params: RelativeEkfParams, d: np.ndarray, dh: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """(mean (..., K, 2), cov (..., K, 3)) of K components on the circle of range d, height difference dh."""
    rho = np.sqrt(np.maximum(d * d - dh * dh, MIN_SPREAD_M ** 2))[..., None]  # (..., 1)
    theta = 2 * np.pi * np.arange(k) / k
    c, s = np.cos(theta), np.sin(theta)  # (K,)
    sr2 = params.range_sigma_m ** 2
    st2 = np.maximum(np.pi * rho / k, MIN_SPREAD_M) ** 2  # (..., 1)
    mean = np.stack([rho * c, rho * s], -1)
    cov = np.stack([sr2 * c * c + st2 * s * s, (sr2 - st2) * c * s, sr2 * s * s + st2 * c * c], -1)
    return mean, cov


def step(params: RelativeEkfParams, state: RangeGsfState, inputs: EkfInputs, dt_s: float) -> RangeGsfState:
    """Advance every pair's mixture by one step (deterministic). Order as Li et al.'s filter: take the
    messages, predict every placed pair, then place new pairs on their first range or fuse the range."""
    n, k = state.mean.shape[1], state.mean.shape[3]
    rec = np.asarray(inputs.received, dtype=bool) & ~np.eye(n, dtype=bool)  # (E, N, N)
    msg_vel = np.where(rec[..., None], inputs.msg_vel_mps, state.msg_vel_mps)
    msg_h = np.where(rec, inputs.msg_height_m, state.msg_height_m)
    heard = state.started | rec
    dh = np.where(heard, msg_h - np.asarray(inputs.own_height_m)[..., :, None], state.height_diff_m)
    # predict: x += (v_j - v_i) dt, P += 2 σ_v^2 dt^2 I (fixed yaw: Li et al.'s B Q B^T with σ_r = 0)
    rel_v = msg_vel - np.asarray(inputs.own_vel_mps)[..., :, None, :]  # (E, N, N, 2)
    on = state.started[..., None, None]
    mean = np.where(on, state.mean + (rel_v * dt_s)[..., None, :], state.mean)
    q = 2 * params.vel_sigma_mps ** 2 * dt_s * dt_s
    cov = np.where(on, state.cov + np.array([q, 0.0, q]), state.cov)
    raw = np.where(rec, inputs.range_m, 0.0)
    d, hist, count = prefilter_range(params, state.range_hist_m, state.range_count, raw, rec)
    # fuse: one scalar EKF update per component, its weight times the range's likelihood
    x, y = mean[..., 0], mean[..., 1]  # (E, N, N, K)
    dp = np.sqrt(x * x + y * y + (dh * dh)[..., None]) + params.min_range_m
    hx, hy = x / dp, y / dp
    pxx, pxy, pyy = cov[..., 0], cov[..., 1], cov[..., 2]
    phx, phy = pxx * hx + pxy * hy, pxy * hx + pyy * hy
    r2 = params.range_sigma_m ** 2
    s = hx * phx + hy * phy + r2
    kx, ky = phx / s, phy / s
    nu = d[..., None] - dp
    mean_u = np.stack([x + kx * nu, y + ky * nu], -1)
    cov_u = np.stack([pxx - kx * kx * s, pxy - kx * ky * s, pyy - ky * ky * s], -1)
    log_w = state.log_w - 0.5 * (nu * nu / s + np.log(s))
    w = np.exp(log_w - log_w.max(-1, keepdims=True))
    w = (1 - WEIGHT_FLOOR) * w / w.sum(-1, keepdims=True) + WEIGHT_FLOOR / k
    fuse = (rec & state.started)[..., None]
    mean = np.where(fuse[..., None], mean_u, mean)
    cov = np.where(fuse[..., None], cov_u, cov)
    log_w = np.where(fuse, np.log(w), state.log_w)
    new = rec & ~state.started  # placed on this first range (after the first exchanges, none: skipped)
    if new.any():
        m0, c0 = _placed(params, d, dh, k)
        mean = np.where(new[..., None, None], m0, mean)
        cov = np.where(new[..., None, None], c0, cov)
        log_w = np.where(new[..., None], 0.0, log_w)
    return replace(state, mean=mean, cov=cov, log_w=log_w, started=heard, msg_vel_mps=msg_vel, msg_height_m=msg_h,
                   height_diff_m=dh, range_hist_m=hist, range_count=count)


def estimate(state: RangeGsfState) -> tuple[np.ndarray, np.ndarray]:
    """(xy (E, N, N, 2) [m], σ (E, N, N) [m]): the mixture's mean and sqrt(trace) of its covariance,
    (0, 0) and the prior's σ where a pair was never placed."""
    w = np.exp(state.log_w - state.log_w.max(-1, keepdims=True))
    w = w / w.sum(-1, keepdims=True)  # (E, N, N, K)
    mu = (w[..., None] * state.mean).sum(-2)  # (E, N, N, 2)
    dev = state.mean - mu[..., None, :]
    var = (w * (state.cov[..., 0] + state.cov[..., 2] + (dev * dev).sum(-1))).sum(-1)
    xy = np.where(state.started[..., None], mu, 0.0)
    sigma = np.where(state.started, np.sqrt(np.maximum(var, 0.0)), np.sqrt(2 * state.prior_var_m2))
    return xy, sigma


# FLOPs (+ - * / and negations) of one pair and one step, counted line by line from step() and
# estimate() as written (2x2 covariances stored as 3 numbers); per component unless named per pair.
FLOP_TERMS: dict[str, tuple[int, int]] = {  # name: (per pair, per component)
    "relative velocity v_j - v_i, times dt": (4, 0),
    "predict: mean += dv dt, P_xx and P_yy += q": (0, 4),
    "predicted range sqrt(x^2 + y^2 + dh^2) + floor (dh^2 once)": (1, 5),
    "H = (x, y) / d": (0, 2),
    "P H^T, S = H P H^T + R, K = P H^T / S": (0, 12),
    "innovation, mean + K nu": (0, 5),
    "P - K K^T S (3 entries)": (0, 9),
    "log weight - (nu^2 / S + log S) / 2": (0, 5),
    "normalise: minus the max, sum, divide, mix with the floor, log": (0, 6),
    "estimate: weights again, mixture mean, spread and trace, sqrt": (2, 13),
}
SPECIAL_PER_COMPONENT = {"sqrt": 1, "log": 2, "exp": 2}  # plus one sqrt per pair for σ


def flops_per_pair(components: int = COMPONENTS) -> int:
    """FLOPs of one pair's step and estimate (:data:`FLOP_TERMS`), for ``components`` components."""
    return sum(p + components * c for p, c in FLOP_TERMS.values())
