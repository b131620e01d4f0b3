"""A model trained on the relative EKF's channels (``sensor.relative_ekf``, 15 per reading): it flies
15-channel readings, refuses others in one line, saves its layout with its filter's name, and
exports (the formats' equality with torch: tests/artefacts/test_filter_channels.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from i2sl.contracts.readings import EKF, OWN, VALID, ReadingWindow, lose
from i2sl.errors import UserError
from i2sl.policy.checkpoint import load_checkpoint, save_checkpoint
from i2sl.policy.config import ModelConfig
from i2sl.policy.controller import LearnedController
from i2sl.policy.features import FeatureLayout
from i2sl.policy.models import I2SLNet
from i2sl.policy.train import fit_normalisation
from i2sl.workflow.deployment.export import export_model

F, H, FLOOR = 3, 2, -105.0


def windows(c: int, seed: int = 0) -> np.ndarray:
    """(E, F, H, N, c) float32 readings, a third lost (the own state and the estimate kept)."""
    rng = np.random.default_rng(seed)
    shape = (4, F, H, F + 1)
    r = rng.normal(0.0, 0.5, (*shape, c)).astype(np.float32)
    r[..., 0] = rng.uniform(-100.0, -40.0, shape)
    r[..., VALID] = 1.0
    return lose(r, rng.random(shape) < 0.3, FLOOR)


def net15() -> tuple[I2SLNet, ModelConfig]:
    torch.manual_seed(0)
    cfg = ModelConfig(name="set", hidden=8, layers=1, activation="tanh", dropout=0.0, angle_encoding="sincos",
                      pooling="split")
    net = I2SLNet(cfg, FeatureLayout(encoding="sincos", history=H, followers=F, floor_dbm=FLOOR, messages=True,
                                     ekf=True))
    flat = torch.from_numpy(windows(15)[..., -1, :, :].reshape(-1, F + 1, 15))
    fit_normalisation(net, flat[:, 0], flat[:, 1:])
    return net.eval(), cfg


def test_it_reads_the_estimate_and_refuses_12_channels_in_one_line() -> None:
    net, _ = net15()
    assert net.layout.raw_channels == 15 and net.layout.channels == 16  # sincos: 5 + 8 + 3
    ctrl = LearnedController(net, vmax_ms=0.6, path="m.safetensors")
    w = windows(15)
    cmd = ctrl.command(ReadingWindow(w))
    assert cmd.shape == (4, F, 3) and np.isfinite(cmd).all()
    moved = w.copy()
    moved[..., EKF] += 1.0  # the estimate is an input: moving it moves the command
    assert not np.allclose(ctrl.command(ReadingWindow(moved)), cmd)
    with pytest.raises(UserError) as info:
        ctrl.command(ReadingWindow(w[..., :OWN.stop]))
    assert "15 channels" in str(info.value) and "sensor.relative_ekf" in str(info.value)
    assert "\n" not in str(info.value)


def test_the_layout_round_trips_with_its_filter_and_exports(tmp_path: Path) -> None:
    from i2sl.artefacts.onboard import load_onboard_net

    net, cfg = net15()
    path = save_checkpoint(tmp_path / "model.safetensors", net, cfg, {"iteration": 1})
    again, _, _ = load_checkpoint(path)
    assert again.layout.ekf and again.layout == net.layout and again.layout.relative_filter == "ekf"
    facts = export_model(path, tmp_path / "controller.npz", 0.6)
    on = load_onboard_net(Path(facts["controller"]))
    assert on.raw_channels == 15 and on.relative_filter == "ekf"


def test_a_checkpoint_without_the_filters_name_takes_it_from_its_training_config(tmp_path: Path) -> None:
    """Models trained before the layout named the filter: the config saved beside them says which."""
    import json

    from safetensors import safe_open
    from safetensors.torch import save_file

    net, cfg = net15()
    for sensor, want in (({"relative_filter": "gsf"}, "gsf"), ({}, "ekf")):
        path = save_checkpoint(tmp_path / "model.safetensors", net, cfg, {"iteration": 1, "config": {"sensor": sensor}})
        with safe_open(str(path), "pt") as f:
            header, tensors = f.metadata(), {k: f.get_tensor(k) for k in f.keys()}  # noqa: SIM118
        layout = json.loads(header["layout"])
        layout.pop("relative_filter")
        header["layout"] = json.dumps(layout)
        save_file(tensors, str(path), metadata=header)
        assert load_checkpoint(path)[0].layout.relative_filter == want
