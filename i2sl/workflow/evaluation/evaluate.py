"""`i2sl evaluate iteration=i`: the iteration's controller against the oracle and the sensor baseline.

K seeded flights per cell (experiment x spawn), every controller on the same seeds (so the same
spawns and sensor-noise streams), one row per flight in ``metrics.parquet``. ``evaluate.record``
chooses which flights get an .rrd (default: the first of each cell and every bad one);
``summary.md`` lists the worst flights and how to open or regenerate each (``i2sl review``).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from i2sl.config.controllers import for_radio
from i2sl.config.schema import I2SLConfig
from i2sl.errors import UserError
from i2sl.rollout.config import ExperimentConfig, LeaderConfig
from i2sl.rollout.experiment import (
    fly_experiment,
    fly_experiment_stacked,
    fly_experiments,
    shares_calls,
)
from i2sl.rollout.faults import check_fault_time
from i2sl.rollout.log import FlightLog
from i2sl.rollout.paths import LEADER_PATHS
from i2sl.sim.config import SimConfig
from i2sl.sim.metrics import flight_metrics
from i2sl.targets import target_fingerprint
from i2sl.workflow.build import make_controller, trained_radio, world_from_config
from i2sl.workflow.evaluation import evalcache
from i2sl.workflow.evaluation.summary import (
    failed_follower_columns,
    flight_summary,
    reference_rows,
    versus_reference,
)
from i2sl.workflow.evaluation.transfer import (
    reduced_rows,
    transfer_cell_dir,
    transfer_config,
    transfer_markdown,
    transfer_result,
    transfer_summary,
)
from i2sl.workflow.evaluation.worst import flights_to_record, is_bad, meets_bar, worst_markdown
from i2sl.workflow.seeding import derive_rng


def cell_config(cfg: I2SLConfig, experiment: str, spawn: str) -> I2SLConfig:
    """The config of one evaluation cell (leader path, flown its evaluation laps, and spawn replaced)."""
    leader = dataclasses.replace(cfg.leader, pilot=experiment, repeats=LEADER_PATHS[experiment].laps)
    exp = ExperimentConfig(name=experiment, flights=cfg.evaluate.flights, tail_s=cfg.experiment.tail_s,
                           max_duration_s=cfg.experiment.max_duration_s, record=record_policy(cfg) != "none",
                           figures=cfg.evaluate.figures)
    swarm = dataclasses.replace(cfg.swarm, spawn=spawn)
    assert isinstance(leader, LeaderConfig)
    return dataclasses.replace(cfg, leader=leader, experiment=exp, swarm=swarm)


def fly_cell(cfg: I2SLConfig, experiment: str, spawn: str, controller: str) -> tuple[I2SLConfig, FlightLog]:
    """Fly one cell's ``evaluate.flights`` flights with ``controller``: the cell config and the log.

    The generator depends only on the root seed and the cell, so every controller (and every
    later ``i2sl review``) flies the same spawns and sensor-noise streams.
    """
    ccfg = cell_config(cfg, experiment, spawn)
    world = world_from_config(ccfg)
    ctrl = make_controller(ccfg, world, controller, iteration=cfg.iteration.index)
    rng = derive_rng(cfg.seed, "evaluate", experiment, spawn)
    return ccfg, fly_experiment(world, ctrl, ccfg.experiment, rng, cfg.seed)


def record_policy(cfg: I2SLConfig) -> str:
    """``evaluate.record``, with the older ``evaluate.rrd=false`` meaning ``none``."""
    return cfg.evaluate.record if cfg.evaluate.rrd else "none"


def flight_rows(log: FlightLog, dt: float, **keys: object) -> pd.DataFrame:
    """One row per flight of a log, with the cell's keys."""
    fm = flight_metrics(log.metrics, log.alive, dt)
    df = pd.DataFrame({k: np.asarray(v) for k, v in fm.items()})
    df.insert(0, "flight", np.arange(log.flights))
    df.insert(1, "seed", log.seeds)
    for i, (k, v) in enumerate(keys.items()):
        df.insert(i, k, v)
    df["end_reason"] = log.end_reason
    if log.rejected is not None:
        df["rejected_setpoints"] = log.rejected
    df["failed_agent"] = log.failed_agent if log.failed_agent is not None else -1  # faults.*: -1 none
    return df


def faulted(df: pd.DataFrame) -> bool:
    """Whether the rows were flown with a failed follower (faults.*)."""
    return "failed_agent" in df and bool((df["failed_agent"] > 0).any())


