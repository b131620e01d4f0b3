"""Transfer cells of `i2sl evaluate` (other physics), stacked flights, and the physics in dataset manifests."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

import i2sl.workflow.evaluation.evaluate as evaluate_mod
from i2sl.config.compose import load_config, sim_choice, to_yaml, transfer_sims
from i2sl.data.manifest import MANIFEST, version_physics
from i2sl.rollout.experiment import fly_experiment, fly_experiment_stacked
from i2sl.workflow.build import make_controller, world_from_config
from i2sl.workflow.evaluation.evaluate import cell_config, run_evaluate

# RotorPy is slow: one short zigzag (7 s, the followers fly 2 s of it), one flight per controller
TINY = ["evaluate.flights=2", "evaluate.experiments=[zigzag]", "evaluate.spawns=[line]",
        "evaluate.controllers=[oracle]", "evaluate.transfer=[rotorpy]", "evaluate.transfer_flights=1",
        "evaluate.transfer_controllers=[oracle,inverted]", "experiment.max_duration_s=7", "sim.takeoff=instant"]


def _evaluate(root: Path, name: str, *extra: str) -> tuple[pd.DataFrame, dict]:
    ov = [f"paths.runs={root / 'runs'}", *TINY, *extra]
    cfg, raw = load_config(ov)
    out = root / name
    out.mkdir()
    result = run_evaluate(cfg, to_yaml(raw), out, sim_name=sim_choice(ov), transfer=transfer_sims(cfg, ov))
    return pd.read_parquet(out / "metrics.parquet"), result


def test_transfer_rows_carry_their_sim_and_are_cached(tmp_path: Path, monkeypatch) -> None:  # noqa: ANN001
    df, result = _evaluate(tmp_path, "e1", "iteration=1")
    own, moved = df[~df.transfer], df[df.transfer]
    assert set(own.sim) == {"default"} and len(own) == 2 and set(own.controller) == {"oracle"}
    assert set(moved.sim) == {"rotorpy"} and sorted(moved.controller) == ["inverted", "oracle"]
    assert (moved.flight == 0).all()
    # another physics: the same spawn and leader path do not give the reduced model's distances
    assert not np.isclose(moved[moved.controller == "oracle"].d_max.iloc[0], own.d_max.iloc[0])
    summary = (tmp_path / "e1" / "summary.md").read_text()
    assert "## Transfer" in summary and "| rotorpy | oracle | zigzag | 1 |" in summary
    assert {r["controller"] for r in result["transfer"]["rows"]} == {"oracle", "inverted"}
    assert (tmp_path / "e1" / moved.rrd[moved.controller == "inverted"].iloc[0]).is_file()
    flown = []
    real = evaluate_mod.fly_experiment_stacked
    monkeypatch.setattr(evaluate_mod, "fly_experiment_stacked", lambda *a, **k: flown.append(1) or real(*a, **k))
    again, _ = _evaluate(tmp_path, "e2", "iteration=2")
    assert flown == []  # the transfer cell of the reference controllers comes from the cache
    pd.testing.assert_frame_equal(df.drop(columns="iteration"), again.drop(columns="iteration"))


def test_stacked_controllers_fly_the_same_spawns_as_one_controller_alone() -> None:
    cfg, _ = load_config(["experiment.max_duration_s=12", "sim.takeoff=instant", "evaluate.flights=2"])
    ccfg = cell_config(cfg, "zigzag", "random")
    world = world_from_config(ccfg)
    alone = fly_experiment(world, make_controller(ccfg, world, "oracle"), ccfg.experiment,
                           np.random.default_rng(3), 0)
    logs = fly_experiment_stacked(world, [make_controller(ccfg, world, "inverted"),
                                          make_controller(ccfg, world, "oracle")], ccfg.experiment,
                                  np.random.default_rng(3), 0)
    assert [g.controller for g in logs] == ["inverted", "oracle"] and logs[1].flights == 2
    # the oracle reads the truth and the reduced model without wind is deterministic: its flights
    # in the stack are exactly the ones flown alone from the same spawns
    np.testing.assert_array_equal(logs[1].pos, alone.pos[: len(logs[1].t)])
    assert not np.array_equal(logs[0].pos[:, :, 1:], logs[1].pos[:, :, 1:])  # another controller
    np.testing.assert_array_equal(logs[0].pos[0], logs[1].pos[0])  # from the same spawns


def test_transfer_sims_keep_the_runs_other_overrides() -> None:
    ov = ["recipe=paper", "sim.collision_distance_m=0.6", "evaluate.transfer=[rotorpy_gusty]"]
    cfg, _ = load_config(ov)
    sims = transfer_sims(cfg, ov)
    assert list(sims) == ["rotorpy_gusty"] and sims["rotorpy_gusty"].engine == "rotorpy"
    assert sims["rotorpy_gusty"].rotorpy.gust and not sims["rotorpy_gusty"].stop_at_leader_contact
    assert sims["rotorpy_gusty"].collision_distance_m == 0.6
    assert sim_choice(ov) == "default" and sim_choice(["sim=fitted"]) == "fitted"


@pytest.mark.parametrize(("argv", "needle"), [
    (["evaluate", "evaluate.transfer=[nope]"], "evaluate.transfer='nope': unknown sim option (choose from: "),
    (["evaluate", "evaluate.transfer=[default]"], "evaluate.transfer='default': is this evaluation's own sim=default"),
    (["evaluate", "evaluate.transfer_flights=0"], "evaluate.transfer_flights=0: must be >= 1"),
])
def test_bad_transfer_input_is_one_line_exit_2_and_writes_nothing(argv, needle, tmp_path, monkeypatch) -> None:  # noqa: ANN001
    from i2sl.cli.main import app

    monkeypatch.chdir(tmp_path)
    res = CliRunner().invoke(app, argv)
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert res.exit_code == 2, res.output
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], res.output
    assert list(tmp_path.iterdir()) == []


def test_manifests_record_the_physics_and_old_ones_still_read(tmp_path: Path, monkeypatch) -> None:  # noqa: ANN001
    from i2sl.cli.main import app

    monkeypatch.chdir(tmp_path)
    runner = CliRunner()
    for args in (["collect", "sim=first_order", "iteration.episodes=2", "iteration.worlds=2",
                  "experiment.max_duration_s=3", "collect.rrd_episodes=0"], ["aggregate", "sim=first_order"]):
        res = runner.invoke(app, args)
        assert res.exit_code == 0, res.output
    collected, aggregated = sorted((tmp_path / "datasets" / "i2sl").glob("v*"))
    m = json.loads((collected / MANIFEST).read_text())
    assert m["extra"]["physics"] == {"sim": "first_order", "engine": "reduced"}
    assert version_physics(m) == [{"sim": "first_order", "engine": "reduced", "recorded": True}]
    agg = json.loads((aggregated / MANIFEST).read_text())
    assert agg["extra"]["physics"] == [{"sim": "first_order", "engine": "reduced"}]
    old = {k: v for k, v in m.items()}
    old["extra"] = {k: v for k, v in m["extra"].items() if k != "physics"}
    assert version_physics(old) == [{"sim": None, "engine": "reduced", "recorded": False}]
    old["config"] = {**old["config"], "sim": {**old["config"]["sim"], "engine": "rotorpy"}}
    assert version_physics(old)[0]["engine"] == "rotorpy"


def test_transfer_cells_fly_the_controllers_the_radio_allows(tmp_path: Path) -> None:
    """Range-only UWB with messages: the inverted baseline asked for is left out, the EKF joins (as in
    the main cells, i2sl.config.controllers.for_radio), instead of the inverted baseline refusing the radio."""
    df, _ = _evaluate(tmp_path, "e1", "iteration=1", "platform=crazyflie", "sensor=uwb_twr")
    assert sorted(df[df.transfer].controller) == ["ekf", "oracle"]
