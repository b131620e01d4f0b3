"""Distillation targets: a teacher network's F1 and F2 outputs on every sample's window (torch).

DAgger against a learned teacher (Ross et al. 2011, with the teacher as the expert): the student
is fitted to what the teacher would command on the states in its training data, including the
states the student itself visits; the training machinery is :func:`i2sl.policy.train.train_model`
with the labels replaced.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import torch

from i2sl.policy.models import I2SLNet
from i2sl.policy.train import TrainingData
from i2sl.policy.windows import window_index


@torch.inference_mode()
def teacher_labels(net: I2SLNet, data: TrainingData, batch: int = 16384) -> tuple[np.ndarray, np.ndarray]:
    """(migration (R, 3), reynolds (R, 3)) float32 [m/s]: the teacher's F1 and F2 on each row's window.

    Args:
        net: the teacher.
        data: rows sorted by track and step (windows never cross tracks, as in training).
        batch: rows per forward pass.
    """
    net.eval()
    widx = torch.from_numpy(window_index(data.iteration, data.episode, data.agent, data.step, net.layout.history))
    lead = torch.from_numpy(np.ascontiguousarray(data.leader, dtype=np.float32))
    nb = torch.from_numpy(np.ascontiguousarray(data.neighbours, dtype=np.float32))
    mig = np.empty((len(data), 3), np.float32)
    rey = np.empty((len(data), 3), np.float32)
    for a in range(0, len(data), batch):
        w = widx[a:a + batch]  # (B, H) row indices of each window
        n = nb[w].transpose(1, 2)  # (B, K, H, C)
        m, r = net(lead[w], n)
        mig[a:a + batch], rey[a:a + batch] = m.numpy(), r.numpy()
    return mig, rey


def relabel(data: TrainingData, migration: np.ndarray, reynolds: np.ndarray) -> TrainingData:
    """``data`` with its labels replaced (rows unchanged)."""
    return dataclasses.replace(data, label_migration=migration, label_reynolds=reynolds, label_reynolds_sum=None)


def concat(a: TrainingData, b: TrainingData) -> TrainingData:
    """The rows of ``a`` then ``b`` (tracks must not overlap: give ``b`` its own iteration keys)."""
    def join(x: np.ndarray | None, y: np.ndarray | None) -> np.ndarray | None:
        return None if x is None or y is None else np.concatenate([x, y])  # an optional label both must carry

    return TrainingData(**{f.name: join(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(TrainingData)})
