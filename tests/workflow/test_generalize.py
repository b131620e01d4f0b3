"""`i2sl generalize` on a tiny config: cells from override lists, same seeds per cell, the table."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from i2sl.config.compose import load_config
from i2sl.errors import UserError
from i2sl.workflow.generalize import cell_configs, summarize


@pytest.fixture
def cli():  # noqa: ANN201
    from i2sl.cli.main import app

    runner = CliRunner()
    return lambda *args: runner.invoke(app, list(args))


def _set_model(cwd: Path, name: str = "set") -> None:
    """A real checkpoint of iteration 1 (a small random network trained for F = 6)."""
    from i2sl.policy.checkpoint import model_path, save_checkpoint
    from i2sl.policy.config import ModelConfig
    from i2sl.policy.features import FeatureLayout
    from i2sl.policy.models import I2SLNet

    cfg = ModelConfig(name=name, hidden=8, pooling="sum" if name == "set" else "mean")
    layout = FeatureLayout(encoding="raw", history=cfg.history, followers=6, floor_dbm=-105.0)
    save_checkpoint(model_path(cwd / "models", 1), I2SLNet(cfg, layout), cfg, {})


def test_default_cells_are_override_lists_of_the_table() -> None:
    cfg, _ = load_config([])
    cells = cell_configs(cfg, [])
    assert {c.swarm.followers for c in cells.values()} == {3, 6, 10, 20}
    assert {c.swarm.spawn for c in cells.values()} == {"line", "random"}
    assert all(c.experiment.flights == cfg.generalize.flights and not c.experiment.record for c in cells.values())
    # the command's overrides come first, a cell's own win
    cells = cell_configs(cfg, ["swarm.followers=4", "seed=3"])
    assert cells["F10-line"].swarm.followers == 10 and cells["F10-line"].seed == 3


def test_a_bad_cell_names_itself() -> None:
    cfg, _ = load_config([])
    import dataclasses

    bad = dataclasses.replace(cfg, generalize=dataclasses.replace(cfg.generalize, cells={"x": ["swarm.nope=1"]}))
    with pytest.raises(UserError, match="generalize cell 'x': swarm.nope: unknown config key"):
        cell_configs(bad, [])


def test_generalize_tiny(cli, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    _set_model(tmp_path)
    res = cli("generalize", "generalize.flights=2", "generalize.only=[F3-line,F10-line]", "leader.repeats=1",
              "experiment.max_duration_s=30", "out=g")
    assert res.exit_code == 0, res.output
    flights = pd.read_parquet(tmp_path / "g" / "flights.parquet")
    summary = pd.read_parquet(tmp_path / "g" / "summary.parquet")
    assert len(flights) == 2 * 2 * 2  # flights x cells x controllers
    assert list(summary.cell) == ["F3-line", "F3-line", "F10-line", "F10-line"]
    assert list(summary.controller) == ["learned", "oracle"] * 2
    assert list(summary.followers) == [3, 3, 10, 10]
    for _, g in flights.groupby("cell"):  # every controller flies the cell's seeds
        seeds = {c: list(s.seed) for c, s in g.groupby("controller")}
        assert seeds["learned"] == seeds["oracle"]
    assert (summary[summary.controller == "oracle"].d_min_vs_oracle == 0).all()
    text = (tmp_path / "g" / "generalize.md").read_text()
    assert "| F10-line | 10 | line | zigzag | learned | 2 |" in text
    assert summary.collision_flights.equals(summarize(flights).collision_flights)


def test_generalize_refuses_a_paper_model_at_another_size(cli, tmp_path: Path,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    _set_model(tmp_path, "paper")
    before = {p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*")}
    res = cli("generalize", "generalize.only=[F6-line,F3-line]")
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert res.exit_code == 2 and len(lines) == 1, res.output
    assert "generalize cell 'F3-line'" in lines[0] and "cannot fly swarm.followers=3" in lines[0]
    assert {p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*")} == before
