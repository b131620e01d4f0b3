"""15-channel readings (``sensor.relative_ekf``: the relative filter's x, y, σ in 12..14): the numpy,
ONNX and C runners = the torch network, the filter's name travels with every format, and a runner
refuses readings without those channels, or filled by another filter, in one line."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
import torch

from i2sl.artefacts.export_npz import export_net
from i2sl.artefacts.fit import refuse_unfit
from i2sl.artefacts.onboard import OnboardController, load_onboard_net
from i2sl.contracts.readings import EKF, MESSAGE, OWN, VALID, ReadingWindow, lose
from i2sl.errors import UserError
from i2sl.policy.config import ModelConfig
from i2sl.policy.controller import LearnedController
from i2sl.policy.features import FeatureLayout
from i2sl.policy.models import I2SLNet
from i2sl.policy.train import fit_normalisation

TOL = 1e-5  # max abs difference of the commands [m/s], as for the other exports
FLOOR = -105.0
F, H = 4, 3
MODELS = {  # (name, encoding, activation, hidden, layers, pooling)
    "set-sincos-split": ("set", "sincos", "silu", 16, 2, "split"),
    "set-raw": ("set", "raw", "tanh", 12, 1, "mean"),
    "paper": ("paper", "sincos", "sigmoid", 12, 1, "mean"),
}
needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs the system gcc")


def windows15(worlds: int, seed: int) -> np.ndarray:
    """(E, F, H, N, 15) float32: radio, messages, own state, and the filter's estimate (x, y of a
    few metres, σ 0.1..3 m); a quarter lost (the own state and the estimate kept), NaN / inf in 10 %."""
    rng = np.random.default_rng(seed)
    shape = (worlds, F, H, F + 1)
    r = np.zeros((*shape, 15), np.float32)
    r[..., 0] = rng.uniform(-100.0, -40.0, shape)
    r[..., VALID] = 1.0
    spread = [0.3, 0.3, 0.01, 0.003]
    r[..., MESSAGE] = rng.normal([0.0, 0.0, 0.0, 0.94], spread, (*shape, 4))
    r[..., OWN] = rng.normal([0.0, 0.0, 0.0, 0.94], spread, (worlds, F, H, 1, 4))
    r[..., EKF.start:EKF.start + 2] = rng.normal(0.0, 2.0, (*shape, 2))
    r[..., EKF.stop - 1] = rng.uniform(0.1, 3.0, shape)
    lost = rng.random(shape) < 0.25
    lost[:, np.arange(F), :, np.arange(F) + 1] = True
    r = lose(r, lost, FLOOR)
    bad = rng.random(shape) < 0.1
    r[bad, rng.integers(0, 15, bad.sum())] = rng.choice([np.nan, np.inf, -np.inf], bad.sum())
    return r


def tiny_net(key: str, relative_filter: str = "gsf") -> tuple[I2SLNet, ModelConfig]:
    name, enc, act, hidden, layers, pooling = MODELS[key]
    torch.manual_seed(0)
    cfg = ModelConfig(name=name, hidden=hidden, layers=layers, activation=act, dropout=0.0, angle_encoding=enc,
                      pooling=pooling)
    net = I2SLNet(cfg, FeatureLayout(encoding=enc, history=H, followers=F, floor_dbm=FLOOR, messages=True, ekf=True,
                                     relative_filter=relative_filter))
    clean = np.nan_to_num(windows15(16, seed=99), nan=0.0, posinf=0.0, neginf=0.0)
    flat = torch.from_numpy(clean[..., -1, :, :].reshape(-1, F + 1, 15))
    fit_normalisation(net, flat[:, 0], flat[:, 2:])
    return net.eval(), cfg


@pytest.fixture(scope="module")
def windows() -> list[np.ndarray]:
    w = windows15(40, seed=1)
    shifted = w.copy()
    shifted[..., EKF][w[..., VALID] < 0.5] += np.float32(0.7)  # a runner that drops a lost reading's estimate differs
    return [w, shifted]


def _compare(runner, net: I2SLNet, windows: list[np.ndarray]) -> float:  # noqa: ANN001
    ref = LearnedController(net, 2.0)
    worst = 0.0
    for w in windows:
        a_t, a_r = ref.command(ReadingWindow(w)), runner.command(ReadingWindow(w))
        assert np.isfinite(a_r).all() and (np.linalg.norm(a_r, axis=-1) <= 2.0 + 1e-5).all()
        worst = max(worst, float(np.abs(a_t - a_r).max()))
    return worst


def test_the_estimate_of_a_lost_reading_moves_the_command(windows) -> None:
    ctrl = LearnedController(tiny_net("set-sincos-split")[0], 2.0)
    assert np.abs(ctrl.command(ReadingWindow(windows[0])) - ctrl.command(ReadingWindow(windows[1]))).max() > 1e-3


@pytest.mark.parametrize("key", list(MODELS))
def test_numpy_runner_matches_torch(key, windows, tmp_path) -> None:
    net, cfg = tiny_net(key)
    on = load_onboard_net(export_net(tmp_path / "c.npz", net, cfg, vmax_ms=2.0, source={"test": True}))
    assert on.raw_channels == 15 and on.relative_filter == "gsf" and on.channels == net.layout.channels
    worst = _compare(OnboardController(on, 2.0, chunk=32), net, windows)
    print(f"numpy {key}: max abs difference {worst:.2e} m/s")
    assert worst <= TOL
    if on.kind == "set":
        batch = OnboardController(on, 2.0).command(ReadingWindow(windows[0]))
        assert np.abs(np.array(on.decide_follower(windows[0][3, 2], 2)) - batch[3, 2]).max() <= TOL


@pytest.mark.parametrize("key", list(MODELS))
def test_onnx_runtime_matches_torch_and_names_the_filter(key, windows, tmp_path) -> None:
    from i2sl.artefacts.export_onnx import export_onnx
    from i2sl.artefacts.onnx_controller import OnnxController

    net, cfg = tiny_net(key)
    npz = export_net(tmp_path / "c.npz", net, cfg, vmax_ms=2.0, source={"test": True})
    ctrl = OnnxController(export_onnx(npz, tmp_path / "c.onnx", radio="uwb_twr"))
    assert ctrl.raw_channels == 15 and ctrl.relative_filter == "gsf"
    worst = _compare(ctrl, net, windows)
    print(f"onnx {key}: max abs difference {worst:.2e} m/s")
    assert worst <= TOL


@needs_gcc
@pytest.mark.parametrize("key", list(MODELS))
def test_c_export_matches_torch_and_names_the_filter(key, windows, tmp_path) -> None:
    from i2sl.artefacts.c_controller import CController
    from i2sl.artefacts.export_c import build_shared, export_c

    net, cfg = tiny_net(key)
    npz = export_net(tmp_path / "c.npz", net, cfg, vmax_ms=2.0, source={"test": True})
    header, source = export_c(npz, tmp_path / "c", radio="uwb_twr")
    text = header.read_text()
    assert "#define I2SL_CHANNELS 15" in text and '#define I2SL_RELATIVE_FILTER "gsf"' in text
    ctrl = CController(build_shared(source, tmp_path / "c" / "lib.so"), header)
    assert ctrl.relative_filter == "gsf"
    worst = _compare(ctrl, net, windows)
    print(f"c {key}: max abs difference {worst:.2e} m/s")
    assert worst <= TOL


def test_a_runner_refuses_12_channels_and_a_run_of_another_filter_in_one_line(windows, tmp_path) -> None:
    net, cfg = tiny_net("set-raw")
    npz = export_net(tmp_path / "c.npz", net, cfg, vmax_ms=2.0, source={"test": True})
    runner = OnboardController(load_onboard_net(npz), 2.0)
    with pytest.raises(UserError, match="15 channels") as exc:
        runner.command(ReadingWindow(np.ascontiguousarray(windows[0][..., :12])))
    assert "\n" not in str(exc.value)
    for flown, said in (("ekf", "fills them with ekf's"), (None, "has none")):
        with pytest.raises(UserError, match=said) as exc:
            OnboardController.load(npz, vmax_ms=2.0, followers=F, floor_dbm=FLOOR, hint="-", messages=True,
                                   relative_filter=flown)
        assert "sensor.relative_filter=gsf" in str(exc.value) and "\n" not in str(exc.value)
    OnboardController.load(npz, vmax_ms=2.0, followers=F, floor_dbm=FLOOR, hint="-", messages=True,
                           relative_filter="gsf")
    with pytest.raises(UserError, match="reads no relative filter"):
        refuse_unfit("m", "set", F, FLOOR, followers=F, floor_dbm=FLOOR, trained_messages=True, messages=True,
                     trained_filter=None, relative_filter="gsf")
