"""The C export's documented call compiles as written (issue 24, item 2): the caller's example in
docs/onboard.md, a plain non-const 3-D array passed as ``&r[0][0][0]``, built with
``gcc -std=c99 -pedantic -Wall -Wextra -Werror`` against an export, answers what the numpy runner answers."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import torch

from i2sl.artefacts.export_c import export_c
from i2sl.artefacts.export_npz import export_net
from i2sl.artefacts.onboard import load_onboard_net
from i2sl.policy.config import ModelConfig
from i2sl.policy.features import FeatureLayout
from i2sl.policy.models import I2SLNet

DOCS = Path(__file__).parents[2] / "docs" / "onboard.md"
STRICT = ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror"]


def caller_example() -> str:
    """The C block after the ``<!-- c-caller-example -->`` marker of docs/onboard.md, as written."""
    m = re.search(r"<!-- c-caller-example -->\s*```c\n(.*?)```", DOCS.read_text(), flags=re.S)
    assert m, "docs/onboard.md lost its caller example"
    return m.group(1)


def the_example_window(slots: int, history: int, channels: int = 4) -> np.ndarray:
    """(S, H, C) the window the example fills, in numpy (the same float32 arithmetic)."""
    k = np.arange(slots, dtype=np.float32)[:, None]
    h = np.arange(history, dtype=np.float32)[None, :]
    r = np.empty((slots, history, channels), np.float32)
    r[..., 0] = np.float32(-60.0) - np.float32(2.0) * k
    r[..., 1] = np.float32(0.7) * k
    r[..., 2] = np.float32(0.05) * h
    r[..., 3] = 1.0
    for c in range(4, channels):  # the message and own-state channels (I2SL_CHANNELS 12)
        r[..., c] = np.float32(0.1) * np.float32(c - 3)
    return r


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs the system gcc")
@pytest.mark.parametrize(("name", "messages"), [("set", False), ("paper", False), ("set", True)])
def test_the_documented_call_compiles_as_written_and_decides(name, messages, tmp_path) -> None:
    torch.manual_seed(0)
    cfg = ModelConfig(name=name, hidden=16, layers=2, activation="tanh", dropout=0.0, angle_encoding="sincos")
    layout = FeatureLayout(encoding="sincos", history=5, followers=4, floor_dbm=-105.0, messages=messages)
    net = I2SLNet(cfg, layout).eval()
    npz = export_net(tmp_path / "c.npz", net, cfg, vmax_ms=2.0, source={"test": True})
    header, source = export_c(npz, tmp_path / "c", radio="paper")
    (tmp_path / "caller.c").write_text(caller_example())
    exe = tmp_path / "caller"
    build = subprocess.run(["gcc", *STRICT, "-I", str(header.parent), str(tmp_path / "caller.c"), str(source),
                            "-lm", "-o", str(exe)], capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    run = subprocess.run([str(exe)], capture_output=True, text=True, check=True)
    got = np.array([float(v) for v in run.stdout.split()])
    onboard = load_onboard_net(npz)
    slots = onboard.followers  # the leader and the 3 other followers: I2SL_SLOTS
    r = the_example_window(slots, 5, layout.raw_channels)
    want = onboard.decide(r[None, 0], r[None, 1:], 2.0)[0]  # (3,) [m/s]
    assert got.shape == (3,) and np.abs(got - want).max() < 1e-5, (got, want)


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs the system gcc")
def test_the_old_array_signature_is_gone_from_the_header(tmp_path) -> None:
    cfg = ModelConfig(name="set", hidden=8, layers=1, activation="tanh", dropout=0.0, angle_encoding="raw")
    net = I2SLNet(cfg, FeatureLayout(encoding="raw", history=2, followers=3, floor_dbm=-105.0)).eval()
    header, _ = export_c(export_net(tmp_path / "c.npz", net, cfg, vmax_ms=2.0, source={}), tmp_path / "c", radio="paper")
    text = header.read_text()
    assert "int i2sl_decide(const float *readings, int32_t neighbours, float command[3]);" in text
    assert "readings[][" not in text
