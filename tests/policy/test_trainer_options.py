"""Trainer options beyond the paper: lr schedule, bf16 autocast, device choice, validation cap."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from i2sl.errors import UserError
from i2sl.policy.config import ModelConfig, TrainerConfig
from i2sl.policy.features import FeatureLayout
from i2sl.policy.models import I2SLNet
from i2sl.policy.train import TrainingData, gather_windows, lr_factor, resolve_device, train_model


def synthetic(rows_per_track: int = 40, tracks: int = 30, seed: int = 0) -> TrainingData:
    """Sorted rows whose labels are a smooth function of the newest readings (learnable)."""
    rng = np.random.default_rng(seed)
    r = rows_per_track * tracks
    lead = np.zeros((r, 4), np.float32)
    lead[:, 0] = rng.uniform(-90, -40, r)
    lead[:, 1] = rng.uniform(0, 2 * np.pi, r)
    lead[:, 3] = 1.0
    nb = np.zeros((r, 3, 4), np.float32)
    nb[..., 0] = rng.uniform(-90, -40, (r, 3))
    nb[..., 1] = rng.uniform(0, 2 * np.pi, (r, 3))
    nb[..., 3] = 1.0
    mig = np.stack([np.cos(lead[:, 1]), np.sin(lead[:, 1]), np.zeros(r)], -1).astype(np.float32)
    rey = np.stack([np.cos(nb[..., 1]).mean(-1), np.sin(nb[..., 1]).mean(-1), np.zeros(r)], -1).astype(np.float32)
    ep = np.repeat(np.arange(tracks), rows_per_track)
    return TrainingData(iteration=np.ones(r, np.int16), episode=ep, agent=np.ones(r, np.int16),
                        step=np.tile(np.arange(rows_per_track), tracks).astype(np.int32), leader=lead,
                        neighbours=nb, label_migration=mig, label_reynolds=rey)


MODEL = ModelConfig(name="set", hidden=16, layers=2, activation="silu", dropout=0.0, angle_encoding="sincos")
LAYOUT = FeatureLayout(encoding="sincos", history=2, followers=4, floor_dbm=-105.0)


def test_cosine_schedule_warms_up_then_decays_to_zero() -> None:
    f = [lr_factor(s, 100, 10, "cosine") for s in range(101)]
    assert f[0] == pytest.approx(0.1) and f[9] == pytest.approx(1.0)
    assert all(a >= b for a, b in zip(f[10:], f[11:], strict=False))  # monotone after warm-up
    assert f[55] == pytest.approx(0.5 * (1 + math.cos(math.pi * 45 / 90)))
    assert f[100] == pytest.approx(0.0, abs=1e-12)
    assert {lr_factor(s, 100, 10, "constant") for s in range(100)} == {1.0}


@pytest.mark.parametrize("precision", ["fp32", "bf16"])
def test_both_precisions_learn_and_return_fp32_weights(precision: str) -> None:
    data = synthetic()
    tc = TrainerConfig(lr=3e-3, batch_size=64, max_epochs=6, patience=6, threads=1, schedule="cosine",
                       warmup_steps=5, precision=precision)
    res = train_model(data, MODEL, tc, LAYOUT, seed=0)
    first, last = res.epochs[0]["val_loss"], res.val_loss
    assert last < 0.7 * first  # learning made progress
    assert all(p.dtype == torch.float32 for p in res.net.parameters())


def test_same_seed_gives_identical_weights() -> None:
    data = synthetic()
    tc = TrainerConfig(lr=3e-3, batch_size=64, max_epochs=2, patience=2, threads=1, schedule="cosine")
    a = train_model(data, MODEL, tc, LAYOUT, seed=3).net.state_dict()
    b = train_model(data, MODEL, tc, LAYOUT, seed=3).net.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_validation_cap_uses_a_subset_of_validation_rows() -> None:
    data = synthetic()
    full = train_model(data, MODEL, TrainerConfig(max_epochs=1, threads=1, batch_size=64), LAYOUT, seed=0)
    capped = train_model(data, MODEL, TrainerConfig(max_epochs=1, threads=1, batch_size=64, val_samples=50),
                         LAYOUT, seed=0)
    assert full.val_rows > 50 and capped.val_rows == 50


def test_kmajor_heads_equal_the_batch_major_heads() -> None:
    torch.manual_seed(0)
    net = I2SLNet(MODEL, LAYOUT)
    lead, nb = torch.randn(7, 2, 5), torch.randn(7, 3, 2, 5)
    got = torch.rand(7, 3) > 0.3
    a = net.heads(lead, nb, got)
    b = net.heads_kmajor(lead, nb.transpose(0, 1).contiguous(), got.T.contiguous())
    for x, y in zip(a, b, strict=True):
        torch.testing.assert_close(x, y, rtol=1e-6, atol=1e-6)


def test_gathered_windows_equal_advanced_indexing() -> None:
    """The training loop's whole-row gather gives exactly e_all[w, 0] and e_all[w, 1:] neighbours-first."""
    g = torch.Generator().manual_seed(2)
    r, k, h, c = 50, 3, 4, 5
    e_all = torch.randn(r, 1 + k, c, generator=g)
    widx = torch.randint(0, r, (r, h), generator=g)
    rows = torch.randint(0, r, (17,), generator=g)
    w, lead, nb = gather_windows(e_all, widx, rows)
    assert torch.equal(w, widx[rows]) and torch.equal(lead, e_all[widx[rows], 0])
    assert torch.equal(nb, e_all[:, 1:].transpose(0, 1)[:, widx[rows]]) and nb.shape == (k, 17, h, c)
    assert lead.is_contiguous() and nb.is_contiguous()


def test_device_auto_is_the_cpu_without_a_gpu_and_cuda_is_refused_without_one() -> None:
    if torch.cuda.is_available():
        assert resolve_device("auto").type == "cuda"
        return
    assert resolve_device("auto").type == "cpu"
    with pytest.raises(UserError, match="trainer.device"):
        resolve_device("cuda")


@pytest.mark.parametrize("field,value", [("schedule", "linear"), ("precision", "fp16"), ("device", "tpu"),
                                         ("warmup_steps", -1), ("val_samples", -5)])
def test_bad_trainer_values_are_refused(field: str, value: object) -> None:
    with pytest.raises(UserError, match=f"trainer.{field}"):
        TrainerConfig(**{field: value})


def test_a_warm_start_runs_at_most_warm_max_epochs() -> None:
    data = synthetic()
    tc = TrainerConfig(lr=3e-3, batch_size=64, max_epochs=5, patience=5, threads=1, warm_max_epochs=2)
    cold = train_model(data, MODEL, tc, LAYOUT, seed=0)
    assert len(cold.epochs) == 5
    warm = train_model(data, MODEL, tc, LAYOUT, seed=0, init=cold.net)
    assert len(warm.epochs) == 2
