"""The vertical mirror of training windows (``trainer.mirror_z``), torch.

The experts' labels have no floor and no preferred vertical direction: mirror every height of a
follower's surroundings about one altitude c (its own and each sender's, and the elevation of a
radio with angles) and the label's vertical part changes sign, its horizontal part does not. The
range, the RSS, the horizontal velocities and the relative filter's horizontal estimate are the same
in the mirror (the filter projects the range with |dz|). So each mirrored window is an expert sample
too, and training on both halves makes the network's vertical response odd in the heights: no
common drift up or down that the labels do not hold.

The loss is unchanged by flipping the labels' z and the network's z together (a reflection keeps
norms and dot products), so a mirrored row flips the network's vertical outputs instead of its labels
(:func:`flip_z`), and the risk-averse shortfalls read the labels as they are.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from i2sl.policy.features import ENCODED_CHANNELS


@dataclass(frozen=True)
class ZMirror:
    """How the standardised channels of one reading mirror: x' = offset - x where selected.

    Attributes:
        offset: (C,) the standardised value the mirror maps 0 to, per channel.
        always: (C,) bool, mirrored in every reading (the follower's own height).
        received: (C,) bool, mirrored in received readings only (the sender's height and the
            elevation; a lost reading holds the lost value there, which stays).
        valid: index of the valid flag (0/1 in standardised inputs too).
    """

    offset: torch.Tensor
    always: torch.Tensor
    received: torch.Tensor
    valid: int


def z_mirror(mean: torch.Tensor, std: torch.Tensor, encoding: str, messages: bool) -> ZMirror:
    """The mirror about the mean own height of the training inputs (``mean``, ``std``: (C,) the
    network's standardisation). Without the message channels only the elevation mirrors."""
    c = mean.shape[0]
    valid = ENCODED_CHANNELS[encoding] - 1
    elevation = valid - 1  # raw: rss, az, el, valid; sincos: rss, cos, sin, el, valid
    always = torch.zeros(c, dtype=torch.bool)
    received = torch.zeros(c, dtype=torch.bool)
    offset = torch.zeros(c)
    received[elevation] = True
    offset[elevation] = -2.0 * mean[elevation] / std[elevation]  # el' = -el
    if messages:  # the 8 state channels follow the valid flag: sender vx, vy, yaw rate, height, then own
        sent, own = valid + 4, valid + 8
        centre = mean[own]  # c: the mean own height [m]
        always[own], received[sent] = True, True
        offset[own] = 2.0 * (centre - mean[own]) / std[own]  # h' = 2 c - h
        offset[sent] = 2.0 * (centre - mean[sent]) / std[sent]
    return ZMirror(offset=offset, always=always, received=received, valid=valid)


def mirror_windows(x: torch.Tensor, flip: torch.Tensor, m: ZMirror) -> torch.Tensor:
    """Standardised windows ``x`` (..., B, H, C) with the rows ``flip`` (B,) bool mirrored."""
    rec = x[..., m.valid:m.valid + 1] > 0.5  # (..., B, H, 1)
    chans = m.always.to(x.device) | (m.received.to(x.device) & rec)  # (..., B, H, C)
    mask = chans & flip.view(-1, 1, 1)
    return torch.where(mask, m.offset.to(x.device, x.dtype) - x, x)


def flip_z(y: torch.Tensor, flip: torch.Tensor) -> torch.Tensor:
    """Vectors ``y`` (B, 3) with z negated in the rows ``flip`` (B,) bool."""
    return torch.cat([y[:, :2], torch.where(flip[:, None], -y[:, 2:], y[:, 2:])], dim=-1)
