"""What a follower perceives at one control step: its radio's readings, plus (``sensor.messages``)
each neighbour's message on the ranging exchange and its own onboard state estimate, plus
(``sensor.relative_ekf``) its relative filter's estimate of each agent.

The radio (:mod:`i2sl.sensors`) measures the links; the onboard estimator
(:mod:`i2sl.estimation.own_state`: Flow deck v2 and Kalman figures) gives every drone its own
velocity, yaw rate and height. This room joins the two, as the drone does:

- agent j's message to follower i is j's own estimate, sent on their ranging exchange, so it
  arrives exactly when the range does (same rate, age and loss): channels 4..7 of the reading,
  0 where the reading is lost;
- follower i's own estimate sits in channels 8..11 of each of its readings, received or not.

- with ``sensor.relative_ekf``, follower i runs the relative filter ``sensor.relative_filter`` on
  each agent (:mod:`i2sl.estimation.filters`: Li et al.'s EKF, the filter of ``controller=ekf``, or
  the Gaussian sum of ``controller=gsf``) on exactly these channels, and channels 12..14 hold its
  estimate after this step: a recurrent state the window
  of H readings does not have (a single range carries no bearing; the filter accumulates it
  from the relative motion).

The leader sends its own estimate too (it flies the same deck). Layout: :mod:`i2sl.contracts.readings`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from i2sl.contracts.readings import EKF_SIGMA, EKF_X, EKF_Y, MESSAGE, OWN, RSS, VALID, channel_count
from i2sl.estimation.filters import RELATIVE_FILTERS
from i2sl.estimation.own_state import (
    OwnStateEstimate,
    OwnStateNoise,
    OwnStateNoiseState,
    init_noise_state,
    sample_own_state,
)
from i2sl.estimation.relative_ekf import RelativeEkfParams, inputs_from_readings
from i2sl.sensors.channel import SensorState
from i2sl.sensors.wireless import RadioModel, invert_range_m


@dataclass(frozen=True, slots=True)
class PerceptionState:
    """What perception carries between control steps: the radio's state and the estimators' errors.

    Attributes:
        radio: the sensor state of a stateful profile (None before the first step, or memoryless).
        own: the correlated part of every drone's velocity error (None without ``sensor.messages``).
    """

    radio: SensorState | None
    own: OwnStateNoiseState | None = None
    ekf: object | None = None  # the relative filter's state (sensor.relative_filter), None before the first step


def estimates(noise: OwnStateNoise, state: OwnStateNoiseState | None, pos: np.ndarray, vel: np.ndarray,
              dt_s: float, rng: np.random.Generator) -> tuple[OwnStateNoiseState, OwnStateEstimate]:
    """Every drone's own estimate of this step (E, N, ...) and the next error state.

    Args:
        noise: the estimator's noise model.
        state: the previous step's error (None: drawn stationary at this step's heights).
        pos, vel: (E, N, 3) true positions and velocities [m, m/s]; height is z above the floor.
        dt_s: control period [s].
        rng: generator of every draw.
    """
    height = pos[..., 2]
    if state is None:
        state = init_noise_state(noise, height, rng)
    return sample_own_state(noise, state, vel[..., :2], height, np.zeros_like(height), dt_s, rng)


def with_state_channels(readings: np.ndarray, est: OwnStateEstimate) -> np.ndarray:
    """Readings (E, F, N, 4) widened to (E, F, N, 12) float32 with the message and own-state channels.

    Args:
        readings: the radio's readings, agent-indexed (slot j is agent j, 0 the leader).
        est: every agent's own estimate (E, N, ...), agent 0 the leader.
    """
    e, f, n, _ = readings.shape
    out = np.zeros((e, f, n, channel_count(True)), dtype=np.float32)
    out[..., :4] = readings
    sent = np.concatenate([est.vel_mps, est.yaw_rate_radps[..., None], est.height_m[..., None]], axis=-1)  # (E, N, 4)
    got = readings[..., VALID] > 0.5  # (E, F, N): the exchange arrived, and its message with it
    out[..., MESSAGE] = np.where(got[..., None], sent[:, None, :, :], 0.0)
    out[..., OWN] = sent[:, 1:, None, :]  # follower i is agent i + 1
    return out


def with_ekf_channels(readings: np.ndarray, range_m: np.ndarray, params: RelativeEkfParams,
                      state: object | None, dt_s: float, relative_filter: str = "ekf") -> tuple[np.ndarray, object]:
    """12-channel readings (E, F, N, 12) widened to 15 with each follower's relative filter on each agent.

    Channels 12..14: the filter's x, y of agent j relative to follower i [m] and its horizontal
    σ [m], after this step's range; kept when the reading is lost (the filter predicts).
    ``relative_filter`` names the filter (:data:`i2sl.estimation.filters.RELATIVE_FILTERS`).
    """
    e, f, n, _ = readings.shape
    filt = RELATIVE_FILTERS.lookup(relative_filter)
    if state is None:
        state = filt.init(params, e, n)
    state = filt.step(params, state, inputs_from_readings(readings, range_m), dt_s)
    out = np.zeros((e, f, n, channel_count(True, True)), dtype=np.float32)
    out[..., :readings.shape[-1]] = readings
    xy, sigma = filt.estimate(state)
    out[..., EKF_X] = xy[:, 1:, :, 0]  # followers observe: rows 1..N-1
    out[..., EKF_Y] = xy[:, 1:, :, 1]
    out[..., EKF_SIGMA] = sigma[:, 1:]
    return out, state


def ekf_channels_over(readings: np.ndarray, radio: RadioModel, params: RelativeEkfParams, dt_s: float,
                      relative_filter: str = "ekf") -> np.ndarray:
    """A logged flight's 12-channel readings (T, F, N, 12), or W flights' (T, W, F, N, 12), widened to 15
    as their followers' filters had them.

    The filters start at their prior at the first step and see the steps in order, exactly as in
    flight (:func:`with_ekf_channels`); the range is the radio's inversion of each RSS.
    """
    batched = readings.ndim == 5
    r_all = readings if batched else readings[:, None]
    out = np.zeros((*r_all.shape[:-1], channel_count(True, True)), dtype=np.float32)
    state = None
    for t in range(len(r_all)):
        r = r_all[t]
        out[t], state = with_ekf_channels(r, invert_range_m(radio, r[..., RSS]), params, state, dt_s, relative_filter)
    return out if batched else out[:, 0]
