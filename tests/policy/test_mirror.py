"""trainer.mirror_z: each training window or its vertical mirror (i2sl.policy.augment)."""

from __future__ import annotations

import numpy as np
import torch

from i2sl.contracts.readings import MSG_HEIGHT, OWN_HEIGHT, VALID
from i2sl.policy.augment import flip_z, mirror_windows, z_mirror
from i2sl.policy.config import ModelConfig, TrainerConfig
from i2sl.policy.features import FeatureLayout, encode
from i2sl.policy.models import I2SLNet
from i2sl.policy.train import TrainingData, train_model

FLOOR = -90.0


def readings(rows: int, k: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Leader (R, 12) and neighbour (R, K, 12) readings with messages: heights 1.0 +- 0.2 m, a tenth lost."""
    rng = np.random.default_rng(seed)
    x = np.zeros((rows, k + 1, 12), np.float32)
    x[..., 0] = rng.uniform(-80, -40, x.shape[:2])
    x[..., VALID] = rng.random(x.shape[:2]) > 0.1
    x[..., 4:6] = rng.normal(0, 0.2, (*x.shape[:2], 2))
    x[..., MSG_HEIGHT] = rng.uniform(0.8, 1.2, x.shape[:2])
    x[..., OWN_HEIGHT] = rng.uniform(0.8, 1.2, (rows, 1))
    lost = x[..., VALID] < 0.5
    x[..., 0] = np.where(lost, FLOOR, x[..., 0])
    x[..., 4:8] = np.where(lost[..., None], 0.0, x[..., 4:8])  # a lost reading's message reads 0
    return x[:, 0], x[:, 1:]


def net_for(lead: np.ndarray, nb: np.ndarray) -> I2SLNet:
    layout = FeatureLayout(encoding="raw", history=1, followers=nb.shape[1] + 1, floor_dbm=FLOOR, messages=True)
    net = I2SLNet(ModelConfig(name="set", history=1, hidden=8, layers=1, activation="silu", dropout=0.0,
                              angle_encoding="raw", pooling="split"), layout)
    enc = encode(torch.from_numpy(np.concatenate([lead, nb.reshape(-1, 12)])), layout)
    net.set_normalisation(enc.mean(0), enc.std(0))
    net.mean[3], net.std[3] = 0.0, 1.0  # the valid flag stays 0/1, as fit_normalisation leaves it
    return net


def test_mirror_maps_heights_about_the_mean_own_height_and_keeps_lost_readings() -> None:
    lead, nb = readings(400, 3, seed=1)
    net = net_for(lead, nb)
    m = z_mirror(net.mean, net.std, "raw", messages=True)
    x = net.normalise(torch.from_numpy(nb)).reshape(-1, 1, 12)  # every reading a window (B, H=1, C)
    flip = torch.ones(len(x), dtype=torch.bool)
    y = mirror_windows(x, flip, m)
    raw = y * net.std + net.mean
    c = float(net.mean[OWN_HEIGHT])
    flat = nb.reshape(-1, 12)
    np.testing.assert_allclose(raw[:, 0, OWN_HEIGHT].numpy(), 2 * c - flat[:, OWN_HEIGHT], atol=1e-5)
    got = flat[:, VALID] > 0.5
    np.testing.assert_allclose(raw[got, 0, MSG_HEIGHT].numpy(), 2 * c - flat[got, MSG_HEIGHT], atol=1e-5)
    np.testing.assert_array_equal(y[~torch.from_numpy(got), 0, MSG_HEIGHT].numpy(),
                                  x[~torch.from_numpy(got), 0, MSG_HEIGHT].numpy())  # lost: the lost value stays
    others = [i for i in range(12) if i not in (MSG_HEIGHT, OWN_HEIGHT, 2)]
    np.testing.assert_array_equal(y[..., others].numpy(), x[..., others].numpy())
    np.testing.assert_allclose(mirror_windows(y, flip, m).numpy(), x.numpy(), atol=1e-5)  # twice: itself
    keep = torch.zeros(len(x), dtype=torch.bool)
    np.testing.assert_array_equal(mirror_windows(x, keep, m).numpy(), x.numpy())
    v = torch.tensor([[1.0, 2.0, 3.0], [1.0, 2.0, 3.0]])
    np.testing.assert_array_equal(flip_z(v, torch.tensor([True, False])).numpy(), [[1, 2, -3], [1, 2, 3]])


def test_mirror_z_removes_a_vertical_drift_the_heights_cannot_explain() -> None:
    """Every label descends at 0.1 m/s whatever the heights (symmetric about 1 m): the plain fit
    descends, the mirrored one has no vertical drift."""
    rows, k = 3000, 3
    lead, nb = readings(rows, k, seed=2)
    label = np.zeros((rows, 3), np.float32)
    label[:, 0], label[:, 2] = 0.3, -0.1
    data = TrainingData(iteration=np.ones(rows, np.int16), episode=np.arange(rows) // 50,
                        agent=np.ones(rows, np.int16), step=(np.arange(rows) % 50).astype(np.int32), leader=lead,
                        neighbours=nb, label_migration=label, label_reynolds=np.zeros((rows, 3), np.float32),
                        label_reynolds_sum=np.zeros((rows, 3), np.float32))
    model = ModelConfig(name="set", history=1, hidden=16, layers=1, activation="silu", dropout=0.0,
                        angle_encoding="raw", pooling="split")
    layout = FeatureLayout(encoding="raw", history=1, followers=k + 1, floor_dbm=FLOOR, messages=True)
    out = {}
    for mirror in (False, True):
        trainer = TrainerConfig(lr=3e-3, batch_size=64, max_epochs=6, patience=6, threads=1, mirror_z=mirror)
        net = train_model(data, model, trainer, layout, seed=0).net
        with torch.no_grad():
            f1, _ = net(torch.from_numpy(lead)[:, None], torch.from_numpy(nb)[:, :, None])
        out[mirror] = (float(f1[:, 2].mean()), float(f1[:, 0].mean()))
    assert abs(out[False][0] + 0.1) < 0.03
    assert abs(out[True][0]) < 0.03
    assert abs(out[True][1] - 0.3) < 0.03  # the horizontal is fitted as before
