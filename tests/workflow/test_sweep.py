"""`i2sl train -m a=1,2 b=x,y`: the cartesian product, each a ledger run, one table."""

import json

import pandas as pd
from typer.testing import CliRunner

from i2sl.cli.main import app


def test_train_sweep_runs_every_combination(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    paths = [f"paths.datasets={tmp_path / 'd'}", f"paths.models={tmp_path / 'm'}", f"paths.runs={tmp_path / 'r'}"]
    runner = CliRunner()
    small = ["iteration.episodes=2", "iteration.worlds=2", "experiment.max_duration_s=6", "collect.rrd_episodes=0"]
    assert runner.invoke(app, ["collect", "iteration=1", *small, *paths]).exit_code == 0
    assert runner.invoke(app, ["aggregate", "iteration=1", *paths]).exit_code == 0
    quick = ["trainer.max_epochs=1", "evaluate.flights=1", "evaluate.experiments=[zigzag]", "evaluate.spawns=[line]",
             "experiment.max_duration_s=8", "sim.takeoff=instant"]
    res = runner.invoke(app, ["train", "-m", "model.hidden=8,16", "trainer.lr=1e-3,3e-4", *quick, *paths])
    assert res.exit_code == 0, res.output
    sweeps = list((tmp_path / "r").glob("sweep-*/sweep.csv"))
    assert len(sweeps) == 1
    table = pd.read_csv(sweeps[0])
    assert len(table) == 4 and table.val_loss.notna().all()
    assert set(table.overrides) == {f"model.hidden={h} trainer.lr={lr}" for h in (8, 16) for lr in (0.001, 0.0003)}
    index = pd.read_json(tmp_path / "r" / "index.jsonl", lines=True)
    assert (index.command == "train").sum() == 4 and (index.command == "evaluate").sum() == 4
    ov = [json.loads((tmp_path / "r" / f"{i}.json").read_text())["overrides"] for i in index[index.command == "train"].id]
    assert all(any(o.startswith("paths.models=") and "combo" in o for o in x) for x in ov)
