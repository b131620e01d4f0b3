"""Feature layout of the learned controller: how raw readings become network inputs (torch).

Raw reading channels (i2sl.contracts.readings): rss_dbm, azimuth [rad], elevation [rad], valid,
and with ``messages`` the 8 message and own-state channels after them.
Encodings:
- ``raw`` (the paper): [rss, azimuth, elevation, valid] (+ the 8, as they are);
- ``sincos``: [rss, cos az, sin az, elevation, valid] (+ the 8) (no jump at azimuth 0 / 2 pi).
Every encoded channel is then standardised with statistics fitted on the training part.
Non-finite inputs are treated as lost readings, so a corrupted reading can never reach a weight;
a lost reading keeps its own-state channels (the follower knows itself), non-finite ones read 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from i2sl.contracts.readings import (
    AZ,
    EKF_CHANNELS,
    EL,
    OWN,
    RSS,
    STATE_CHANNELS,
    VALID,
    channel_count,
)

ENCODED_CHANNELS = {"raw": 4, "sincos": 5}  # encoded link channels
STATE = len(STATE_CHANNELS)  # the message and own-state channels, when present
OWN_FIRST = OWN.start  # raw index of the first own-state channel


@dataclass(frozen=True)
class FeatureLayout:
    """What a checkpoint expects as input (saved with it, checked on load).

    Attributes:
        encoding: "raw" or "sincos".
        history: states per window H.
        followers: swarm size F the model was trained for.
        floor_dbm: RSS written for lost readings (the sensitivity) [dBm].
        messages: readings carry the 8 message and own-state channels (``sensor.messages``).
        ekf: readings carry the relative filter's 3 channels (``sensor.relative_ekf``), from the
            filter ``relative_filter`` (``sensor.relative_filter``).
    """

    encoding: str
    history: int
    followers: int
    floor_dbm: float
    messages: bool = False
    ekf: bool = False
    relative_filter: str = "ekf"  # with ekf: the filter behind channels 12..14 (sensor.relative_filter)

    @property
    def channels(self) -> int:
        """Encoded channels per reading."""
        return (ENCODED_CHANNELS[self.encoding] + (STATE if self.messages else 0)
                + (len(EKF_CHANNELS) if self.ekf else 0))

    @property
    def channel_filter(self) -> str | None:
        """The relative filter behind channels 12..14 that the model reads, None when it reads none."""
        return self.relative_filter if self.ekf else None

    @property
    def raw_channels(self) -> int:
        """Raw channels per reading (4, 12 with messages, 15 with the relative EKF)."""
        return channel_count(self.messages, self.ekf)

    @property
    def valid_index(self) -> int:
        """Index of the valid flag among the encoded channels."""
        return ENCODED_CHANNELS[self.encoding] - 1

    def to_dict(self) -> dict:
        out = {"encoding": self.encoding, "history": self.history, "followers": self.followers,
               "floor_dbm": self.floor_dbm}
        if self.messages:  # absent from the files of models without messages (their bytes unchanged)
            out["messages"] = True
        if self.ekf:
            out["ekf"] = True
            out["relative_filter"] = self.relative_filter  # older files lack it: they were all ekf's
        return out


def sanitize(readings: torch.Tensor, floor_dbm: float, received: torch.Tensor | None = None) -> torch.Tensor:
    """Readings (..., 4 or 12) with every non-finite or invalid reading set to the lost value.

    The link and message channels decide (a non-finite one loses the reading); the own-state
    channels survive a lost reading, a non-finite one reads 0. ``received`` is
    :func:`received_mask` of ``readings`` where the caller has it already.
    """
    link = readings[..., :OWN_FIRST]
    ok = (received_mask(readings) if received is None else received)[..., None]
    lost = torch.zeros_like(link)
    lost[..., RSS] = floor_dbm
    kept = torch.where(ok, torch.nan_to_num(link), lost)
    if readings.shape[-1] <= OWN_FIRST:
        return kept
    own = readings[..., OWN_FIRST:]
    return torch.cat([kept, torch.where(torch.isfinite(own), own, torch.zeros_like(own))], dim=-1)


def received_mask(readings: torch.Tensor) -> torch.Tensor:
    """(...) bool, readings (..., 4 or 12) that arrived: valid, with finite link and message channels."""
    return (readings[..., VALID] > 0.5) & torch.isfinite(readings[..., :OWN_FIRST]).all(-1)


def encode(readings: torch.Tensor, layout: FeatureLayout, received: torch.Tensor | None = None) -> torch.Tensor:
    """Encode readings (..., 4 or 12) into (..., C) (not yet standardised); ``received`` as in :func:`sanitize`."""
    r = sanitize(readings, layout.floor_dbm, received)
    if layout.encoding == "raw":
        return r
    az = r[..., AZ]
    enc = torch.stack([r[..., RSS], torch.cos(az), torch.sin(az), r[..., EL], r[..., VALID]], dim=-1)
    return torch.cat([enc, r[..., 4:]], dim=-1) if r.shape[-1] > 4 else enc
