"""The readings log's optional state columns: a 12-channel log reads back exactly, replays through every
controller (12 channels to one that reads the messages, 4 to any other), and a 4-channel log given to a
controller that reads the messages is one line, exit 2, nothing written."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from i2sl.contracts.readings import MESSAGE, OWN, VALID
from i2sl.data import schema as S
from i2sl.data.readings_log import log_table, read_log, write_log
from i2sl.errors import UserError

TWR = ["sensor=uwb_twr", "sensor.relative_ekf=false"]  # range only, with messages, no relative filter (12 channels)


def _cli():  # noqa: ANN202
    from i2sl.cli.main import app

    runner = CliRunner()
    return lambda *args: runner.invoke(app, list(args))


def _floor() -> float:
    from i2sl.config.compose import load_config

    return load_config(TWR)[0].sensor.sensitivity_dbm


def synthetic12(steps: int = 20, followers: int = 2, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(T,) times at 10 Hz and (T, F, F + 1, 12) readings as the contract has them: a range-only radio, the
    message 0 where lost, the own state the same in every reading of one follower at one step."""
    rng = np.random.default_rng(seed)
    r = np.zeros((steps, followers, followers + 1, 12), np.float32)
    r[..., 0] = rng.uniform(-60.0, -20.0, r.shape[:-1])
    r[..., VALID] = rng.uniform(size=r.shape[:-1]) > 0.3
    r[..., MESSAGE] = rng.normal(size=(*r.shape[:-1], 4)) * r[..., VALID, None]
    r[..., OWN] = rng.normal(size=(steps, followers, 1, 4))
    return np.arange(steps) * 0.1, r


@pytest.fixture(scope="module")
def models(tmp_path_factory) -> Path:
    """models/iter1: a small random set network that reads the messages; iter2: one that does not."""
    import torch

    from i2sl.artefacts.layout import model_path
    from i2sl.policy.checkpoint import save_checkpoint
    from i2sl.policy.config import ModelConfig
    from i2sl.policy.features import FeatureLayout
    from i2sl.policy.models import I2SLNet

    root = tmp_path_factory.mktemp("replay-messages")
    torch.manual_seed(0)
    cfg = ModelConfig(name="set", hidden=8, activation="silu", angle_encoding="sincos")
    for it, messages in ((1, True), (2, False)):
        layout = FeatureLayout(encoding="sincos", history=5, followers=2, floor_dbm=_floor(), messages=messages)
        save_checkpoint(model_path(root / "models", it), I2SLNet(cfg, layout), cfg, {"iteration": it})
    return root


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_12_channel_log_reads_back_bit_for_bit(suffix: str, tmp_path: Path) -> None:
    t, r = synthetic12(steps=6, followers=3)
    table = log_table(t, r)
    assert table.schema.names == [*S.READINGS_COLUMNS, *S.READINGS_STATE_COLUMNS]
    log = read_log(write_log(tmp_path / f"log{suffix}", table))
    assert log.messages and log.followers == 3 and np.array_equal(log.t_s, t)
    back = log.readings(-105.0)
    own = np.arange(3)
    keep = np.ones(r.shape[:3], bool)
    keep[:, own, own + 1] = False
    assert back.shape == r.shape and np.array_equal(back[keep], r[keep])
    self_reading = back[:, own, own + 1]  # lost, its own state kept (i2sl.contracts.readings.lose)
    assert (self_reading[..., :8] == np.float32([-105.0] + [0] * 7)).all()
    assert np.array_equal(self_reading[..., OWN], r[:, own, own + 1][..., OWN])
    four = read_log(write_log(tmp_path / f"four{suffix}", log_table(t, r[..., :4])))  # without: 4 channels
    assert not four.messages and np.array_equal(four.readings(-105.0)[keep], r[..., :4][keep])


def test_a_log_with_some_state_columns_or_two_own_states_is_refused(tmp_path: Path) -> None:
    t, r = synthetic12(steps=4)
    table = log_table(t, r)
    path = write_log(tmp_path / "some.csv", table.drop_columns(["msg_vx_mps", "own_height_m"]))
    with pytest.raises(UserError, match="has state columns but no msg_vx_mps, own_height_m"):
        read_log(path)
    df = table.to_pandas()
    df.loc[1, "own_vx_mps"] += 1.0  # row 2: follower 1's second row of step 0
    path = write_log(tmp_path / "two.csv", log_table(t, r).from_pandas(df, preserve_index=False))
    with pytest.raises(UserError, match="row 2: follower 1's own state differs from its row 1"):
        read_log(path)


@pytest.mark.parametrize("args", [["controller=ekf"], ["controller=learned", "iteration=1"]],
                         ids=["ekf", "a messages-trained model"])
def test_a_4_channel_log_is_refused_for_a_controller_that_reads_messages(args, models, monkeypatch) -> None:
    monkeypatch.chdir(models)
    t, r = synthetic12()
    write_log(Path("four.parquet"), log_table(t, r[..., :4]))
    out = Path(f"out-{args[0].split('=')[1]}-{len(args)}")
    res = _cli()("replay", "four.parquet", *args, *TWR, f"out={out}")
    assert res.exit_code == 2, res.output
    line = " ".join(res.output.split())
    assert (f"four.parquet: {args[0]} needs the message columns msg_vx_mps, msg_vy_mps, msg_yaw_rate_radps, "
            "msg_height_m, own_vx_mps") in line, res.output
    assert "this log has only the 4 radio channels" in line
    assert len(res.output.strip().splitlines()) <= 3 and "Traceback" not in res.output
    assert not out.exists() and not list(Path().glob(f".tmp-{out.name}*"))