def summarize(df: pd.DataFrame) -> pd.DataFrame:
    """The iteration table: per controller and cell, flights with collision/separation and medians."""
    keys = ["experiment", "spawn"]
    out = flight_summary(df, ["controller", *keys], extra=failed_follower_columns() if faulted(df) else None)
    versus_reference(out, reference_rows(out, keys))
    out["meets_bar"] = meets_bar(out)
    return out


def markdown_table(summary: pd.DataFrame) -> str:
    """summary.md's table."""
    head = ("| controller | experiment | spawn | flights | with collision (leader incl.) | follower pairs only "
            "| with separation | median d_min [m] | median d_max [m] | mean leader dist [m] | d_min vs oracle "
            "| d_max vs oracle | bar |")
    fault = "failed_collision_flights" in summary  # faults.*: collisions with / closest approach to the failed one
    floor = "floor_flights" in summary  # the metrics count floor contacts (not in older files)
    head += " with floor contact |" if floor else ""
    head += " with collision with the failed follower | closest to it [m] |" if fault else ""
    lines = [head, "|" + "---|" * (13 + floor + 2 * fault)]
    for _, r in summary.iterrows():
        lines.append(f"| {r.controller} | {r.experiment} | {r.spawn} | {r.flights} | {r.collision_flights} | "
                     f"{r.follower_collision_flights} | "
                     f"{r.separation_flights} | {r.median_d_min:.2f} | {r.median_d_max:.2f} | "
                     f"{r.mean_leader_distance:.2f} | {r.d_min_vs_oracle:+.0%} | {r.d_max_vs_oracle:+.0%} | "
                     f"{'yes' if r.meets_bar else 'no'} |"
                     + (f" {r.floor_flights} |" if floor else "")
                     + (f" {r.failed_collision_flights} | {r.min_failed_d_min:.2f} |" if fault else ""))
    return "\n".join(lines) + "\n"


def _record_cell(cfg: I2SLConfig, rows: pd.DataFrame, log: FlightLog, out: Path, cell_rel: str, title: str,
                 collision_m: float) -> None:
    """The .rrd files (``evaluate.record``) and figures of one flown cell under ``out / cell_rel``;
    sets ``rows["rrd"]`` to the recordings' paths relative to ``out``."""
    import i2sl.record as record  # each writer's library (rerun, matplotlib) only where it is used

    cell = out / cell_rel
    cell.mkdir(parents=True)
    recorded = flights_to_record(record_policy(cfg), is_bad(rows).to_numpy(), rows["d_min"].to_numpy(),
                                 cfg.evaluate.max_bad_records)
    for e in recorded:
        record.write_flight_rrd(cell / f"flight_{int(e):03d}.rrd", log, int(e), title=f"{title} flight {e}",
                         readings=cfg.evaluate.readings)
    rows["rrd"] = ""
    rows.loc[recorded, "rrd"] = [f"{cell_rel}/flight_{int(e):03d}.rrd" for e in recorded]
    if cfg.evaluate.figures:
        record.plot_trajectories(cell / "trajectory.png", log, 0, title=f"{title} spawn")
        record.plot_distances(cell / "distances.png", log, 0, title=f"{title} spawn", collision_m=collision_m)


def _cache_key(cfg: I2SLConfig, exp: str, spawn: str, name: str) -> str | None:
    """The reference cache's key of a cell (None: the cell is not cached)."""
    return (evalcache.cell_key(cell_config(cfg, exp, spawn), name)
            if cfg.evaluate.cache and name in evalcache.CACHED else None)


def _cached(cfg: I2SLConfig, key: str | None, cell: tuple[str, str, str], out: Path) -> pd.DataFrame | None:
    """A cell's rows (and files, into its directory) from the reference cache under ``key``, or None."""
    rows = evalcache.load(cfg.paths.cache_dir(), key, out / _cell_rel(cell)) if key else None
    if rows is not None:  # flown before by this code on this config: the same flights
        rows["iteration"] = cfg.iteration.index
    return rows


def _cell_rel(cell: tuple[str, str, str]) -> str:
    """A cell's directory under the evaluation's output."""
    return "-".join(cell)


