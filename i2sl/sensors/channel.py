"""Channel pieces shared by the radio families: per-link state, correlated shadowing, Rician
fading and packet arrivals (batched numpy, explicit generators).

The state is explicit: :func:`init_state` draws it at the first reading of a flight and every
sensing step returns the next one, so a reading depends on the past only through what is passed
in (no hidden memory).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

EULER_GAMMA = 0.5772156649015329


@dataclass(frozen=True, slots=True)
class SensorState:
    """What the sensor carries from one control step to the next.

    Attributes:
        rel: (E, N, N, 3) last link geometry p_j - p_i [m] (the shadowing's distance clock).
        shadow_db: (E, N, N) symmetric log-normal shadowing of every pair [dB] (reciprocal link).
        clock: (E, F, N) packet clock of each link [packets]; a packet is due at every integer.
        rf_phase: (E, F, A, M) per-RF-chain phase offset of each follower's CSI arrays [rad], or None.
        scatter_pos: (E, S, 3) static point scatterers of each world [m], or None.
        scatter_phase: (E, S) reflection phase of each scatterer [rad], or None.
    """

    rel: np.ndarray
    shadow_db: np.ndarray
    clock: np.ndarray
    rf_phase: np.ndarray | None = None
    scatter_pos: np.ndarray | None = None
    scatter_phase: np.ndarray | None = None


def link_geometry(pos: np.ndarray) -> np.ndarray:
    """(E, N, N, 3) relative positions p_j - p_i [m] of every ordered pair, from pos (E, N, 3) [m]."""
    return pos[:, None, :, :] - pos[:, :, None, :]


def symmetric_normal(shape: tuple[int, int, int], rng: np.random.Generator) -> np.ndarray:
    """(E, N, N) standard normals with w[i, j] = w[j, i] (one draw per unordered pair), 0 diagonal."""
    w = np.triu(rng.standard_normal(shape), k=1)
    return w + np.swapaxes(w, 1, 2)


def shadowing_step(shadow_db: np.ndarray, rel_prev: np.ndarray, rel: np.ndarray, sigma_db: float,
                   decorr_m: float, rng: np.random.Generator) -> np.ndarray:
    """One AR(1) step of Gudmundson's exponentially correlated shadowing (Electron. Lett. 1991).

    s_t = rho s_{t-1} + sqrt(1 - rho^2) sigma w_t,   rho = exp(-delta / d_corr),

    with delta the displacement of the link's relative position since the last step, so the
    autocorrelation over a travelled distance x is exp(-x / d_corr) and a hovering pair keeps its
    error. Stationary N(0, sigma^2); symmetric (i -> j and j -> i share one shadowing).

    Args:
        shadow_db: (E, N, N) previous shadowing [dB].
        rel_prev, rel: (E, N, N, 3) link geometry at the previous and this step [m].
        sigma_db: shadowing standard deviation [dB].
        decorr_m: decorrelation distance d_corr [m].
        rng: generator of the innovation.

    Returns:
        (E, N, N) shadowing at this step [dB].
    """
    delta = np.sqrt(((rel - rel_prev) ** 2).sum(axis=-1))  # (E, N, N), symmetric
    rho = np.exp(-delta / decorr_m)
    return rho * shadow_db + np.sqrt(1.0 - rho * rho) * sigma_db * symmetric_normal(shadow_db.shape, rng)


def rician_power_db(shape: tuple[int, ...], k: float, rng: np.random.Generator) -> np.ndarray:
    """Per-packet small-scale fading power [dB] of a Rician channel with K factor ``k`` (linear).

    h = sqrt(K/(K+1)) + sqrt(1/(K+1)) CN(0, 1), E|h|^2 = 1; returns 10 log10 |h|^2.
    """
    nu = np.sqrt(k / (k + 1.0))
    s = np.sqrt(0.5 / (k + 1.0))
    re = nu + s * rng.standard_normal(shape)
    im = s * rng.standard_normal(shape)
    return 10.0 * np.log10(np.maximum(re * re + im * im, 1e-30))


def exp1(x: float) -> float:
    """Exponential integral E1(x), x > 0 (power series; below 1e-10 past x = 20)."""
    if x > 20.0:
        return 0.0
    term, total = 1.0, 0.0
    for n in range(1, 200):
        term *= -x / n
        total += term / n
    return -EULER_GAMMA - np.log(x) - total


def rician_mean_db(k: float) -> float:
    """E[10 log10 |h|^2] of :func:`rician_power_db` [dB] (<= 0; -2.51 dB for Rayleigh, K = 0).

    For |h|^2 non-central with LOS power nu^2 = K/(K+1) and scatter power 1/(K+1):
    E[ln |h|^2] = ln(nu^2) + E1(K) (Rayleigh limit: -gamma).
    """
    if k <= 0:
        return float(-EULER_GAMMA * 10.0 / np.log(10.0))
    return float((np.log(k / (k + 1.0)) + exp1(k)) * 10.0 / np.log(10.0))


def arrivals(clock: np.ndarray, rate_hz: float, dt: float, loss: float,
             rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Which links receive at least one packet during a control step, and the advanced clocks.

    A link sends ``rate_hz`` packets per second on its own clock (rate 0: exactly one per step);
    each packet is lost with probability ``loss``. A step with no packet received reads as lost:
    a reading is never repeated from an earlier step.

    Args:
        clock: (E, F, N) packet clocks [packets].
        rate_hz: packets per second per link (0: one per step).
        dt: control period [s].
        loss: per-packet loss probability.
        rng: generator of the losses.

    Returns:
        received (E, F, N) bool and the next clocks (E, F, N).
    """
    if rate_hz == 0:
        sent, nxt = np.ones(clock.shape), clock
    else:
        nxt = clock + rate_hz * dt
        sent = np.floor(nxt) - np.floor(clock)  # (E, F, N) packets due this step
    u = rng.random(clock.shape)
    return u >= loss ** sent if loss > 0 else sent > 0, nxt  # P(all `sent` lost) = loss^sent (1 if none sent)
