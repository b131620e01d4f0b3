"""The layout of one follower's wireless readings and their recent history.

A reading of agent j by follower i holds 4 link channels, in this order: RSS [dBm], azimuth [rad,
0..2pi, world frame], elevation [rad], valid (1.0 received, 0.0 lost below the sensitivity).
Lost readings carry the sensitivity floor as RSS and 0 angles, so every value is finite. A
range-only radio (``sensor.uwb.angles=false``) writes 0 in both angle channels.

With ``sensor.messages`` (a radio that carries a few bytes on its ranging exchange: ``family=uwb``)
every reading holds 8 more channels, :data:`STATE_CHANNELS`, so C = 12:

- 4 .. 7, the **message** of agent j, on the same exchange as its range (so with the same rate,
  age and loss): j's horizontal velocity estimate vx, vy [m/s], its yaw rate [rad/s] and its
  height [m], as Li et al. 2020 (arXiv 2003.05853) send them. Lost with the range: 0 when
  ``valid`` is 0.
- 8 .. 11, follower i's **own state** from its onboard estimator (:mod:`i2sl.estimation.own_state`:
  the Crazyflie's Flow deck v2 and Kalman estimator): vx, vy [m/s], yaw rate [rad/s], height [m].
  The same in every reading of one follower at one step, and present whether the link was
  received or not (a lost reading keeps them).

With ``sensor.relative_ekf`` (it needs the messages) 3 more, :data:`EKF_CHANNELS`, so C = 15:

- 12 .. 14, follower i's **relative filter** on agent j (``sensor.relative_filter``: Li et al.'s
  EKF, :mod:`i2sl.estimation.relative_ekf`, or the Gaussian sum of those, :mod:`i2sl.estimation.range_gsf`;
  run by the follower on channels 0..11 of its readings so far): the estimated x, y of j relative
  to i [m], world frame (yaw fixed), and the estimate's horizontal σ [m] (sqrt of its covariance's trace). A function of the readings, not a measurement: kept
  when the reading is lost (the filter predicts), at the prior (0, 0, its σ) before any exchange.

Velocities are in the drone's own yaw frame; yaw is fixed in i2sl, so that is the world frame.
:func:`lost_mask` says which channels a lost reading clears (every consumer sanitises by it).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

RSS, AZ, EL, VALID = 0, 1, 2, 3
CHANNELS = ("rss_dbm", "azimuth_rad", "elevation_rad", "valid")  # the link channels, every radio
MSG_VX, MSG_VY, MSG_YAW_RATE, MSG_HEIGHT = 4, 5, 6, 7  # agent j's message (sensor.messages)
OWN_VX, OWN_VY, OWN_YAW_RATE, OWN_HEIGHT = 8, 9, 10, 11  # follower i's own estimate (sensor.messages)
STATE_CHANNELS = ("msg_vx_mps", "msg_vy_mps", "msg_yaw_rate_radps", "msg_height_m",
                  "own_vx_mps", "own_vy_mps", "own_yaw_rate_radps", "own_height_m")
MESSAGE = slice(MSG_VX, MSG_HEIGHT + 1)
OWN = slice(OWN_VX, OWN_HEIGHT + 1)
EKF_X, EKF_Y, EKF_SIGMA = 12, 13, 14  # the follower's relative EKF on agent j (relative_ekf)
EKF_CHANNELS = ("ekf_x_m", "ekf_y_m", "ekf_sigma_m")
EKF = slice(EKF_X, EKF_SIGMA + 1)


def channel_names(messages: bool, ekf: bool = False) -> tuple[str, ...]:
    """The channels of one reading: the 4 link channels, then with ``messages`` the 8 state channels,
    then with ``ekf`` the 3 relative-EKF channels."""
    if ekf and not messages:
        raise ValueError("the relative-EKF channels need the message channels")
    return (CHANNELS + STATE_CHANNELS if messages else CHANNELS) + (EKF_CHANNELS if ekf else ())


def channel_count(messages: bool, ekf: bool = False) -> int:
    """C, the channels of one reading (4, 12 with ``sensor.messages``, 15 with the relative EKF too)."""
    return len(channel_names(messages, ekf))


WIDTHS = (len(CHANNELS), len(CHANNELS) + len(STATE_CHANNELS), len(CHANNELS) + len(STATE_CHANNELS) + len(EKF_CHANNELS))


def lost_mask(channels: int) -> np.ndarray:
    """(C,) bool, the channels a lost reading clears: the link and message channels, never the own state."""
    if channels not in WIDTHS:
        raise ValueError(f"a reading has {', '.join(map(str, WIDTHS))} channels, not {channels}")
    mask = np.ones(channels, dtype=bool)
    mask[OWN.start:] = False
    return mask


def lost_reading(channels: int, floor_dbm: float) -> np.ndarray:
    """(C,) float32 what a lost reading's cleared channels hold: RSS at the floor, every other 0."""
    out = np.zeros(channels, dtype=np.float32)
    out[RSS] = floor_dbm
    return out


