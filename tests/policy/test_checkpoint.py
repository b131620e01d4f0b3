"""Checkpoints describe themselves and round-trip exactly; foreign or altered ones are refused."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from safetensors import safe_open
from safetensors.torch import load_file, save_file

from i2sl.errors import UserError
from i2sl.policy.checkpoint import load_checkpoint, save_checkpoint, verify_checkpoint
from i2sl.policy.config import ModelConfig
from i2sl.policy.features import FeatureLayout
from i2sl.policy.models import I2SLNet

F, H, B = 6, 5, 64


def make_net(name: str, seed: int = 0, encoding: str = "raw") -> tuple[I2SLNet, ModelConfig]:
    """A small network with non-trivial weights and normalisation (not the defaults)."""
    torch.manual_seed(seed)
    cfg = ModelConfig(name=name, hidden=16, dropout=0.5 if name == "paper" else 0.0, angle_encoding=encoding)
    layout = FeatureLayout(encoding=encoding, history=H, followers=F, floor_dbm=-105.0)
    net = I2SLNet(cfg, layout)
    c = layout.channels
    net.set_normalisation(torch.randn(c) * 10, torch.rand(c) + 0.5)
    return net.eval(), cfg


def readings(seed: int, batch: int = B, k: int = F - 1) -> tuple[torch.Tensor, torch.Tensor]:
    """Raw readings: leader (B, H, 4) and neighbours (B, K, H, 4), all received."""
    g = torch.Generator().manual_seed(seed)

    def one(*shape: int) -> torch.Tensor:
        r = torch.empty(*shape, 4)
        r[..., 0] = -40 - 50 * torch.rand(*shape, generator=g)  # rss [dBm]
        r[..., 1] = 6.28 * torch.rand(*shape, generator=g)  # azimuth [rad]
        r[..., 2] = torch.rand(*shape, generator=g) - 0.5  # elevation [rad]
        r[..., 3] = 1.0
        return r

    return one(batch, H), one(batch, k, H)


@pytest.mark.parametrize("name, encoding", [("paper", "raw"), ("set", "sincos"), ("set", "raw")])
def test_round_trip_is_exact(tmp_path: Path, name: str, encoding: str) -> None:
    net, cfg = make_net(name, encoding=encoding)
    meta = {"iteration": 3, "followers": F, "note": "round trip"}
    path = save_checkpoint(tmp_path / "iter3" / "model.safetensors", net, cfg, meta)
    back, back_cfg, back_meta = load_checkpoint(path)
    assert back_cfg == cfg and back.layout == net.layout and back.kind == name
    assert back_meta == meta
    want, got = net.state_dict(), back.state_dict()
    assert set(want) == set(got) and {"mean", "std"} <= set(got)  # normalisation travels with the weights
    for k in want:
        assert want[k].dtype == got[k].dtype
        torch.testing.assert_close(got[k], want[k], rtol=0, atol=0)
    assert not back.training  # loaded for inference: dropout off
    lead, nb = readings(1)
    with torch.no_grad():
        a, b = net(lead, nb), back(lead, nb)
    for x, y in zip(a, b, strict=True):
        torch.testing.assert_close(y, x, rtol=0, atol=0)
    assert verify_checkpoint(path) == []
    assert not list(tmp_path.rglob("*.tmp"))  # written through a temporary name, then renamed


def test_checkpoint_loads_without_pickle(tmp_path: Path) -> None:
    net, cfg = make_net("set")
    path = save_checkpoint(tmp_path / "m.safetensors", net, cfg, {})
    assert path.read_bytes()[8:9] == b"{"  # safetensors: 8-byte header length, then JSON, no pickle opcodes
    with safe_open(str(path), framework="pt") as fh:
        header = fh.metadata()
    assert {"format", "model", "layout", "meta", "tensor_sha256"} <= set(header)


def rewrite(src: Path, dst: Path, change) -> Path:  # noqa: ANN001
    """Copy a checkpoint with its metadata kept and its tensors changed by ``change(dict)``."""
    with safe_open(str(src), framework="pt") as fh:
        header = fh.metadata()
    tensors = load_file(str(src))
    change(tensors)
    save_file(tensors, str(dst), metadata=header)
    return dst


@pytest.mark.parametrize("name", ["paper", "set"])
def test_extra_or_missing_tensors_are_refused(tmp_path: Path, name: str) -> None:
    net, cfg = make_net(name)
    good = save_checkpoint(tmp_path / "good.safetensors", net, cfg, {})
    first = sorted(net.state_dict())[0]
    extra = rewrite(good, tmp_path / "extra.safetensors", lambda t: t.update(bonus=torch.zeros(3)))
    missing = rewrite(good, tmp_path / "missing.safetensors", lambda t: t.pop(first))
    with pytest.raises(UserError, match="extra.*bonus"):
        load_checkpoint(extra)
    with pytest.raises(UserError, match="missing"):
        load_checkpoint(missing)
    reshaped = rewrite(good, tmp_path / "shape.safetensors", lambda t: t.update(mean=torch.zeros(7)))
    with pytest.raises(UserError, match="shape"):
        load_checkpoint(reshaped)
    # the recorded hash no longer matches either
    assert verify_checkpoint(extra) and verify_checkpoint(missing)


def test_changed_weights_fail_verification(tmp_path: Path) -> None:
    net, cfg = make_net("set")
    good = save_checkpoint(tmp_path / "good.safetensors", net, cfg, {})

    def nudge(t: dict) -> None:
        k = sorted(k for k in t if k.endswith("weight"))[0]
        t[k] = t[k].clone()
        t[k].view(-1)[0] += 1e-3

    bad = rewrite(good, tmp_path / "bad.safetensors", nudge)
    assert any("hash" in p for p in verify_checkpoint(bad))


def test_foreign_or_missing_files_are_refused(tmp_path: Path) -> None:
    with pytest.raises(UserError, match="not found"):
        load_checkpoint(tmp_path / "nope.safetensors")
    junk = tmp_path / "junk.safetensors"
    junk.write_bytes(b"not a checkpoint at all")
    with pytest.raises(UserError):
        load_checkpoint(junk)
    foreign = tmp_path / "foreign.safetensors"
    save_file({"w": torch.zeros(2)}, str(foreign), metadata={"format": "something-else"})
    with pytest.raises(UserError, match="not an i2sl checkpoint"):
        load_checkpoint(foreign)
