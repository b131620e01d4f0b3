"""The learned controller a* = F1 + F2 (eq. 13), bounded to vmax, behind the readings interface."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from i2sl.contracts.controllers import ReadingsController
from i2sl.contracts.readings import ReadingWindow, refuse_channels
from i2sl.errors import UserError
from i2sl.policy.checkpoint import load_checkpoint
from i2sl.policy.models import I2SLNet


class LearnedController(ReadingsController):
    """One batched forward pass for all followers of all worlds; each row sees only its own readings."""

    name = "learned"

    def __init__(self, net: I2SLNet, vmax_ms: float, kind: str = "set", path: str = "") -> None:
        self.net = net.eval()
        self.vmax = vmax_ms
        self.history = net.layout.history
        self.kind = kind  # model.name it was trained with ("paper": a fixed swarm size)
        self.followers = net.layout.followers  # the swarm size it was trained for
        self.floor_dbm = net.layout.floor_dbm  # the sensor sensitivity it was trained with [dBm]
        self.messages = net.layout.messages  # it reads the message and own-state channels
        self.relative_filter = net.layout.channel_filter  # and that relative filter's channels (None: none)
        self.path = path  # where it was loaded from (named in a refusal)

    @torch.inference_mode()
    def heads(self, window: ReadingWindow) -> tuple[torch.Tensor, torch.Tensor]:
        """F1's and F2's outputs (E F, 3) each [m/s], unbounded: the two parts of the command."""
        e, f, h, _, c = window.readings.shape  # (E, F, H, N, C)
        if h != self.history:
            raise ValueError(f"reading window has {h} states, the model needs {self.history}")
        if c != self.net.layout.raw_channels:
            raise UserError(refuse_channels(self.path or "the learned model", self.messages, self.net.layout.ekf, c))
        lead, nb = window.rows()  # (E F, H, C), (E F, K, H, C): the other followers, or the k strongest
        return self.net(torch.from_numpy(lead), torch.from_numpy(nb))

    @torch.inference_mode()
    def command(self, window: ReadingWindow) -> np.ndarray:
        """(E, F, 3) setpoints [m/s], finite and bounded by vmax whatever the readings hold."""
        e, f = window.readings.shape[:2]
        return self.bound(*self.heads(window)).reshape(e, f, 3)

    def bound(self, mig: torch.Tensor, rey: torch.Tensor) -> np.ndarray:
        """(B, 3) float64 setpoints [m/s] of the heads' outputs (B, 3) each: their sum, finite, within vmax."""
        a = torch.nan_to_num(mig + rey, nan=0.0, posinf=0.0, neginf=0.0)
        norm = a.norm(dim=-1, keepdim=True)
        a = a * torch.clamp(self.vmax / norm.clamp(min=1e-12), max=1.0)
        return a.double().numpy()


def load_learned_controller(path: str | Path, vmax_ms: float) -> LearnedController:
    """The learned controller of the checkpoint ``path``, with what it was trained for.

    Whether it may fly a given swarm is asked by the caller (:func:`i2sl.artefacts.fit.refuse_unfit`
    with :attr:`LearnedController.kind`, ``followers`` and ``floor_dbm``).
    """
    net, model_cfg, _ = load_checkpoint(Path(path))
    return LearnedController(net, vmax_ms, kind=model_cfg.name, path=str(path))