def lose(readings: np.ndarray, lost: np.ndarray, floor_dbm: float) -> np.ndarray:
    """``readings`` (..., C) with the readings where ``lost`` (...) is True cleared (own state kept)."""
    c = readings.shape[-1]
    clear = lost[..., None] & lost_mask(c)
    return np.where(clear, lost_reading(c, floor_dbm).astype(readings.dtype), readings)


def refuse_channels(path: object, trained_messages: bool, trained_ekf: bool = False, got: int | None = None) -> str:
    """The line refusing a model whose reading channels this run's readings do not have (or have more of)."""
    if trained_ekf or got == channel_count(True, True):
        want = channel_count(trained_messages, trained_ekf)
        return (f"{path}: the model reads {want} channels per reading"
                f"{' (sensor.relative_ekf=true: the relative EKF estimates too)' if trained_ekf else ''}; these "
                f"readings have {got if got is not None else 'other'}: fly it with the sensor.messages and "
                "sensor.relative_ekf it was trained with")
    if trained_messages:
        return (f"{path}: the model reads each neighbour's message and its own state (sensor.messages=true, 12 "
                "channels per reading); these readings have only the 4 radio channels (fly a profile with messages, "
                "e.g. sensor=uwb_twr)")
    return (f"{path}: the model reads the 4 radio channels only; these readings carry messages (12 channels): "
            "fly it with sensor.messages=false, or train one under this profile")


@dataclass(frozen=True, slots=True)
class ReadingWindow:
    """What a sensor-only controller may see: each follower's own last H readings.

    Attributes:
        readings: (E, F, H, N, C) float32; [e, i, h, j] is follower i's reading of agent j,
            h = H-1 the newest. j = 0 is the leader; j = i + 1 (the follower itself) is invalid.
            Before H steps have passed the oldest reading is repeated (edge padding).
            With ``ids`` the last axis but one holds 1 + k slots instead of N agents: slot 0 the
            leader, slots 1..k the k strongest other followers of the newest step
            (:func:`strongest`), each slot that agent's own history.
        ids: None (agent-indexed), or (E, F, 1 + k) int64 agent id of each slot (-1: empty slot,
            all its readings lost).

    C is 4, or 12 with ``sensor.messages`` (the module docstring).
    """

    readings: np.ndarray
    ids: np.ndarray | None = None

    @property
    def channels(self) -> int:
        """Channels per reading (C)."""
        return self.readings.shape[-1]

    @property
    def followers(self) -> int:
        """Followers per world (F)."""
        return self.readings.shape[1]

    def leader(self) -> np.ndarray:
        """(E, F, H, C) each follower's readings of the leader."""
        return self.readings[:, :, :, 0, :]

    def neighbours(self) -> np.ndarray:
        """(E, F, H, K, C) each follower's readings of the other followers.

        Agent-indexed: K = F - 1, ascending id. Selected (``ids``): the k slots, strongest first.
        """
        if self.ids is not None:
            return self.readings[:, :, :, 1:, :]
        return self._others(kmajor=False)

    def _others(self, kmajor: bool) -> np.ndarray:
        """Agent-indexed neighbours, (E, F, H, F-1, C), or (E, F, F-1, H, C) with ``kmajor``.

        One ``np.take`` of precomputed flat offsets per world: the same values as
        ``take_along_axis`` with a broadcast index, a tenth of its time (it is called every
        control step of a flight).
        """
        e, f, h, n, c = self.readings.shape
        flat, shape = _neighbour_offsets(f, h, n, c, kmajor)
        return np.take(self.readings.reshape(e, -1), flat, axis=1).reshape(e, *shape)


    def rows(self) -> tuple[np.ndarray, np.ndarray]:
        """One row per follower: ((E F, H, C) leader readings, (E F, K, H, C) neighbour readings),
        float32, the neighbours as :meth:`neighbours` orders them (what an exported runner reads)."""
        e, f, h, _, c = self.readings.shape
        lead = np.ascontiguousarray(self.leader(), dtype=np.float32).reshape(e * f, h, c)
        # (E, F, K, H, C): gathered in this order where agent-indexed (no transpose copy)
        nb = np.moveaxis(self.neighbours(), 2, 3) if self.ids is not None else self._others(kmajor=True)
        return lead, np.ascontiguousarray(nb, dtype=np.float32).reshape(e * f, nb.shape[2], h, c)

    def slots(self) -> np.ndarray:
        """(E F, 1 + K, H, C) float32, one row per follower: slot 0 its leader readings, slots 1..K its
        neighbours as :meth:`rows` gives them (the layout of the C export, the MCU and ``i2sl.env``)."""
        lead, nb = self.rows()
        return np.concatenate([lead[:, None], nb], axis=1)


