"""12-channel readings (``sensor.messages``): the numpy, ONNX and C runners = the torch network, and a
runner refuses readings of another channel count in one line (i2sl.contracts.readings)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from i2sl.artefacts.export_npz import export_net
from i2sl.artefacts.onboard import OnboardController, load_onboard_net
from i2sl.contracts.readings import MESSAGE, OWN, VALID, ReadingWindow, lose
from i2sl.errors import UserError
from i2sl.policy.config import ModelConfig
from i2sl.policy.controller import LearnedController
from i2sl.policy.features import FeatureLayout
from i2sl.policy.models import I2SLNet
from i2sl.policy.train import fit_normalisation

TOL = 1e-5  # the export tests' bar: max abs difference of the commands [m/s]
FLOOR = -105.0  # sensitivity [dBm]
F, H = 4, 3  # followers, window length
MODELS = {  # (name, encoding, activation, hidden, layers, pooling)
    "set-sincos-split": ("set", "sincos", "silu", 16, 2, "split"),
    "set-raw": ("set", "raw", "tanh", 12, 1, "mean"),
    "paper": ("paper", "sincos", "sigmoid", 12, 1, "mean"),
}
needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs the system gcc")


def synthetic_windows(worlds: int, seed: int = 0) -> np.ndarray:
    """(E, F, H, N, 12) float32 windows: radio channels, each neighbour's message, the follower's own
    state (one value per follower and step, in every reading), a quarter of the readings lost
    (cleared as :func:`i2sl.contracts.readings.lose` clears them: the own state kept)."""
    rng = np.random.default_rng(seed)
    n = F + 1
    shape = (worlds, F, H, n)
    r = np.zeros((*shape, 12), np.float32)
    r[..., 0] = rng.uniform(-100.0, -40.0, shape)
    r[..., 1] = rng.uniform(0.0, 2 * np.pi, shape)
    r[..., 2] = rng.uniform(-0.6, 0.6, shape)
    r[..., VALID] = 1.0
    # velocities, yaw rates and heights as a Crazyflie swarm at 1 m sends them: heights ~2 mm apart
    # (a runner that folds that channel's mean into its weights loses ~1e-5 m/s to float32 here)
    spread = [0.3, 0.3, 0.01, 0.003]
    r[..., MESSAGE] = rng.normal([0.0, 0.0, 0.0, 0.94], spread, (*shape, 4))
    r[..., OWN] = rng.normal([0.0, 0.0, 0.0, 0.94], spread, (worlds, F, H, 1, 4))
    lost = rng.random(shape) < 0.25
    lost[:, np.arange(F), :, np.arange(F) + 1] = True  # a follower's reading of itself
    return lose(r, lost, FLOOR)


def corrupt(w: np.ndarray, seed: int) -> np.ndarray:
    """``w`` with NaN, inf and -inf in 10 % of the readings: in a link or message channel (the reading
    is lost) or in an own-state channel (it reads 0, the reading stays)."""
    rng = np.random.default_rng(seed)
    w = w.copy()
    bad = rng.random(w.shape[:-1]) < 0.1
    w[bad, rng.integers(0, 12, bad.sum())] = rng.choice([np.nan, np.inf, -np.inf], bad.sum())
    return w


def tiny_net(key: str, seed: int = 0) -> tuple[I2SLNet, ModelConfig]:
    """A small random 12-channel network, its normalisation fitted on synthetic windows."""
    name, enc, act, hidden, layers, pooling = MODELS[key]
    torch.manual_seed(seed)
    cfg = ModelConfig(name=name, hidden=hidden, layers=layers, activation=act, dropout=0.0, angle_encoding=enc,
                      pooling=pooling)
    net = I2SLNet(cfg, FeatureLayout(encoding=enc, history=H, followers=F, floor_dbm=FLOOR, messages=True))
    flat = torch.from_numpy(synthetic_windows(16, seed=99)[..., -1, :, :].reshape(-1, F + 1, 12))
    fit_normalisation(net, flat[:, 0], flat[:, 2:])
    return net.eval(), cfg


@pytest.fixture(scope="module")
def windows() -> np.ndarray:
    """(E, F, H, N, 12) clean windows, and the same with NaN / inf, stacked: (2, E, F, H, N, 12)."""
    w = synthetic_windows(40, seed=1)
    assert (w[..., VALID] < 0.5).any() and (w[..., VALID] > 0.5).any()
    return np.stack([w, corrupt(w, seed=2)])


def _export(tmp_path: Path, key: str) -> tuple[I2SLNet, Path]:
    net, cfg = tiny_net(key)
    return net, export_net(tmp_path / f"{key}.npz", net, cfg, vmax_ms=2.0, source={"test": True})


def own_of_lost_changed(w: np.ndarray) -> np.ndarray:
    """``w`` with the own state of every lost reading shifted: a runner that drops it differs."""
    w = w.copy()
    lost = w[..., VALID] < 0.5
    w[..., OWN][lost] += np.float32(0.5)
    return w


def _compare(runner, net: I2SLNet, windows: np.ndarray) -> float:  # noqa: ANN001 - any ReadingsController
    """Max |runner - torch| [m/s] over the clean, corrupted and own-shifted windows."""
    torch_ctrl = LearnedController(net, 2.0)
    worst = 0.0
    for w in (*windows, own_of_lost_changed(windows[0])):
        a_t, a_r = torch_ctrl.command(ReadingWindow(w)), runner.command(ReadingWindow(w))
        assert a_r.shape == a_t.shape and np.isfinite(a_r).all()
        assert (np.linalg.norm(a_r, axis=-1) <= 2.0 + 1e-5).all()
        worst = max(worst, float(np.abs(a_t - a_r).max()))
    return worst


def test_the_own_state_of_a_lost_reading_counts(windows) -> None:
    """The windows exercise what the runners must carry: torch's commands move with it."""
    net, _ = tiny_net("set-sincos-split")
    ctrl = LearnedController(net, 2.0)
    a, b = ctrl.command(ReadingWindow(windows[0])), ctrl.command(ReadingWindow(own_of_lost_changed(windows[0])))
    assert np.abs(a - b).max() > 1e-3


