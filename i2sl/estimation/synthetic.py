"""A synthetic swarm that flies Li et al.'s relative-motion pattern, ranged and messaged, through the EKF.

Li et al.'s simulation (``multi-robot-localization`` ``dataCreate.py`` ``calcInput_FlyIn1m``):
every second each drone draws a new velocity, uniform in [-v_max, v_max]^2, and the next second
flies its reverse, so the drones keep moving relative to each other and stay near their spawn.
Here yaw is fixed (i2sl's world-frame flight), heights are constant per drone, ranges are the
true 3-D distance plus N(0, sigma) (and optional uniform excess-path outliers), and each
exchange, when it arrives, carries the neighbour's own estimate
(:mod:`i2sl.estimation.own_state`) with no latency. Used by the tests and by
``bench/ekf_synthetic.py``; it is not i2sl's flight model.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from i2sl.errors import check
from i2sl.estimation import own_state, relative_ekf


@dataclass(frozen=True, slots=True, kw_only=True)
class SyntheticScenario:
    """The flight and the radio of the synthetic run."""

    worlds: int = 16  # E parallel worlds [-]
    agents: int = 2  # N drones per world [-]
    duration_s: float = 60.0  # flight time [s]
    dt_s: float = 0.05  # step of the filter and of the truth [s]
    vmax_mps: float = 1.0  # velocity draw bound per axis [m/s] (Li et al.'s maxVel)
    hold_s: float = 1.0  # each draw is flown this long, then its reverse as long [s] (Li et al.: 1 s)
    spacing_m: float = 2.0  # spawn spacing on a line along x [m]
    height_range_m: tuple[float, float] = (0.8, 1.5)  # each drone's constant height, uniform [m]
    range_sigma_m: float = 0.18  # range noise σ [m] (MILUV's inter-drone fit)
    outlier_rate: float = 0.0  # probability of an excess-path outlier per range [-]
    outlier_m: tuple[float, float] = (0.5, 3.0)  # its excess length, uniform [m]
    receive_prob: float = 1.0  # probability an exchange arrives at a step, per ordered pair [-]
    noise: own_state.OwnStateNoise = field(default_factory=own_state.OwnStateNoise)  # own-state errors

    def __post_init__(self) -> None:
        check(self.worlds >= 1, "synthetic.worlds", self.worlds, "must be >= 1")
        check(self.agents >= 2, "synthetic.agents", self.agents, "must be >= 2")
        check(self.dt_s > 0 and self.duration_s >= self.dt_s, "synthetic.dt_s", self.dt_s, "must be > 0 and <= duration_s")
        check(0.0 <= self.receive_prob <= 1.0, "synthetic.receive_prob", self.receive_prob, "must be in [0, 1]")
        check(0.0 <= self.outlier_rate <= 1.0, "synthetic.outlier_rate", self.outlier_rate, "must be in [0, 1]")
        check(self.range_sigma_m >= 0, "synthetic.range_sigma_m", self.range_sigma_m, "must be >= 0")


@dataclass(frozen=True, slots=True)
class SyntheticRun:
    """One run, every step. T steps, E worlds, N agents.

    Attributes:
        truth_rel_m: (T, E, N, N, 2) true horizontal p_j - p_i [m] (world = yaw frame).
        est_rel_m: (T, E, N, N, 2) the EKF's [x_ij, y_ij] [m].
        cov_pos_m2: (T, E, N, N, 2, 2) its position covariance [m^2].
        received: (T, E, N, N) bool, an exchange arrived.
        nis: (T, E, N, N) each range's normalised innovation squared (nan where none).
        final: the filter state after the last step.
        inputs: the filter's inputs, one per step (to drive another implementation of the filter).
    """

    truth_rel_m: np.ndarray
    est_rel_m: np.ndarray
    cov_pos_m2: np.ndarray
    received: np.ndarray
    nis: np.ndarray
    final: relative_ekf.RelativeEkfState
    inputs: tuple[relative_ekf.EkfInputs, ...]


def velocity_schedule(sc: SyntheticScenario, steps: int, rng: np.random.Generator) -> np.ndarray:
    """(T, E, N, 2) true velocities [m/s]: a uniform draw for ``hold_s``, then its reverse, repeated."""
    hold = max(1, round(sc.hold_s / sc.dt_s))  # steps per half period
    periods = -(-steps // (2 * hold))
    draws = rng.uniform(-sc.vmax_mps, sc.vmax_mps, (periods, sc.worlds, sc.agents, 2))  # (P, E, N, 2)
    pattern = np.concatenate([draws[:, None], -draws[:, None]], 1)  # (P, 2, E, N, 2) draw, then reverse
    return np.repeat(pattern.reshape(2 * periods, *draws.shape[1:]), hold, axis=0)[:steps]


def simulate(params: relative_ekf.RelativeEkfParams, sc: SyntheticScenario, rng: np.random.Generator,
             received: np.ndarray | None = None) -> SyntheticRun:
    """Fly the scenario and run the EKF on it.

    Args:
        params: the filter.
        sc: the scenario.
        rng: the only source of randomness (velocities, heights, own-state errors, ranges, losses).
        received: optional (T, E, N, N) bool mask that replaces the random losses (the diagonal is ignored).
    """
    steps = int(round(sc.duration_s / sc.dt_s))
    e, n = sc.worlds, sc.agents
    vel = velocity_schedule(sc, steps, rng)  # (T, E, N, 2)
    height = rng.uniform(*sc.height_range_m, (e, n))  # (E, N)
    pos = np.zeros((e, n, 2))
    pos[..., 0] = sc.spacing_m * np.arange(n)
    noise_state = own_state.init_noise_state(sc.noise, height, rng)
    state = relative_ekf.init_state(params, e, n)
    off = ~np.eye(n, dtype=bool)
    out_truth, out_est, out_cov, out_rec, out_nis, out_in = [], [], [], [], [], []
    for t in range(steps):
        pos = pos + vel[t] * sc.dt_s  # (E, N, 2)
        noise_state, est = own_state.sample_own_state(sc.noise, noise_state, vel[t], height, np.zeros((e, n)),
                                                      sc.dt_s, rng)
        rel = pos[:, None, :, :] - pos[:, :, None, :]  # (E, N, N, 2) [e, i, j] = p_j - p_i
        dh = height[:, None, :] - height[:, :, None]  # (E, N, N)
        dist = np.sqrt((rel * rel).sum(-1) + dh * dh)
        meas = dist + sc.range_sigma_m * rng.standard_normal((e, n, n))
        if sc.outlier_rate > 0:
            hit = rng.random((e, n, n)) < sc.outlier_rate
            meas = meas + np.where(hit, rng.uniform(*sc.outlier_m, (e, n, n)), 0.0)
        rec = (rng.random((e, n, n)) < sc.receive_prob) if received is None else np.asarray(received[t], bool)
        rec = rec & off
        inputs = relative_ekf.EkfInputs(
            own_vel_mps=est.vel_mps, own_yaw_rate_radps=est.yaw_rate_radps, own_height_m=est.height_m,
            received=rec, range_m=meas,
            msg_vel_mps=np.broadcast_to(est.vel_mps[:, None, :, :], (e, n, n, 2)),  # j's own estimate, sent to i
            msg_yaw_rate_radps=np.broadcast_to(est.yaw_rate_radps[:, None, :], (e, n, n)),
            msg_height_m=np.broadcast_to(est.height_m[:, None, :], (e, n, n)))
        state = relative_ekf.step(params, state, inputs, sc.dt_s)
        out_truth.append(rel)
        out_est.append(state.mean[..., :2])
        out_cov.append(state.cov[..., :2, :2])
        out_rec.append(rec)
        out_nis.append(state.nis)
        out_in.append(inputs)
    return SyntheticRun(truth_rel_m=np.stack(out_truth), est_rel_m=np.stack(out_est), cov_pos_m2=np.stack(out_cov),
                        received=np.stack(out_rec), nis=np.stack(out_nis), final=state,
                        inputs=tuple(out_in))


def position_error_m(run: SyntheticRun) -> np.ndarray:
    """(T, E, N, N) horizontal error |estimate - truth| [m] (the diagonal is 0)."""
    return np.linalg.norm(run.est_rel_m - run.truth_rel_m, axis=-1)


def nees(run: SyntheticRun) -> np.ndarray:
    """(T, E, N, N) position NEES e^T P^-1 e (2 degrees of freedom; nan on the diagonal)."""
    err = run.est_rel_m - run.truth_rel_m  # (T, E, N, N, 2)
    n = err.shape[2]
    cov = run.cov_pos_m2 + np.where(np.eye(n, dtype=bool)[:, :, None, None], np.eye(2), 0.0)  # diagonal: invertible
    val = np.einsum("...a,...a->...", err, np.linalg.solve(cov, err[..., None])[..., 0])
    return np.where(np.eye(n, dtype=bool), np.nan, val)