def _fly_group(cfg: I2SLConfig, cells: list[tuple[str, str, str]], out: Path, tag: str) -> list[pd.DataFrame]:
    """The rows of cells of one controller, each from the reference cache or flown, with its recordings
    and figures under ``out``; ``tag`` prefixes titles (the iteration).

    The cells to fly share one controller call per step (:func:`fly_experiments`: each cell keeps
    its own world and generator, so its flights are those it flies alone) when the controller keeps
    no per-world state; otherwise each flies on its own.
    """
    it = cfg.iteration.index
    keys = [_cache_key(cfg, *c) for c in cells]
    rows: list[pd.DataFrame | None] = [_cached(cfg, k, c, out) for k, c in zip(keys, cells, strict=True)]
    todo = [i for i, r in enumerate(rows) if r is None]
    if not todo:
        return rows  # type: ignore[return-value]
    name = cells[todo[0]][2]
    flying = []
    for i in todo:
        exp, spawn, _ = cells[i]
        ccfg = cell_config(cfg, exp, spawn)
        world = world_from_config(ccfg)
        flying.append((ccfg, world, derive_rng(cfg.seed, "evaluate", exp, spawn)))
    ctrl = make_controller(flying[0][0], flying[0][1], name, iteration=it)
    if shares_calls(ctrl):
        logs = fly_experiments([(w, c.experiment, r) for c, w, r in flying], ctrl, cfg.seed)
    else:  # per-world state: each cell with a controller of its own, one after the other
        logs = [fly_experiment(w, make_controller(c, w, name, iteration=it), c.experiment, r, cfg.seed)
                for c, w, r in flying]
    for i, (ccfg, _, _), log in zip(todo, flying, logs, strict=True):
        exp, spawn, _ = cells[i]
        key = keys[i]
        cell_rows_ = flight_rows(log, cfg.sim.control_dt, iteration=it, controller=name,
                                 experiment=exp, spawn=spawn, sensor=cfg.sensor.profile)
        _record_cell(cfg, cell_rows_, log, out, _cell_rel(cells[i]),
                     f"{name} {exp} {spawn}" if key else f"{tag} {name} {exp} {spawn}", ccfg.sim.collision_distance_m)
        if key:
            evalcache.store(cfg.paths.cache_dir(), key, cell_rows_, out / _cell_rel(cells[i]))
        rows[i] = cell_rows_
    return rows  # type: ignore[return-value]


def cell_rows(cfg: I2SLConfig, cell: tuple[str, str, str], out: Path) -> pd.DataFrame:
    """One (experiment, spawn, controller) cell's rows, its recordings and figures under ``out``
    (what a cell job of ``i2sl evaluate hydra/launcher=...`` runs)."""
    return _fly_group(cfg, [cell], out, f"iteration {cfg.iteration.index}")[0]


CellsVia = Callable[[list[tuple[str, str, str]], Path], list[pd.DataFrame]]


def _fly_cells(cfg: I2SLConfig, cells: list[tuple[str, str, str]], out: Path, it: int, via: CellsVia | None = None):
    """The rows of every (experiment, spawn, controller) cell, in order: flown here, one group of
    cells per controller (:func:`_fly_group`), with ``evaluate.jobs`` > 1 the groups in that many
    local worker processes (joblib), or by ``via`` (one job per cell through a Hydra launcher).
    Every cell writes only its own directory and cache entry, and its generator depends only on
    the seed and the cell, so the rows are the same either way."""
    if via is not None:
        yield from via(cells, out)
        return
    # the cached controllers' groups first: a later iteration's evaluation started meanwhile finds them sooner
    names = sorted(dict.fromkeys(c[2] for c in cells), key=lambda n: n not in evalcache.CACHED)
    groups = [[i for i, c in enumerate(cells) if c[2] == n] for n in names]
    tag = f"iteration {it}"
    if cfg.evaluate.jobs == 1 or len(groups) == 1:
        done = (_fly_group(cfg, [cells[i] for i in g], out, tag) for g in groups)
    else:
        from joblib import Parallel, delayed

        run = Parallel(n_jobs=min(cfg.evaluate.jobs, len(groups)), backend="loky", return_as="generator")
        done = run(delayed(_fly_group)(cfg, [cells[i] for i in g], out, tag) for g in groups)
    got: dict[int, pd.DataFrame] = {}
    nxt = 0
    for g, frames in zip(groups, done, strict=True):
        got.update(zip(g, frames, strict=True))
        while nxt in got:  # in the cells' order, as soon as each is there
            yield got.pop(nxt)
            nxt += 1