@functools.lru_cache(maxsize=32)
def _neighbour_offsets(f: int, h: int, n: int, c: int, kmajor: bool) -> tuple[np.ndarray, tuple[int, ...]]:
    """Flat offsets into one world's (F, H, N, C) readings of each follower's F-1 other followers, in
    (F, H, F-1, C) order or (F, F-1, H, C) with ``kmajor``, and that shape: computed once per shape
    (a flight asks for the same one every control step). The array is read-only: it is shared."""
    idx = neighbour_index(f)[:, None, :, None]  # (F, 1, F-1, 1) agent ids
    follower = np.arange(f)[:, None, None, None]  # (F, 1, 1, 1)
    state = np.arange(h)[None, :, None, None]  # (1, H, 1, 1)
    flat = ((follower * h + state) * n + idx) * c + np.arange(c)  # (F, H, F-1, C)
    if kmajor:
        flat = flat.transpose(0, 2, 1, 3)  # (F, F-1, H, C)
    out = np.ascontiguousarray(flat).reshape(-1)
    out.flags.writeable = False
    return out, flat.shape


def neighbour_index(followers: int) -> np.ndarray:
    """(F, F-1) agent ids of the other followers of each follower, in ascending id order."""
    ids = np.arange(1, followers + 1)
    full = np.broadcast_to(ids, (followers, followers))
    keep = ~np.eye(followers, dtype=bool)
    return full[keep].reshape(followers, followers - 1)


def strongest(readings: np.ndarray, k: int, ids: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The k strongest valid readings of other followers, per follower: a receiver's limit.

    Candidates are the valid readings of followers (the leader, read on its own, and a follower's
    own entry are never candidates). They are ranked by RSS, strongest first; ties by azimuth, then
    elevation (smallest first), i.e. by the reading itself and never by an agent's id or slot, so
    permuting the agents permutes the selection and leaves the selected readings unchanged.

    Args:
        readings: (E, F, L, C) one step's readings; slot l holds agent l (``ids`` None), or agent
            ``ids[e, i, l]``.
        k: readings kept per follower (>= 1).
        ids: (E, F, L) int agent id of each slot, -1 for an empty slot; None when slot = agent id.

    Returns:
        slot (E, F, k) int64 index into L of each kept reading, strongest first (0 where none),
        and ok (E, F, k) bool, False past the last valid candidate.
    """
    if k < 1:
        raise ValueError(f"k={k}: must be >= 1")
    e, f, n, _ = readings.shape
    if ids is None:
        ids = np.broadcast_to(np.arange(n), (e, f, n))
    own = np.arange(1, f + 1)[None, :, None]
    cand = (readings[..., VALID] > 0.5) & (ids > 0) & (ids != own) & np.isfinite(readings).all(axis=-1)
    rss = np.where(cand, -readings[..., RSS].astype(np.float64), np.inf)  # ascending: strongest first
    az = np.where(cand, readings[..., AZ], np.inf)
    el = np.where(cand, readings[..., EL], np.inf)
    order = np.lexsort((el, az, rss), axis=-1)[..., :k]  # (E, F, min(k, L))
    ok = np.take_along_axis(cand, order, axis=-1)
    if order.shape[-1] < k:  # fewer slots than k: pad with empty ones
        pad = k - order.shape[-1]
        order = np.concatenate([order, np.zeros((e, f, pad), dtype=order.dtype)], axis=-1)
        ok = np.concatenate([ok, np.zeros((e, f, pad), dtype=bool)], axis=-1)
    return np.where(ok, order, 0).astype(np.int64), ok