@pytest.mark.parametrize(("args", "channels"), [
    (["controller=ekf", *TWR], 12),
    (["controller=learned", "iteration=1", *TWR], 12),
    (["controller=learned", "iteration=2", *TWR, "sensor.messages=false"], 4),
], ids=["ekf", "a messages-trained model", "a model without messages"])
def test_a_12_channel_log_replays_through_every_controller(args, channels, models, monkeypatch) -> None:
    monkeypatch.chdir(models)
    t, r = synthetic12()
    write_log(Path("twelve.csv"), log_table(t, r))
    out = Path(f"out12-{channels}-{len(args)}-{args[0].split('=')[1]}")
    res = _cli()("replay", "twelve.csv", *args, f"out={out}", "experiment.record=false")
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["channels"] == channels and summary["steps"] == 20
    assert math.isfinite(summary["max_speed_ms"])


def test_a_flight_with_messages_replays_through_the_ekf_exactly(tmp_path, monkeypatch) -> None:
    """zigzag under sensor=uwb_twr -> i2sl readings (the 12-channel log) -> replay: the flight's commands."""
    import pandas as pd

    monkeypatch.chdir(tmp_path)
    cli = _cli()
    fly = ["controller=ekf", *TWR, "platform=crazyflie", "swarm.followers=3"]
    res = cli("zigzag", *fly, "experiment.max_duration_s=10", "experiment.record=false", "experiment.figures=false",
              "out=fly")
    assert res.exit_code == 0, res.output
    res = cli("readings", "fly", "--out", "log.parquet")
    assert res.exit_code == 0, res.output
    assert read_log(Path("log.parquet")).messages
    res = cli("replay", "log.parquet", *fly, "out=rep")
    assert res.exit_code == 0, res.output
    df = pd.read_parquet("fly/flight.parquet")
    df = df[df.agent > 0].sort_values(["step", "agent"])
    want = df[[S.CMD_VX, S.CMD_VY, S.CMD_VZ]].to_numpy().reshape(-1, 3, 3)
    got = pd.read_parquet("rep/setpoints.parquet")[[S.CMD_VX, S.CMD_VY, S.CMD_VZ]].to_numpy().reshape(-1, 3, 3)
    flying = slice(50, None)  # after the leader's 5 s head start (the flight's followers hover by rule)
    assert got.shape == want.shape and np.abs(want[flying]).max() > 0.05
    assert np.array_equal(got[flying], want[flying])


def test_a_flight_of_a_model_reading_the_gaussian_sum_replays_exactly(tmp_path, monkeypatch) -> None:
    """sensor=uwb_twr (15 channels, the Gaussian sum in 12..14): the readings log keeps the 12, and the
    replay runs each follower's filter over them again, so the model gives the flight's commands."""
    import pandas as pd
    import torch

    from i2sl.artefacts.layout import model_path
    from i2sl.config.compose import load_config
    from i2sl.policy.checkpoint import save_checkpoint
    from i2sl.policy.config import ModelConfig
    from i2sl.policy.features import FeatureLayout
    from i2sl.policy.models import I2SLNet

    monkeypatch.chdir(tmp_path)
    fly = ["controller=learned", "iteration=1", "platform=crazyflie", "sensor=uwb_twr", "swarm.followers=3"]
    floor = load_config(fly)[0].sensor.sensitivity_dbm
    torch.manual_seed(0)
    cfg = ModelConfig(name="set", hidden=8, activation="tanh", angle_encoding="sincos", pooling="mean")
    layout = FeatureLayout(encoding="sincos", history=5, followers=3, floor_dbm=floor, messages=True, ekf=True,
                           relative_filter="gsf")
    save_checkpoint(model_path(Path("models"), 1), I2SLNet(cfg, layout), cfg, {"iteration": 1})
    cli = _cli()
    res = cli("zigzag", *fly, "experiment.max_duration_s=10", "experiment.record=false", "experiment.figures=false",
              "out=fly")
    assert res.exit_code == 0, res.output
    res = cli("readings", "fly", "--out", "log.parquet")
    assert res.exit_code == 0, res.output
    res = cli("replay", "log.parquet", *fly, "out=rep")
    assert res.exit_code == 0, res.output
    assert json.loads(Path("rep/summary.json").read_text())["channels"] == 15
    df = pd.read_parquet("fly/flight.parquet")
    df = df[df.agent > 0].sort_values(["step", "agent"])
    want = df[[S.CMD_VX, S.CMD_VY, S.CMD_VZ]].to_numpy().reshape(-1, 3, 3)
    got = pd.read_parquet("rep/setpoints.parquet")[[S.CMD_VX, S.CMD_VY, S.CMD_VZ]].to_numpy().reshape(-1, 3, 3)
    flying = slice(50, None)
    assert got.shape == want.shape and np.abs(want[flying]).max() > 0.01
    np.testing.assert_allclose(got[flying], want[flying], atol=1e-5)
    res = cli("replay", "log.parquet", *fly, "sensor.relative_filter=ekf", "out=rep-ekf")
    assert res.exit_code == 2 and "sensor.relative_filter=gsf" in res.output, res.output
    assert not Path("rep-ekf").exists()
