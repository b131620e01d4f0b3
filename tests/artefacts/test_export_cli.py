"""`i2sl export` and flying the exported file through the CLI; its bad inputs: one line, exit 2, nothing written."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from i2sl.artefacts.layout import controller_path


@pytest.fixture
def cli():  # noqa: ANN201
    from i2sl.cli.main import app

    runner = CliRunner()
    return lambda *args: runner.invoke(app, list(args))


def _checkpoint(cwd: Path, iteration: int = 1) -> Path:
    """A real checkpoint (small random set network) at models/iter<i>/model.safetensors."""
    import torch

    from i2sl.artefacts.layout import model_path
    from i2sl.policy.checkpoint import save_checkpoint
    from i2sl.policy.config import ModelConfig
    from i2sl.policy.features import FeatureLayout
    from i2sl.policy.models import I2SLNet

    torch.manual_seed(0)
    cfg = ModelConfig(name="set", hidden=8, activation="silu", angle_encoding="sincos")
    net = I2SLNet(cfg, FeatureLayout(encoding="sincos", history=5, followers=6, floor_dbm=-105.0))
    return save_checkpoint(model_path(cwd / "models", iteration), net, cfg, {"iteration": iteration})


def _tamper(path: Path) -> None:
    with np.load(path, allow_pickle=False) as npz:
        data = {k: npz[k] for k in npz.files}
    data["f2.w1"] = data["f2.w1"] * np.float32(1.01)
    np.savez(path, **data)


def _snapshot(root: Path) -> set[str]:
    return {p.relative_to(root).as_posix() for p in root.rglob("*")}


def test_export_writes_a_loadable_controller(cli, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    _checkpoint(tmp_path)
    res = cli("export", "iteration=1")
    assert res.exit_code == 0, res.output
    path = controller_path("models", 1)
    assert path.is_file() and f"output: {path}" in res.output
    assert not list(path.parent.glob(".*tmp*"))  # written atomically, no temporary left
    from i2sl.artefacts.onboard import load_onboard_net

    assert load_onboard_net(path).kind == "set"
    res = cli("zigzag", "controller=exported", "iteration=1", "experiment.max_duration_s=8",
              "experiment.record=false", "experiment.figures=false", "out=fly")
    assert res.exit_code == 0, res.output
    assert "controller exported" in res.output
    assert cli("verify", str(path)).exit_code == 0
    _tamper(path)
    res = cli("verify", str(path))
    assert res.exit_code == 1 and "sha256" in res.output


@pytest.mark.parametrize(("argv", "needle", "prepare"), [
    (["export", "iteration=3"], "no model for iteration 3: models/iter3/model.safetensors is missing", None),
    (["zigzag", "controller=exported", "iteration=1"], "no exported controller: models/iter1/controller.npz is "
     "missing (run `i2sl export iteration=1`)", None),
    (["zigzag", "controller=distilled", "iteration=1"], "models/iter1/controller_small.npz is missing", None),
    (["zigzag", "controller=exported", "iteration=1"], "content does not match the recorded sha256", "tampered"),
    (["zigzag", "controller=exported", "iteration=1"], "not a readable i2sl controller file", "truncated"),
    (["evaluate", "iteration=1", "evaluate.controllers=[exported,oracle]"], "does not match the recorded sha256",
     "tampered"),
], ids=["export missing iteration", "fly a missing export", "fly a missing distilled export",
        "fly a tampered export", "fly a truncated export", "evaluate a tampered export"])
def test_bad_input_is_one_line_exit_2_nothing_written(argv, needle, prepare, cli, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    if prepare:
        _checkpoint(tmp_path)
        assert cli("export", "iteration=1").exit_code == 0
        path = controller_path("models", 1)
        if prepare == "tampered":
            _tamper(path)
        else:
            path.write_bytes(path.read_bytes()[:1000])
        import shutil

        shutil.rmtree(tmp_path / "runs")  # the export's own run record: not part of this case
    before = _snapshot(tmp_path)
    res = cli(*argv)
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert res.exit_code == 2, res.output
    assert len(lines) == 1 and lines[0].startswith("error: "), res.output
    assert needle in lines[0], lines[0]
    assert _snapshot(tmp_path) == before


def test_export_format_onnx_flies_through_onnx_runtime(cli, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    _checkpoint(tmp_path)
    res = cli("export", "iteration=1", "format=onnx")
    assert res.exit_code == 0, res.output
    path = Path("models/iter1/controller.onnx")
    assert path.is_file() and f"output: {path}" in res.output and controller_path("models", 1).is_file()
    args = ["iteration=1", "experiment.max_duration_s=8", "experiment.record=false", "experiment.figures=false"]
    onnx_fly = cli("zigzag", "controller=onnx", *args, "out=fly-onnx")
    numpy_fly = cli("zigzag", "controller=exported", *args, "out=fly-npz")
    assert onnx_fly.exit_code == 0 and numpy_fly.exit_code == 0, onnx_fly.output + numpy_fly.output
    import pandas as pd

    a, b = pd.read_parquet("fly-onnx/flight.parquet"), pd.read_parquet("fly-npz/flight.parquet")
    from i2sl.data.schema import X, Y, Z

    assert len(a) == len(b) > 0 and np.abs(a[[X, Y, Z]].to_numpy() - b[[X, Y, Z]].to_numpy()).max() < 1e-3  # one flight


@pytest.mark.parametrize(("args", "message"), [
    (["format=nope"], "format='nope': must be one of ('npz', 'onnx', 'c')"),
    (["format=npz", "controller=distilled"], "controller=distilled: the distilled controller is written by"),
    (["format=onnx", "controller=distilled"], "no distilled controller: models/iter1/controller_small.npz is missing"),
    (["format=onnx", "iteration=2"], "no model for iteration 2"),
])
def test_bad_export_input_is_one_line_exit_2(args, message, cli, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    _checkpoint(tmp_path)
    before = _snapshot(tmp_path)
    res = cli("export", "iteration=1", *args)
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert res.exit_code == 2 and len(lines) == 1 and message in lines[0], res.output
    assert _snapshot(tmp_path) == before


def test_flying_a_missing_onnx_export_is_one_line(cli, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    _checkpoint(tmp_path)
    res = cli("zigzag", "controller=onnx", "iteration=1", "out=fly")
    expected = "no ONNX controller: models/iter1/controller.onnx is missing (run `i2sl export iteration=1 format=onnx`)"
    assert res.exit_code == 2 and expected in res.output, res.output


@pytest.mark.skipif(__import__("shutil").which("gcc") is None, reason="needs the system gcc")
def test_export_format_c_flies_the_compiled_library(cli, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    _checkpoint(tmp_path)
    res = cli("export", "iteration=1", "format=c")
    assert res.exit_code == 0, res.output
    assert Path("models/iter1/c/i2sl_controller.h").is_file() and Path("models/iter1/c/libi2sl_controller.so").is_file()
    args = ["iteration=1", "experiment.max_duration_s=8", "experiment.record=false", "experiment.figures=false"]
    assert cli("zigzag", "controller=c", *args, "out=fly-c").exit_code == 0
    assert cli("zigzag", "controller=exported", *args, "out=fly-npz").exit_code == 0
    import pandas as pd

    from i2sl.data.schema import X, Y, Z

    a, b = pd.read_parquet("fly-c/flight.parquet"), pd.read_parquet("fly-npz/flight.parquet")
    assert len(a) == len(b) > 0 and np.abs(a[[X, Y, Z]].to_numpy() - b[[X, Y, Z]].to_numpy()).max() < 1e-3
    other = cli("zigzag", "controller=c", *args, "sensor.sensitivity_dbm=-95", "out=fly-95")
    assert other.exit_code == 2 and "trained with sensor sensitivity -105.0 dBm" in other.output, other.output
    missing = cli("zigzag", "controller=c", "iteration=2", "out=fly2")
    assert missing.exit_code == 2 and "no C controller: models/iter2/c/libi2sl_controller.so is missing" in missing.output


@pytest.mark.skipif(__import__("shutil").which("gcc") is None, reason="needs the system gcc")
def test_a_12_channel_model_flies_exported_and_c_under_messages_and_is_refused_without(cli, tmp_path,
                                                                                     monkeypatch) -> None:
    """sensor.messages: the npz and C exports of a 12-channel checkpoint fly the torch model's flight;
    under a radio without messages each is refused in one line, exit 2."""
    import torch

    from i2sl.artefacts.layout import model_path
    from i2sl.policy.checkpoint import save_checkpoint
    from i2sl.policy.config import ModelConfig
    from i2sl.policy.features import FeatureLayout
    from i2sl.policy.models import I2SLNet

    monkeypatch.chdir(tmp_path)
    torch.manual_seed(0)
    cfg = ModelConfig(name="set", hidden=8, activation="silu", angle_encoding="sincos")
    layout = FeatureLayout(encoding="sincos", history=5, followers=6, floor_dbm=-105.0, messages=True)
    save_checkpoint(model_path(tmp_path / "models", 1), I2SLNet(cfg, layout), cfg, {"iteration": 1})
    twr = ["platform=crazyflie", "sensor=uwb_twr", "sensor.relative_ekf=false"]  # the 12 channels, no filter
    assert cli("export", "iteration=1", "format=c", *twr).exit_code == 0
    args = ["iteration=1", *twr,
            "experiment.max_duration_s=8", "experiment.record=false", "experiment.figures=false"]
    import pandas as pd

    from i2sl.data.schema import X, Y, Z

    runs = {}
    for name in ("learned", "exported", "c"):
        res = cli("zigzag", f"controller={name}", *args, f"out=fly-{name}")
        assert res.exit_code == 0, res.output
        runs[name] = pd.read_parquet(f"fly-{name}/flight.parquet")[[X, Y, Z]].to_numpy()
    assert len(runs["learned"]) > 0
    for name in ("exported", "c"):
        assert runs[name].shape == runs["learned"].shape and np.abs(runs[name] - runs["learned"]).max() < 1e-3
    for name in ("exported", "c"):  # platform=crazyflie's own radio: UWB with angles, no messages
        res = cli("zigzag", f"controller={name}", "iteration=1", "platform=crazyflie", f"out=no-{name}")
        lines = [ln for ln in res.output.splitlines() if ln.strip()]
        assert res.exit_code == 2 and len(lines) == 1 and "12 channels per reading" in lines[0], res.output