def _fly_transfer(cfg: I2SLConfig, sim: str, exp: str, spawn: str, out: Path) -> pd.DataFrame:
    """One transfer cell: every ``evaluate.transfer_controllers`` controller in one batch of worlds
    (:func:`fly_experiment_stacked`), or its rows from the cache (keyed also on the learned
    model's bytes when a learned controller flies in it). The radio decides as in the main cells
    (:func:`for_radio`: no inverted baseline without angles, the EKF with messages)."""
    names = for_radio(list(cfg.evaluate.transfer_controllers), cfg.sensor)
    it = cfg.iteration.index
    ccfg = cell_config(cfg, exp, spawn)
    stack_rel = transfer_cell_dir(sim, exp, spawn)
    key = None
    if cfg.evaluate.cache:
        from i2sl.artefacts.layout import model_path  # a path only, no torch
        from i2sl.data.manifest import file_sha256

        models = [target_fingerprint("controller_target", cfg.controller_target) if n == "custom"
                  else file_sha256(model_path(cfg.paths.models, it)) for n in names if n not in evalcache.CACHED]
        key = evalcache.cell_key(ccfg, "+".join(names) + "".join(f":{m}" for m in models))
        rows = evalcache.load(cfg.paths.cache_dir(), key, out / stack_rel)
        if rows is not None:
            rows["iteration"] = it
            return rows
    world = world_from_config(ccfg)
    ctrls = [make_controller(ccfg, world, n, iteration=it) for n in names]
    rng = derive_rng(cfg.seed, "evaluate", "transfer", exp, spawn)
    logs = fly_experiment_stacked(world, ctrls, ccfg.experiment, rng, cfg.seed)
    frames = []
    for name, log in zip(names, logs, strict=True):
        rows = flight_rows(log, cfg.sim.control_dt, iteration=it, controller=name,
                           experiment=exp, spawn=spawn, sensor=cfg.sensor.profile)
        _record_cell(cfg, rows, log, out, f"{stack_rel}/{name}", f"iteration {it} sim={sim} {name} {exp} {spawn}",
                     ccfg.sim.collision_distance_m)
        frames.append(rows)
    rows = pd.concat(frames, ignore_index=True)
    if key:
        evalcache.store(cfg.paths.cache_dir(), key, rows, out / stack_rel)
    return rows


def flown_controllers(cfg: I2SLConfig) -> list[str]:
    """The controllers an evaluation flies: ``evaluate.controllers`` as this radio allows them
    (:func:`for_radio`: inverted needs angles, ekf joins with messages); with
    ``evaluate.reference_only`` only the cached ones among them (none with the cache off)."""
    flown = for_radio(list(cfg.evaluate.controllers), cfg.sensor)
    if cfg.evaluate.reference_only:
        flown = [n for n in flown if n in evalcache.CACHED] if cfg.evaluate.cache else []
    return flown


def _nothing_flown(cfg: I2SLConfig, config_yaml: str, out: Path, asked: list[str]) -> dict:
    """``evaluate.reference_only`` with no cached controller among those asked (or the cache off):
    an evaluation of no flights, said as such."""
    why = ("evaluate.cache=false: nothing to warm" if not cfg.evaluate.cache
           else f"none of {asked} is a cached reference controller {list(evalcache.CACHED)}")
    result = {"iteration": cfg.iteration.index, "sensor": cfg.sensor.profile, "flights": 0,
              "reference_only": True, "note": why, "cells": [], "learned_meets_bar_all_cells": False}
    (out / "summary.md").write_text(f"# Evaluation, iteration {cfg.iteration.index}: no flights ({why})\n")
    (out / "config.yaml").write_text(config_yaml)
    (out / "summary.json").write_text(json.dumps(result, indent=2))
    return result