@pytest.mark.parametrize("key", list(MODELS))
def test_numpy_runner_matches_torch(key, windows, tmp_path) -> None:
    net, npz = _export(tmp_path, key)
    on = load_onboard_net(npz)
    assert on.messages and on.raw_channels == 12 and on.channels == net.layout.channels
    worst = _compare(OnboardController(on, 2.0, chunk=32), net, windows)
    print(f"numpy {key}: max abs difference {worst:.2e} m/s")
    assert worst <= TOL, f"max abs difference {worst:.2e} m/s"
    if on.kind == "set":  # one drone's path
        for w in windows:
            batch = OnboardController(on, 2.0).command(ReadingWindow(w))
            for e, i in ((0, 0), (3, 2), (7, F - 1)):
                assert np.abs(np.array(on.decide_follower(w[e, i], i)) - batch[e, i]).max() <= TOL


@pytest.mark.parametrize("key", list(MODELS))
def test_onnx_runtime_matches_torch(key, windows, tmp_path) -> None:
    import onnx

    from i2sl.artefacts.export_onnx import export_onnx
    from i2sl.artefacts.onnx_controller import OnnxController

    net, npz = _export(tmp_path, key)
    path = export_onnx(npz, tmp_path / "c.onnx", radio="uwb_twr")
    ctrl = OnnxController(path)
    assert ctrl.messages and ctrl.raw_channels == 12
    worst = _compare(ctrl, net, windows)
    print(f"onnx {key}: max abs difference {worst:.2e} m/s")
    assert worst <= TOL, f"max abs difference {worst:.2e} m/s"
    model = onnx.load(path)
    props = {p.key: p.value for p in model.metadata_props}
    assert props["channels"].split(",")[4:] == ["msg_vx_mps", "msg_vy_mps", "msg_yaw_rate_radps", "msg_height_m",
                                                "own_vx_mps", "own_vy_mps", "own_yaw_rate_radps", "own_height_m"]
    dims = {i.name: [d.dim_param or d.dim_value for d in i.type.tensor_type.shape.dim] for i in model.graph.input}
    assert dims["leader"] == ["batch", H, 12]


def _c(tmp_path: Path, key: str):  # noqa: ANN202
    from i2sl.artefacts.c_controller import CController
    from i2sl.artefacts.export_c import build_shared, export_c

    net, npz = _export(tmp_path, key)
    header, source = export_c(npz, tmp_path / "c", radio="uwb_twr")
    return net, CController(build_shared(source, tmp_path / "c" / "lib.so"), header), header


@needs_gcc
@pytest.mark.parametrize("key", list(MODELS))
def test_c_export_matches_torch(key, windows, tmp_path) -> None:
    net, ctrl, header = _c(tmp_path, key)
    assert "#define I2SL_CHANNELS 12" in header.read_text() and ctrl.messages
    worst = _compare(ctrl, net, windows)
    print(f"c {key}: max abs difference {worst:.2e} m/s")
    assert worst <= TOL, f"max abs difference {worst:.2e} m/s"


def _runners(tmp_path: Path, key: str = "set-raw") -> list:
    from i2sl.artefacts.export_onnx import export_onnx
    from i2sl.artefacts.onnx_controller import OnnxController

    _, npz = _export(tmp_path, key)
    out = [OnboardController(load_onboard_net(npz), 2.0), OnnxController(export_onnx(npz, tmp_path / "c.onnx", radio="x"))]
    if shutil.which("gcc") is not None:
        out.append(_c(tmp_path, key)[1])
    return out


