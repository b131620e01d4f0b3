"""Reference cells (oracle, inverted) are flown once per config and code, then reused."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

import i2sl.workflow.evaluation.evaluate as evaluate_mod
from i2sl.config.compose import load_config, to_yaml
from i2sl.workflow.evaluation.evalcache import cell_key
from i2sl.workflow.evaluation.evaluate import cell_config, run_evaluate

TINY = ["evaluate.flights=2", "evaluate.experiments=[zigzag]", "evaluate.spawns=[random]",
        "evaluate.controllers=[oracle,inverted]", "experiment.max_duration_s=15", "sim.takeoff=instant"]


def _evaluate(root: Path, name: str, *extra: str) -> pd.DataFrame:
    cfg, raw = load_config([f"paths.runs={root / 'runs'}", *TINY, *extra])
    out = root / name
    out.mkdir()
    run_evaluate(cfg, to_yaml(raw), out)
    return pd.read_parquet(out / "metrics.parquet")


def test_a_second_iteration_reuses_the_reference_cells_exactly(tmp_path: Path, monkeypatch) -> None:  # noqa: ANN001
    first = _evaluate(tmp_path, "e1", "iteration=1")
    flown = []
    real = evaluate_mod.fly_cell
    monkeypatch.setattr(evaluate_mod, "fly_cell", lambda *a, **k: flown.append(a[1:]) or real(*a, **k))
    second = _evaluate(tmp_path, "e2", "iteration=2")
    assert flown == []  # nothing flown again
    assert (second.iteration == 2).all()
    pd.testing.assert_frame_equal(first.drop(columns="iteration"), second.drop(columns="iteration"))
    assert sorted(p.name for p in (tmp_path / "e2").rglob("*.rrd")) == sorted(p.name for p in (tmp_path / "e1").rglob("*.rrd"))
    fresh = _evaluate(tmp_path, "e3", "iteration=2", "evaluate.cache=false")  # flown again: the same rows
    pd.testing.assert_frame_equal(fresh, second)


def test_the_key_changes_with_what_a_flight_reads_and_not_with_the_learning_side() -> None:
    base, _ = load_config(TINY)
    key = cell_key(cell_config(base, "zigzag", "random"), "oracle")
    for same in (["iteration=3"], ["trainer.lr=0.5"], ["beta.decay=0.1"]):
        cfg, _ = load_config([*TINY, *same])
        assert cell_key(cell_config(cfg, "zigzag", "random"), "oracle") == key, same
    for other in (["seed=1"], ["sensor=realistic"], ["flocking.k_sep=6.0"], ["evaluate.flights=3"]):
        cfg, _ = load_config([*TINY, *other])
        assert cell_key(cell_config(cfg, "zigzag", "random"), "oracle") != key, other
    assert cell_key(cell_config(base, "zigzag", "random"), "inverted") != key
    assert cell_key(cell_config(base, "zigzag", "line"), "oracle") != key


def test_cells_flown_in_two_worker_processes_give_the_same_rows(tmp_path: Path) -> None:
    one = _evaluate(tmp_path, "j1", "evaluate.cache=false", "evaluate.spawns=[line,random]")
    two = _evaluate(tmp_path, "j2", "evaluate.cache=false", "evaluate.spawns=[line,random]", "evaluate.jobs=2")
    assert len(one) == 8  # 2 spawns x 2 controllers x 2 flights
    pd.testing.assert_frame_equal(one.drop(columns="rrd"), two.drop(columns="rrd"))
    assert sorted(p.relative_to(tmp_path / "j2").as_posix() for p in (tmp_path / "j2").rglob("*.rrd")) == \
        sorted(p.relative_to(tmp_path / "j1").as_posix() for p in (tmp_path / "j1").rglob("*.rrd"))


def test_reference_only_flies_the_cached_cells_without_a_model_and_warms_the_cache(tmp_path: Path,
                                                                                  monkeypatch) -> None:  # noqa: ANN001
    # `make all`'s reference.done: learned and il4mrc are asked (the default list) but not flown, and
    # no model exists; a later evaluation of the same cells flies nothing again
    warm = _evaluate(tmp_path, "ref", "iteration=1", "evaluate.reference_only=true",
                     "evaluate.controllers=[learned,oracle,inverted,il4mrc]",
                     f"paths.models={tmp_path / 'no-models'}")
    assert sorted(set(warm.controller)) == ["inverted", "oracle"]
    flown = []
    real = evaluate_mod.fly_cell
    monkeypatch.setattr(evaluate_mod, "fly_cell", lambda *a, **k: flown.append(a[1:]) or real(*a, **k))
    later = _evaluate(tmp_path, "e3", "iteration=3")
    assert flown == []
    pd.testing.assert_frame_equal(warm.drop(columns="iteration"), later.drop(columns="iteration"))


def test_reference_only_with_nothing_cached_to_fly_is_an_evaluation_of_no_flights(tmp_path: Path) -> None:
    cfg, raw = load_config([f"paths.runs={tmp_path / 'runs'}", *TINY, "evaluate.reference_only=true",
                            "evaluate.cache=false"])
    (tmp_path / "out").mkdir()
    r = run_evaluate(cfg, to_yaml(raw), tmp_path / "out")
    assert r["flights"] == 0 and "evaluate.cache=false" in r["note"]
    assert not (tmp_path / "out" / "metrics.parquet").exists()
