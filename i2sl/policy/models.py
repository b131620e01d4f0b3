"""F1 and F2 (paper §3.3-3.4, eq. 11-13) as torch modules."""

from __future__ import annotations

import torch
from torch import nn

from i2sl.policy.config import ModelConfig
from i2sl.policy.features import FeatureLayout, encode, received_mask

_ACT = {"sigmoid": nn.Sigmoid, "relu": nn.ReLU, "tanh": nn.Tanh, "silu": nn.SiLU}


def mlp(inputs: int, cfg: ModelConfig, outputs: int = 3, dropout: float = 0.0) -> nn.Sequential:
    """``layers`` hidden layers of ``hidden`` units, Glorot-initialised, dropout on the input."""
    mods: list[nn.Module] = [nn.Dropout(dropout)] if dropout > 0 else []
    width = inputs
    for _ in range(cfg.layers):
        mods += [nn.Linear(width, cfg.hidden), _ACT[cfg.activation]()]
        width = cfg.hidden
    mods.append(nn.Linear(width, outputs))
    for m in mods:
        if isinstance(m, nn.Linear):
            nn.init.xavier_uniform_(m.weight)  # Glorot (paper §4.4)
            nn.init.zeros_(m.bias)
    return nn.Sequential(*mods)


class I2SLNet(nn.Module):
    """a* = F1(leader window) + F2(neighbour windows), with the input standardisation inside.

    Shapes: ``leader`` (B, H, 4) raw readings of the leader; ``neighbours`` (B, K, H, 4) raw readings
    of the K other followers (ascending id). ``paper`` needs K = F - 1 of the training swarm;
    ``set`` works for any K: one per-neighbour network shared by all, its outputs pooled over
    the received neighbours by ``model.pooling``: ``mean`` (as eq. 2-3 divide by |N_i|), ``sum``
    (repulsion that does not fade with |N_i|, as ``reynolds_safe``), or ``mean+sum`` (the net
    gives 6 values per neighbour, the mean of the first 3 plus the sum of the last 3). ``split``
    flies as ``mean+sum``, but each part is trained on its own label (the expert's mean and sum
    terms, ``label_reynolds_sum``), so data of one swarm size already fixes which part is which.
    """

    def __init__(self, cfg: ModelConfig, layout: FeatureLayout) -> None:
        super().__init__()
        self.kind = cfg.name
        self.received_rule = cfg.received  # "newest" or "window" (ModelConfig.received)
        self.pooling = cfg.pooling
        self.layout = layout
        c, h, k = layout.channels, layout.history, layout.followers - 1
        self.register_buffer("mean", torch.zeros(c))
        self.register_buffer("std", torch.ones(c))
        drop = cfg.dropout if cfg.name == "paper" else 0.0
        self.f1 = mlp(h * c, cfg, dropout=drop)
        per = 6 if cfg.pooling in ("mean+sum", "split") else 3
        self.f2 = mlp(h * c * k, cfg, dropout=drop) if cfg.name == "paper" else mlp(h * c, cfg, per, dropout=drop)

    def set_normalisation(self, mean: torch.Tensor, std: torch.Tensor) -> None:
        """Per-channel statistics of the encoded training inputs."""
        self.mean.copy_(mean)
        self.std.copy_(torch.clamp(std, min=1e-6))

    def normalise(self, raw: torch.Tensor) -> torch.Tensor:
        """Encoded, standardised inputs (..., C) of raw readings (..., 4 or 12)."""
        return self.standardise(encode(raw, self.layout))

    def standardise(self, encoded: torch.Tensor, inplace: bool = False) -> torch.Tensor:
        """Standardised inputs (..., C) of already encoded ones (..., C); ``inplace`` overwrites
        ``encoded`` with them (the same values, no second copy of a large tensor)."""
        if inplace:
            return encoded.sub_(self.mean).div_(self.std)
        return (encoded - self.mean) / self.std

    def received(self, neighbours: torch.Tensor) -> torch.Tensor:
        """(B, K) bool, the neighbour joins F2's mean: its newest reading (``received=newest``) or any
        reading of its window (``received=window``) arrived valid and finite; neighbours (B, K, H, 4)."""
        ok = received_mask(neighbours)  # (B, K, H)
        return ok.any(-1) if self.received_rule == "window" else ok[..., -1]

    def window_received(self, got: torch.Tensor, w: torch.Tensor, rows: torch.Tensor) -> torch.Tensor:
        """:meth:`received` in the training loop's layout: got (K, R) per row, w (B, H) window rows,
        rows (B,) the windows' own rows; returns (K, B)."""
        if self.received_rule == "window":  # index_select: whole-row copies, as got[:, w].any(-1)
            return got.index_select(1, w.reshape(-1)).view(got.shape[0], *w.shape).any(-1)
        return got.index_select(1, rows)

    def pool(self, per: torch.Tensor, got: torch.Tensor, dim: int) -> torch.Tensor:
        """Pool per-neighbour outputs ``per`` (..., 3 or 6) over axis ``dim`` of ``got`` (bool, received)."""
        g = got.to(per.dtype)
        s = per * g[..., None]
        if self.pooling == "sum":
            return s.sum(dim=dim)
        mean = s.sum(dim=dim) / g.sum(dim=dim).clamp(min=1)[..., None]  # over received neighbours
        if self.pooling == "mean":
            return mean
        # not pool_parts: its sum over the sliced outputs rounds differently, and flights are chaotic
        return mean[..., :3] + s[..., 3:].sum(dim=dim)

    def pool_parts(self, per: torch.Tensor, got: torch.Tensor, dim: int) -> tuple[torch.Tensor, torch.Tensor]:
        """``split``/``mean+sum``: (mean of the first 3 outputs, sum of the last 3), each (..., 3)."""
        g = got.to(per.dtype)
        s = per * g[..., None]
        mean = s[..., :3].sum(dim=dim) / g.sum(dim=dim).clamp(min=1)[..., None]
        return mean, s[..., 3:].sum(dim=dim)

    def heads(self, leader: torch.Tensor, neighbours: torch.Tensor, got: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """F1 and F2 on standardised inputs: leader (B, H, C), neighbours (B, K, H, C), got (B, K)."""
        b = leader.shape[0]
        mig = self.f1(leader.reshape(b, -1))
        if self.kind == "paper":
            rey = self.f2(neighbours.transpose(1, 2).reshape(b, -1))  # concatenation, time-major (H, K, C)
        else:
            per = self.f2(neighbours.reshape(b, neighbours.shape[1], -1))  # (B, K, 3|6) one shared net per neighbour
            rey = self.pool(per, got, dim=1)
        return mig, rey

    def heads_kmajor(self, leader: torch.Tensor, neighbours_k: torch.Tensor,
                     got_k: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """:meth:`heads` with the neighbours first: neighbours_k (K, B, H, C), got_k (K, B).

        The training loop gathers windows straight into this layout (one contiguous gather per
        batch, no transpose copy); the result equals ``heads`` on the transposed inputs.
        """
        if self.kind == "paper":
            return self.heads(leader, neighbours_k.transpose(0, 1), got_k.transpose(0, 1))
        mig, per = self._set_kmajor(leader, neighbours_k)
        return mig, self.pool(per, got_k, dim=0)

    def split_heads_kmajor(self, leader: torch.Tensor, neighbours_k: torch.Tensor,
                           got_k: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """:meth:`heads_kmajor` of a ``split`` net with F2's parts apart: (migration, mean part, sum part)."""
        mig, per = self._set_kmajor(leader, neighbours_k)
        return (mig, *self.pool_parts(per, got_k, dim=0))

    def _set_kmajor(self, leader: torch.Tensor, neighbours_k: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """F1 (B, 3) and the set F2's unpooled per-neighbour outputs (K, B, 3|6), neighbours first."""
        b, k = leader.shape[0], neighbours_k.shape[0]
        return self.f1(leader.reshape(b, -1)), self.f2(neighbours_k.reshape(k * b, -1)).reshape(k, b, -1)

    def forward(self, leader: torch.Tensor, neighbours: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(migration (B, 3), reynolds (B, 3)) velocities [m/s] from raw readings."""
        return self.heads(self.normalise(leader), self.normalise(neighbours), self.received(neighbours))