def test_every_runner_refuses_4_channel_readings_in_one_line(windows, tmp_path) -> None:
    four = ReadingWindow(np.ascontiguousarray(windows[0][..., :4]))
    for runner in _runners(tmp_path):
        with pytest.raises(UserError, match="12 channels per reading") as exc:
            runner.command(four)
        assert "\n" not in str(exc.value)
    on = load_onboard_net(tmp_path / "set-raw.npz")
    with pytest.raises(UserError, match="12 channels per reading"):
        on.decide_follower(windows[0, 0, 0][..., :4], 0)


def test_a_4_channel_model_refuses_12_channel_readings(windows, tmp_path) -> None:
    from i2sl.artefacts.export_onnx import export_onnx
    from i2sl.artefacts.onnx_controller import OnnxController

    torch.manual_seed(0)
    cfg = ModelConfig(name="set", hidden=8, layers=1, activation="tanh", dropout=0.0, angle_encoding="raw")
    net = I2SLNet(cfg, FeatureLayout(encoding="raw", history=H, followers=F, floor_dbm=FLOOR)).eval()
    npz = export_net(tmp_path / "four.npz", net, cfg, vmax_ms=2.0, source={})
    twelve = ReadingWindow(windows[0])
    runners = [OnboardController(load_onboard_net(npz), 2.0), OnnxController(export_onnx(npz, tmp_path / "f.onnx", radio="x"))]
    if shutil.which("gcc") is not None:
        from i2sl.artefacts.c_controller import CController
        from i2sl.artefacts.export_c import build_shared, export_c

        header, source = export_c(npz, tmp_path / "fc", radio="x")
        runners.append(CController(build_shared(source, tmp_path / "fc" / "lib.so"), header))
    for runner in runners:
        assert not runner.messages and runner.raw_channels == 4
        with pytest.raises(UserError, match="the model reads the 4 radio channels only"):
            runner.command(twelve)


@pytest.mark.parametrize("kind", ["exported", "onnx", "c"])
def test_loading_refuses_another_sensor_messages(kind, tmp_path) -> None:
    """ExportedRunner.load compares the model's channels with this run's sensor.messages (refuse_unfit)."""
    from i2sl.artefacts.c_controller import CController
    from i2sl.artefacts.export_c import build_shared, export_c
    from i2sl.artefacts.export_onnx import export_onnx
    from i2sl.artefacts.onnx_controller import OnnxController

    if kind == "c" and shutil.which("gcc") is None:
        pytest.skip("needs the system gcc")
    _, npz = _export(tmp_path, "set-raw")
    if kind == "exported":
        cls, path = OnboardController, npz
    elif kind == "onnx":
        cls, path = OnnxController, export_onnx(npz, tmp_path / "c.onnx", radio="x")
    else:
        header, source = export_c(npz, tmp_path / "c", radio="x")
        build_shared(source, tmp_path / "c" / "libi2sl_controller.so")
        cls, path = CController, tmp_path / "c"
    fit = {"vmax_ms": 2.0, "followers": F, "floor_dbm": FLOOR, "hint": "i2sl export"}
    assert cls.load(path, **fit, messages=True).messages
    with pytest.raises(UserError, match="sensor.messages=true, 12 channels per reading"):
        cls.load(path, **fit, messages=False)


@needs_gcc
def test_a_library_rebuilt_at_the_same_path_is_the_new_code(windows, tmp_path) -> None:
    """A 12-channel C build written where a 4-channel one was loaded before runs as the 12-channel model."""
    from i2sl.artefacts.c_controller import CController
    from i2sl.artefacts.export_c import build_shared, export_c

    torch.manual_seed(0)
    cfg = ModelConfig(name="set", hidden=8, layers=1, activation="tanh", dropout=0.0, angle_encoding="raw")
    four = I2SLNet(cfg, FeatureLayout(encoding="raw", history=H, followers=F, floor_dbm=FLOOR)).eval()
    header, source = export_c(export_net(tmp_path / "four.npz", four, cfg, vmax_ms=2.0, source={}), tmp_path / "c",
                              radio="x")
    lib = build_shared(source, tmp_path / "c" / "lib.so")
    CController(lib, header).command(ReadingWindow(np.ascontiguousarray(windows[0][..., :4])))
    net, npz = _export(tmp_path, "set-sincos-split")
    header, source = export_c(npz, tmp_path / "c", radio="x")  # the same paths
    ctrl = CController(build_shared(source, tmp_path / "c" / "lib.so"), header)
    assert _compare(ctrl, net, windows) <= TOL
