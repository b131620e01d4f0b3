"""model.pooling=split: F2's mean part and sum part each fitted to its own label, so data of one
swarm size already fixes which part is which (docs/generalisation.md#any-swarm-size-i2sl-generalize)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from i2sl.errors import ConfigError
from i2sl.flocking.config import FlockingConfig, ReynoldsSafeParams
from i2sl.flocking.experts import expert_command
from i2sl.policy.config import ModelConfig, TrainerConfig
from i2sl.policy.features import FeatureLayout
from i2sl.policy.models import I2SLNet
from i2sl.policy.train import TrainingData, train_model

FLOOR = -105.0


def synthetic(rows: int, k: int, seed: int) -> tuple[TrainingData, np.ndarray, np.ndarray]:
    """Rows of k neighbours whose F2 label is sum_j h(reading_j) + mean_j g(reading_j).

    h: (rss + 65) / 25 along x (a term that adds up over neighbours, like a separation);
    g: (cos az, sin az) in y, z (a term averaged over them, like a cohesion).
    """
    rng = np.random.default_rng(seed)
    nb = np.zeros((rows, k, 4), np.float32)
    nb[..., 0] = rng.uniform(-90, -40, (rows, k))
    nb[..., 1] = rng.uniform(0, 2 * np.pi, (rows, k))
    nb[..., 2] = rng.uniform(-0.2, 0.2, (rows, k))
    nb[..., 3] = 1.0
    h = np.zeros((rows, k, 3))
    h[..., 0] = (nb[..., 0] + 65) / 25
    g = np.zeros((rows, k, 3))
    g[..., 1], g[..., 2] = np.cos(nb[..., 1]), np.sin(nb[..., 1])
    s, m = h.sum(1), g.mean(1)
    lead = np.zeros((rows, 4), np.float32)
    lead[:, 0], lead[:, 3] = -60.0, 1.0
    data = TrainingData(iteration=np.ones(rows, np.int16), episode=np.arange(rows) // 50, agent=np.ones(rows, np.int16),
                        step=(np.arange(rows) % 50).astype(np.int32), leader=lead, neighbours=nb,
                        label_migration=np.zeros((rows, 3), np.float32), label_reynolds=(s + m).astype(np.float32),
                        label_reynolds_sum=s.astype(np.float32))
    return data, s, m


def fit(pooling: str, data: TrainingData) -> I2SLNet:
    model = ModelConfig(name="set", history=1, hidden=32, layers=2, activation="silu", dropout=0.0,
                        angle_encoding="sincos", pooling=pooling)
    trainer = TrainerConfig(lr=3e-3, batch_size=64, max_epochs=12, patience=12, threads=1)
    layout = FeatureLayout(encoding="sincos", history=1, followers=data.neighbours.shape[1] + 1, floor_dbm=FLOOR)
    return train_model(data, model, trainer, layout, seed=0).net


def rel_error(net: I2SLNet, k: int) -> float:
    data, s, m = synthetic(2000, k, seed=7)
    with torch.no_grad():
        _, rey = net(torch.from_numpy(data.leader)[:, None], torch.from_numpy(data.neighbours)[:, :, None])
    truth = s + m
    return float(np.sqrt(((rey.numpy() - truth) ** 2).sum(-1).mean() / (truth**2).sum(-1).mean()))


@pytest.fixture(scope="module")
def trained() -> dict[str, I2SLNet]:
    data, _, _ = synthetic(6000, 5, seed=1)  # one swarm size: 5 neighbours
    return {p: fit(p, data) for p in ("split", "mean+sum")}


def test_split_trained_on_one_size_predicts_another(trained: dict[str, I2SLNet]) -> None:
    assert rel_error(trained["split"], 5) < 0.1  # it fits where it was trained
    assert rel_error(trained["split"], 19) < 0.1  # and the sum part grows with 19 neighbours, the mean does not


def test_mean_plus_sum_on_the_total_cannot_tell_the_parts_apart(trained: dict[str, I2SLNet]) -> None:
    """The same data with one label for the total: at a fixed count the parts differ by a constant."""
    assert rel_error(trained["mean+sum"], 5) < 0.1
    assert rel_error(trained["mean+sum"], 19) > 2 * rel_error(trained["split"], 19)


def test_split_flies_as_mean_plus_sum() -> None:
    torch.manual_seed(0)
    layout = FeatureLayout(encoding="sincos", history=5, followers=6, floor_dbm=FLOOR)
    a = I2SLNet(ModelConfig(name="set", hidden=16, dropout=0.0, angle_encoding="sincos", pooling="split"), layout)
    b = I2SLNet(ModelConfig(name="set", hidden=16, dropout=0.0, angle_encoding="sincos", pooling="mean+sum"), layout)
    b.load_state_dict(a.state_dict())
    data, _, _ = synthetic(64, 5, seed=3)
    lead = torch.from_numpy(data.leader)[:, None].expand(-1, 5, -1)
    nb = torch.from_numpy(data.neighbours)[:, :, None].expand(-1, -1, 5, -1)
    with torch.no_grad():
        torch.testing.assert_close(a(lead, nb)[1], b(lead, nb)[1])


def test_split_without_the_sum_label_is_refused() -> None:
    data, _, _ = synthetic(200, 5, seed=4)
    data.label_reynolds_sum = None
    with pytest.raises(ValueError, match="label_reynolds_sum"):
        fit("split", data)


def test_reynolds_safe_sum_label_is_its_separation_by_hand() -> None:
    """Two followers 2 m apart on x, the leader far on y: v_sep = -k_sep r / |r|^2 is the sum part."""
    cfg = FlockingConfig(expert="reynolds_safe",
                         reynolds_safe=ReynoldsSafeParams(k_sep=2.0, k_sep_leader=4.0, r_sep_m=5.0, k_coh=1.0, k_mig=1.0))
    pos = np.array([[[0.0, 50.0, 0.0], [0.0, 0.0, 0.0], [2.0, 0.0, 0.0]]])
    out = expert_command(cfg, pos)
    np.testing.assert_allclose(out.reynolds_sum[0, 0], [-2.0 * 2.0 / 4.0, 0.0, 0.0])  # -k_sep (2, 0, 0) / 4
    np.testing.assert_allclose(out.reynolds[0, 0] - out.reynolds_sum[0, 0], [2.0, 0.0, 0.0])  # k_coh (2, 0, 0)


@pytest.mark.parametrize("expert", ["reynolds", "olfati_saber", "vasarhelyi"])
def test_sum_label_of_the_other_experts(expert: str) -> None:
    rng = np.random.default_rng(0)
    pos = rng.uniform(-3, 3, (2, 5, 3))
    vel = rng.uniform(-1, 1, (2, 5, 3))
    out = expert_command(FlockingConfig(expert=expert), pos, vel)
    want = np.zeros_like(out.reynolds) if expert == "reynolds" else out.reynolds  # eq. 2-3 divide by |N_i|
    np.testing.assert_array_equal(out.reynolds_sum, want)


def test_repel_weight_biases_an_unpredictable_repulsion_upward() -> None:
    """The sum label is 1 m/s along x plus noise the readings cannot predict: the plain loss fits its
    mean, trainer.repel_weight (a shortfall costs more) fits above it."""
    data, _, m = synthetic(4000, 5, seed=5)
    rng = np.random.default_rng(6)
    s = np.zeros((len(data), 3), np.float32)
    s[:, 0] = 1.0 + 0.5 * rng.standard_normal(len(data))
    data.label_reynolds_sum, data.label_reynolds = s, (s + m).astype(np.float32)
    model = ModelConfig(name="set", history=1, hidden=16, layers=1, activation="silu", dropout=0.0,
                        angle_encoding="sincos", pooling="split")
    layout = FeatureLayout(encoding="sincos", history=1, followers=6, floor_dbm=FLOOR)
    out = {}
    for w in (0.0, 4.0):
        trainer = TrainerConfig(lr=3e-3, batch_size=64, max_epochs=6, patience=6, threads=1, repel_weight=w)
        net = train_model(data, model, trainer, layout, seed=0).net
        with torch.no_grad():
            _, rey = net(torch.from_numpy(data.leader)[:, None], torch.from_numpy(data.neighbours)[:, :, None])
        out[w] = float((rey[:, 0] - torch.from_numpy(m[:, 0]).float()).mean())  # the sum part along x
    assert abs(out[0.0] - 1.0) < 0.1
    assert out[4.0] > out[0.0] + 0.08  # (the optimum of this loss is ≈ +0.3 m/s; 6 epochs get a third of it)


def test_follow_weight_chases_an_unpredictable_leader_at_full_speed() -> None:
    """The migration label is a unit chase whose direction the readings cannot tell (±y, a coin
    toss, always +x): the plain loss fits the mean, 0.7 along x, shorter than any label;
    trainer.follow_weight (a short chase costs more) fits a longer one along the mean direction."""
    data, _, _ = synthetic(4000, 5, seed=7)
    rng = np.random.default_rng(8)
    mig = np.zeros((len(data), 3), np.float32)
    mig[:, 0] = 0.7
    mig[:, 1] = np.where(rng.random(len(data)) < 0.5, 0.7, -0.7)
    data.label_migration = mig
    model = ModelConfig(name="set", history=1, hidden=16, layers=1, activation="silu", dropout=0.0,
                        angle_encoding="sincos", pooling="split")
    layout = FeatureLayout(encoding="sincos", history=1, followers=6, floor_dbm=FLOOR)
    out = {}
    for w in (0.0, 8.0):
        trainer = TrainerConfig(lr=3e-3, batch_size=64, max_epochs=6, patience=6, threads=1, follow_weight=w)
        net = train_model(data, model, trainer, layout, seed=0).net
        with torch.no_grad():
            f1, _ = net(torch.from_numpy(data.leader)[:, None], torch.from_numpy(data.neighbours)[:, :, None])
        out[w] = float(f1[:, 0].mean())  # along x, the direction every label shares
    assert abs(out[0.0] - 0.7) < 0.05
    assert out[8.0] > out[0.0] + 0.1


def test_shortfall_in_the_plane_keeps_the_vertical_fit() -> None:
    """A chase whose horizontal direction the readings cannot tell (±y, a coin toss) and a small
    vertical part they can (always -0.1 m/s): measured in 3-D (shortfall_axes=xyz) the follow
    shortfall is made up by an exaggerated descent (this loss's optimum is about -0.8 m/s); measured
    in the plane (xy) the vertical is fitted by the squared error alone, at its label."""
    data, _, _ = synthetic(4000, 5, seed=9)
    rng = np.random.default_rng(10)
    mig = np.zeros((len(data), 3), np.float32)
    mig[:, 1] = np.where(rng.random(len(data)) < 0.5, 0.7, -0.7)
    mig[:, 2] = -0.1
    data.label_migration = mig
    model = ModelConfig(name="set", history=1, hidden=16, layers=1, activation="silu", dropout=0.0,
                        angle_encoding="sincos", pooling="split")
    layout = FeatureLayout(encoding="sincos", history=1, followers=6, floor_dbm=FLOOR)
    out = {}
    for axes in ("xyz", "xy"):
        trainer = TrainerConfig(lr=3e-3, batch_size=64, max_epochs=6, patience=6, threads=1, follow_weight=8.0,
                                shortfall_axes=axes)
        net = train_model(data, model, trainer, layout, seed=0).net
        with torch.no_grad():
            f1, _ = net(torch.from_numpy(data.leader)[:, None], torch.from_numpy(data.neighbours)[:, :, None])
        out[axes] = float(f1[:, 2].mean())
    assert out["xyz"] < -0.3
    assert abs(out["xy"] + 0.1) < 0.05


def test_shortfall_axes_is_checked() -> None:
    with pytest.raises(ConfigError, match="trainer.shortfall_axes"):
        TrainerConfig(shortfall_axes="z")
