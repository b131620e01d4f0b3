"""The learned network on 12-channel readings: sanitising and standardising the state channels."""

from __future__ import annotations

import numpy as np
import torch

from i2sl.policy.config import ModelConfig
from i2sl.policy.features import FeatureLayout, encode
from i2sl.policy.models import I2SLNet
from i2sl.policy.train import fit_normalisation


def _readings(rows: int = 700, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    r = np.zeros((rows, 12), np.float32)
    r[:, 0] = rng.uniform(-30, -5, rows)
    r[:, 3] = np.arange(rows) % 7 != 0  # one in seven lost
    ok = r[:, 3] > 0
    r[ok, 4:6] = rng.normal(0, 0.2, (ok.sum(), 2))
    r[ok, 7] = 1.0 + 0.003 * rng.standard_normal(ok.sum())  # the sender's height: 1 m, millimetres of spread
    r[:, 0] = np.where(ok, r[:, 0], -105.0)
    r[:, 8:10] = rng.normal(0, 0.2, (rows, 2))
    r[:, 11] = 1.0 + 0.003 * rng.standard_normal(rows)
    return r


def test_a_lost_message_standardises_within_a_few_deviations() -> None:
    layout = FeatureLayout(encoding="raw", history=5, followers=3, floor_dbm=-105.0, messages=True)
    net = I2SLNet(ModelConfig(), layout)
    r = torch.from_numpy(_readings())
    fit_normalisation(net, r, r[:, None, :].repeat(1, 2, 1))
    z = net.normalise(r)
    assert torch.isfinite(z).all() and z[:, 4:].abs().max() < 10  # received only, a lost height would sit ~300 sigma out


def test_a_lost_or_broken_reading_keeps_its_own_state() -> None:
    layout = FeatureLayout(encoding="sincos", history=5, followers=3, floor_dbm=-105.0, messages=True)
    r = torch.from_numpy(_readings(14))
    r[1, 2] = float("nan")  # a corrupted link channel loses the reading, never the follower's own state
    r[2, 10] = float("inf")  # a corrupted own value reads 0
    e = encode(r, layout)  # (R, 13): rss, cos, sin, el, valid, then the 8
    assert e.shape[-1] == 13
    assert e[1, 4] == 0 and e[1, 0] == -105.0 and not e[1, 5:9].any()
    assert torch.equal(e[1, 9:], r[1, 8:]) and torch.equal(e[0, 9:], r[0, 8:])
    assert e[2, 11] == 0 and e[2, 9] == r[2, 8]