def run_evaluate(cfg: I2SLConfig, config_yaml: str, out: Path,
                 on_progress: Callable[[str], None] | None = None, shown_as: Path | None = None,
                 sim_name: str = "default", transfer: dict[str, SimConfig] | None = None,
                 cells_via: CellsVia | None = None) -> dict:
    """Fly every cell for every controller; write metrics.parquet, summary.md, figures, .rrd files.

    Args:
        cfg: the config (``evaluate.*`` selects cells, controllers and recordings).
        config_yaml: saved as config.yaml (``i2sl review`` reads it back).
        out: the directory written into (may be a temporary one renamed afterwards).
        on_progress: called with "experiment/spawn/controller" after each cell.
        shown_as: the directory as the user will find it, in summary.md's paths (default ``out``).
        sim_name: the ``sim=`` option of ``cfg.sim`` (the ``sim`` column of its rows).
        transfer: the sim configs of ``evaluate.transfer`` by option name (see
            :func:`i2sl.config.compose.transfer_sims`), flown as transfer cells.
        cells_via: flies the (experiment, spawn, controller) cells elsewhere, given the cells and
            ``out``, and returns their rows in order (cluster jobs; the transfer cells fly here).
    """
    it = cfg.iteration.index
    asked = list(cfg.evaluate.controllers)
    flown = flown_controllers(cfg)
    if cfg.evaluate.reference_only:  # the reference cells alone, for the cache: no model, no transfer cells
        transfer = {}
    if flown != asked:
        cfg = dataclasses.replace(cfg, evaluate=dataclasses.replace(cfg.evaluate, controllers=flown))
    if not flown and cfg.evaluate.reference_only:
        return _nothing_flown(cfg, config_yaml, out, asked)
    if not flown:
        raise UserError(f"evaluate.controllers={asked}: sensor={cfg.sensor.profile} flies none of them "
                        "(inverted needs angles)")
    note = trained_radio(cfg, list(cfg.evaluate.controllers))  # another radio than the model's: a line, recorded
    for exp in cfg.evaluate.experiments:  # a fault after a cell's flight ends fails before any flight
        c = cell_config(cfg, exp, cfg.evaluate.spawns[0])
        check_fault_time(c.faults, c.leader, c.experiment.tail_s, exp)
    transfer = transfer or {}
    for exp, spawn in [(e, s) for e in cfg.evaluate.experiments for s in cfg.evaluate.spawns][:1]:
        first = cell_config(cfg, exp, spawn)
        for name in cfg.evaluate.controllers:  # a missing or mismatched model fails before any flight
            make_controller(first, world_from_config(first), name, iteration=it)
    cells = [(exp, spawn, name) for exp in cfg.evaluate.experiments for spawn in cfg.evaluate.spawns
             for name in cfg.evaluate.controllers]
    frames = []
    for (exp, spawn, name), rows in zip(cells, _fly_cells(cfg, cells, out, it, cells_via), strict=True):
        frames.append(rows.assign(sim=sim_name, transfer=False))
        if on_progress is not None:
            on_progress(f"{exp}/{spawn}/{name}")
    for sim, scfg in transfer.items():
        tcfg = transfer_config(cfg, scfg)
        for exp in cfg.evaluate.experiments:
            for spawn in cfg.evaluate.transfer_spawns:
                frames.append(_fly_transfer(tcfg, sim, exp, spawn, out).assign(sim=sim, transfer=True))
                if on_progress is not None:
                    on_progress(f"{sim}/{exp}/{spawn}")
    df = pd.concat(frames, ignore_index=True)
    df.to_parquet(out / "metrics.parquet", index=False)
    own = reduced_rows(df)
    summary = summarize(own)
    tsum = transfer_summary(df)
    ttext = (f"## Transfer: trained in sim={sim_name}, flown on other physics\n\n" + transfer_markdown(tsum) + "\n"
             if not tsum.empty else "")
    (out / "summary.md").write_text(f"# Evaluation, iteration {it}, sensor {cfg.sensor.profile}, sim {sim_name}\n\n"
                                    + markdown_table(summary) + "\n" + ttext
                                    + worst_markdown(own, str(shown_as or out)))
    (out / "config.yaml").write_text(config_yaml)
    learned = summary[summary.controller == "learned"]
    result = {"iteration": it, "sensor": cfg.sensor.profile, "sim": sim_name, "flights": int(len(df)),
              "recorded_flights": int((df.rrd != "").sum()), "bad_flights": int(is_bad(own).sum()),
              "learned_meets_bar_all_cells": bool(len(learned) and learned.meets_bar.all()),
              "meets_bar_all_cells": {str(c): bool(g.meets_bar.all()) for c, g in summary.groupby("controller")},
              "cells": json.loads(summary.to_json(orient="records"))}
    if not tsum.empty:
        result["transfer"] = json.loads(json.dumps(transfer_result(tsum), default=float))
    if flown != asked:  # said in summary.json: which controllers this radio changed
        result["controllers_for_radio"] = {"asked": asked, "flown": flown, "sensor": cfg.sensor.profile}
    if note is not None:
        result["trained_radio"] = note
    (out / "summary.json").write_text(json.dumps(result, indent=2))
    return result
