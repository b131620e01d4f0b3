"""Measured data end to end on the real MILUV excerpt (skipped, saying why, where it is absent).

``$I2SL_REAL_DIR`` (default ``<repo>/../shared/real``) holds ``miluv/<experiment>/``; nothing of it
is copied into the repository.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from i2sl.cli.main import app
from i2sl.config.compose import CONF_DIR, load_config
from i2sl.data.readings_log import read_log
from i2sl.workflow.build import trained_radio
from i2sl.workflow.deployment.replay import replay_commands
from i2sl.workflow.measured import fit as fitmod
from i2sl.workflow.measured.check import run_radio_check
from i2sl.workflow.measured.compare import run_replay_compare
from i2sl.workflow.measured.imports import run_import
from i2sl.workflow.measured.tables import read_ranges, read_truth

REAL = Path(os.environ.get("I2SL_REAL_DIR", Path(__file__).resolve().parents[2] / ".." / "shared" / "real")) / "miluv"
C3, C1 = REAL / "cirObstacles_3_random_0", REAL / "cirObstacles_1_random3_0"


@pytest.fixture(scope="module")
def imported(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    if not (C3.is_dir() and C1.is_dir()):
        pytest.skip(f"the MILUV excerpt is absent: {REAL} (set I2SL_REAL_DIR to the directory holding miluv/)")
    root = tmp_path_factory.mktemp("real")
    cfg, _ = load_config(["sensor=uwb"])
    out = {}
    for name, src in (("c3", C3), ("c1", C1)):
        out[name] = root / f"{name}.parquet"
        run_import(cfg, "miluv", src, out[name], leader="ifo001")
    return out


def test_committed_profiles_are_what_the_fit_gives(imported: dict[str, Path]) -> None:
    base, _ = load_config(["sensor=uwb"])
    for log, kind, name in ((imported["c3"], "inter", "miluv"), (imported["c1"], "anchor", "miluv_anchor")):
        summary = fitmod.fit_summary(fitmod.select(read_ranges(log), kind, log))
        source = f"`i2sl radio-fit {log.name} --kind {kind} --name {name}` (miluv {(C3 if kind == 'inter' else C1).name})"
        assert fitmod.profile_yaml(name, base.sensor, summary, source) == (CONF_DIR / "sensor" / f"{name}.yaml").read_text()
        cfg, _ = load_config([f"sensor={name}"])  # the profile flies
        assert cfg.sensor.uwb.range_sigma_m == pytest.approx(summary["fit"]["sigma_m"], rel=1e-3)


def test_fit_writes_report_and_profile(imported: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "conf" / "sensor").mkdir(parents=True)
    monkeypatch.setattr(fitmod, "CONF_DIR", tmp_path / "conf")
    cfg, _ = load_config(["sensor=uwb"])
    out = tmp_path / "fit"
    out.mkdir()
    r = fitmod.run_radio_fit(cfg, imported["c3"], "inter", "test_fit", out)
    assert {"error_hist.png", "qq.png", "error_vs_distance.png", "intervals.png", "report.md", "fit.json"} <= {
        p.name for p in out.iterdir()}
    assert Path(r["profile"]) == tmp_path / "conf" / "sensor" / "test_fit.yaml"
    f = json.loads((out / "fit.json").read_text())["fit"]
    assert 0.10 < f["sigma_m"] < 0.25 and abs(f["bias_m"] + 3 * f["bias_per_m"]) < 0.1


@pytest.mark.parametrize(("args", "expected"), [
    (["--kind", "side"], "--kind side: must be one of inter, anchor"),
    (["--name", "uwb"], "is a hand-written profile"),
    (["--name", "Bad-Name"], "a profile name is lower-case"),
])
def test_radio_fit_bad_input(imported: dict[str, Path], tmp_path: Path, args: list[str], expected: str) -> None:
    res = CliRunner().invoke(app, ["radio-fit", str(imported["c3"]), *args, f"out={tmp_path / 'o'}",
                                   f"paths.runs={tmp_path / 'runs'}"])
    assert res.exit_code == 2 and expected in " ".join(res.output.split()), res.output
    assert not (tmp_path / "o").exists() and not any(p.is_file() for p in (tmp_path / "runs").rglob("*"))


def test_radio_fit_refuses_a_log_without_its_ranges(tmp_path: Path) -> None:
    res = CliRunner().invoke(app, ["radio-fit", str(tmp_path / "x.parquet"), f"paths.runs={tmp_path / 'runs'}"])
    assert res.exit_code == 2 and "x.ranges.parquet: no such file" in " ".join(res.output.split())


def test_sim_against_real(imported: dict[str, Path], tmp_path: Path) -> None:
    cfg, _ = load_config(["sensor=uwb"])
    r = run_radio_check(cfg, imported["c3"], ["uwb", "miluv"], tmp_path)
    rows = {row["radio"]: row for row in r["rows"]}
    assert rows["measured"]["loss_rate"] > 0.8  # the excerpt is sparse
    assert rows["miluv"]["ks_error"] < rows["uwb"]["ks_error"]  # the fit is closer than today's profile
    assert abs(rows["miluv"]["loss_rate"] - rows["measured"]["loss_rate"]) < 0.02
    assert (tmp_path / "check.md").read_text().startswith("Simulated radios")


def test_replay_real_log_through_the_inverted_baseline(imported: dict[str, Path], tmp_path: Path) -> None:
    log = read_log(imported["c3"])
    cfg, _ = load_config(["sensor=uwb", "controller=inverted", f"swarm.followers={log.followers}"])
    cmd, readings, name = replay_commands(cfg, log)
    assert name == "inverted" and np.isfinite(cmd).all()
    assert np.linalg.norm(cmd, axis=-1).max() <= cfg.flocking.vmax_ms + 1e-6
    r = run_replay_compare(cfg, imported["c3"], ["inverted"], tmp_path)
    assert [row["follower"] for row in r["rows"]] == [1, 2] and r["open_loop"]
    truth = read_truth(imported["c3"])
    assert truth.pos.shape == (log.steps, 3, 3)


def test_trained_radio_note(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import i2sl.policy.checkpoint as ck
    from i2sl.artefacts.layout import model_path

    cfg, _ = load_config(["sensor=realistic", "controller=learned", "iteration=3", f"paths.models={tmp_path}"])
    path = model_path(tmp_path, 3)
    assert trained_radio(cfg) is None  # no model: the loader says so, not this note
    path.parent.mkdir(parents=True)
    path.write_bytes(b"")
    paper, _ = load_config(["sensor=paper"])
    from dataclasses import asdict

    monkeypatch.setattr(ck, "read_header", lambda p: {"meta": {"config": {"sensor": asdict(paper.sensor)}}})
    note = trained_radio(cfg)
    assert note["trained"] == "paper" and note["flown"] == "realistic" and "sensor=paper" in note["message"]
    same, _ = load_config(["sensor=paper", "controller=learned", "iteration=3", f"paths.models={tmp_path}"])
    assert trained_radio(same) is None
    other, _ = load_config(["sensor=paper", "sensor.noise_sigma_db=2", "controller=learned", "iteration=3",
                            f"paths.models={tmp_path}"])
    assert "sensor.noise_sigma_db 6.0 -> 2.0" in trained_radio(other)["message"]
    oracle, _ = load_config(["sensor=realistic", "controller=oracle", "iteration=3", f"paths.models={tmp_path}"])
    assert trained_radio(oracle) is None


def test_the_trained_radio_warning_is_a_line_of_the_flight_and_recorded(tmp_path: Path,
                                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    """A model trained under sensor=paper flown under sensor=realistic: the run flies, prints the warning
    as one of its lines (not on its own) and records it in metrics.json."""
    from dataclasses import asdict

    import torch

    from i2sl.artefacts.layout import model_path
    from i2sl.policy.checkpoint import save_checkpoint
    from i2sl.policy.config import ModelConfig
    from i2sl.policy.features import FeatureLayout
    from i2sl.policy.models import I2SLNet

    torch.manual_seed(0)
    paper, _ = load_config(["sensor=paper"])
    mcfg = ModelConfig(name="set", hidden=8, activation="silu", angle_encoding="sincos")
    net = I2SLNet(mcfg, FeatureLayout(encoding="sincos", history=5, followers=6, floor_dbm=-105.0))
    save_checkpoint(model_path(tmp_path / "models", 1), net, mcfg,
                    {"iteration": 1, "config": {"sensor": asdict(paper.sensor)}})
    monkeypatch.chdir(tmp_path)
    res = CliRunner().invoke(app, ["zigzag", "controller=learned", "iteration=1", "sensor=realistic", "out=fly",
                                   "experiment.max_duration_s=3", "experiment.record=false", "experiment.figures=false"])
    assert res.exit_code == 0, res.output
    lines = res.output.splitlines()
    assert lines[0].startswith(f"warning: the model {model_path('models', 1)} was trained under sensor=paper; "
                               "this run flies sensor=realistic"), res.output
    assert lines[-1] == "output: fly"
    note = json.loads((tmp_path / "fly" / "metrics.json").read_text())["trained_radio"]
    assert note["trained"] == "paper" and note["flown"] == "realistic" and "noise_sigma_db" in note["differs"]


def test_replay_compare_of_the_ekf_with_messages_and_the_fitted_radio(tmp_path: Path) -> None:
    """Range only with the messages: the EKF on the real log, its (b) and its (c) on the fitted radio with the
    run's channels (messages, no angles); the log's flag reaches compare.json."""
    if not C3.is_dir():
        pytest.skip(f"the MILUV excerpt is absent: {REAL} (set I2SL_REAL_DIR to the directory holding miluv/)")
    cfg, _ = load_config(["sensor=uwb_twr", "platform=crazyflie", "swarm.followers=2"])
    log = run_import(cfg, "miluv", C3, tmp_path / "c3m.parquet", leader="ifo001", messages=True)["log"]
    r = run_replay_compare(cfg, Path(log), ["ekf"], tmp_path, also="miluv")
    assert r["messages"] == "from_truth" and r["angles"] == "none"
    assert [row["follower"] for row in r["rows"]] == [1, 2]
    for row in r["rows"]:  # the fitted radio's sparse readings move the EKF as the real ones do, dense ones less so
        assert row["vs_also"][0] < row["vs_oracle"][0] and row["sim_vs_oracle"][0] < row["vs_oracle"][0]
    assert "Messages and own state from the truth track" in (tmp_path / "compare.md").read_text()
