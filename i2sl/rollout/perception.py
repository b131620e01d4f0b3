"""What a follower perceives at one control step: its radio's readings, plus (``sensor.messages``)
each neighbour's message on the ranging exchange and its own onboard state estimate.

The radio (:mod:`i2sl.sensors`) measures the links; the onboard estimator
(:mod:`i2sl.estimation.own_state`: Flow deck v2 and Kalman figures) gives every drone its own
velocity, yaw rate and height. This room joins the two, as the drone does:

- agent j's message to follower i is j's own estimate, sent on their ranging exchange, so it
  arrives exactly when the range does (same rate, age and loss): channels 4..7 of the reading,
  0 where the reading is lost;
- follower i's own estimate sits in channels 8..11 of each of its readings, received or not.

The leader sends its own estimate too (it flies the same deck). Layout: :mod:`i2sl.contracts.readings`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from i2sl.contracts.readings import (
    EKF,
    MESSAGE,
    MSG_HEIGHT,
    MSG_VX,
    MSG_VY,
    MSG_YAW_RATE,
    OWN,
    OWN_HEIGHT,
    OWN_VX,
    OWN_VY,
    OWN_YAW_RATE,
    RSS,
    VALID,
    channel_count,
)
from i2sl.estimation.relative_ekf import EkfInputs, RelativeEkfParams, RelativeEkfState, init_state, step
from i2sl.estimation.own_state import (
    OwnStateEstimate,
    OwnStateNoise,
    OwnStateNoiseState,
    init_noise_state,
    sample_own_state,
)
from i2sl.sensors.channel import SensorState


@dataclass(frozen=True, slots=True)
class PerceptionState:
    """What perception carries between control steps: the radio's state and the estimators' errors.

    Attributes:
        radio: the sensor state of a stateful profile (None before the first step, or memoryless).
        own: the correlated part of every drone's velocity error (None without ``sensor.messages``).
    """

    radio: SensorState | None
    own: OwnStateNoiseState | None = None
    ekf: RelativeEkfState | None = None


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


def ekf_inputs(readings: np.ndarray, range_m: np.ndarray) -> EkfInputs:
    """The relative filters' inputs of one step from 12-channel readings (E, F, N, >= 12), agent-indexed.

    Row i of the filter grid is agent i as observer; row 0 (the leader) observes nothing here.
    ``range_m`` (E, F, N) is each reading's range [m] (the radio model's inversion of its RSS).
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


def with_ekf_channels(readings: np.ndarray, range_m: np.ndarray, params: RelativeEkfParams,
                      state: RelativeEkfState | None, dt_s: float) -> tuple[np.ndarray, RelativeEkfState]:
    """12-channel readings (E, F, N, 12) widened to 15 with each follower's relative EKF on each agent.

    Channels 12..14: the filter's x, y of agent j relative to follower i [m] and its horizontal
    σ [m], after this step's range; kept when the reading is lost (the filter predicts).
    """
    e, f, n, _ = readings.shape
    if state is None:
        state = init_state(params, e, n)
    state = step(params, state, ekf_inputs(readings, range_m), dt_s)
    out = np.zeros((e, f, n, channel_count(True, True)), dtype=np.float32)
    out[..., :readings.shape[-1]] = readings
    mean = state.mean[:, 1:]  # (E, F, N, 3)
    cov = state.cov[:, 1:]
    out[..., EKF.start] = mean[..., 0]
    out[..., EKF.start + 1] = mean[..., 1]
    out[..., EKF.start + 2] = np.sqrt(np.maximum(cov[..., 0, 0] + cov[..., 1, 1], 0.0))
    return out, state
