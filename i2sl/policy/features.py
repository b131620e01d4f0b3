"""Feature layout of the learned controller: how raw readings become network inputs (torch).

Raw reading channels (i2sl.contracts.readings): rss_dbm, azimuth [rad], elevation [rad], valid.
Encodings:
- ``raw`` (the paper): [rss, azimuth, elevation, valid];
- ``sincos``: [rss, cos az, sin az, elevation, valid] (no jump at azimuth 0 / 2 pi).
Every encoded channel is then standardised with statistics fitted on the training part.
Non-finite inputs are treated as lost readings, so a corrupted reading can never reach a weight.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

RSS, AZ, EL, VALID = 0, 1, 2, 3
ENCODED_CHANNELS = {"raw": 4, "sincos": 5}


@dataclass(frozen=True)
class FeatureLayout:
    """What a checkpoint expects as input (saved with it, checked on load).

    Attributes:
        encoding: "raw" or "sincos".
        history: states per window H.
        followers: swarm size F the model was trained for.
        floor_dbm: RSS written for lost readings (the sensitivity) [dBm].
    """

    encoding: str
    history: int
    followers: int
    floor_dbm: float

    @property
    def channels(self) -> int:
        """Encoded channels per reading."""
        return ENCODED_CHANNELS[self.encoding]

    def to_dict(self) -> dict:
        return {"encoding": self.encoding, "history": self.history, "followers": self.followers,
                "floor_dbm": self.floor_dbm}


def sanitize(readings: torch.Tensor, floor_dbm: float) -> torch.Tensor:
    """Readings (..., 4) with every non-finite or invalid reading set to the lost value."""
    finite = torch.isfinite(readings).all(dim=-1, keepdim=True)
    ok = finite & (readings[..., VALID:VALID + 1] > 0.5)
    lost = torch.zeros_like(readings)
    lost[..., RSS] = floor_dbm
    return torch.where(ok, torch.nan_to_num(readings), lost)


def encode(readings: torch.Tensor, layout: FeatureLayout) -> torch.Tensor:
    """Encode readings (..., 4) into (..., C) (not yet standardised)."""
    r = sanitize(readings, layout.floor_dbm)
    if layout.encoding == "raw":
        return r
    az = r[..., AZ]
    return torch.stack([r[..., RSS], torch.cos(az), torch.sin(az), r[..., EL], r[..., VALID]], dim=-1)
