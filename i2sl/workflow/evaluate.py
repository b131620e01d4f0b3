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

from i2sl.config.schema import I2SLConfig
from i2sl.rollout.config import ExperimentConfig, LeaderConfig
from i2sl.rollout.experiment import fly_experiment
from i2sl.rollout.faults import check_fault_time
from i2sl.rollout.log import FlightLog
from i2sl.sim.metrics import flight_metrics
from i2sl.workflow import evalcache
from i2sl.workflow.build import make_controller, world_from_config
from i2sl.workflow.seeding import derive_rng
from i2sl.workflow.worst import flights_to_record, is_bad, rrd_path, worst_markdown

PATHS = {"zigzag": {"pilot": "zigzag", "repeats": 3}, "square": {"pilot": "square", "repeats": 2},
         "staircase": {"pilot": "staircase", "repeats": 2}}  # the keys are schema.EVAL_PATHS
BAR = 0.25  # the bar: median d_min and d_max within +-25 % of the oracle's


def cell_config(cfg: I2SLConfig, experiment: str, spawn: str) -> I2SLConfig:
    """The config of one evaluation cell (leader path and spawn replaced)."""
    leader = dataclasses.replace(cfg.leader, **PATHS[experiment])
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
    g = df.groupby(["controller", "experiment", "spawn"], sort=False)
    out = g.agg(flights=("flight", "size"),
                collision_flights=("collisions", lambda s: int((s > 0).sum())),  # the leader included
                follower_collision_flights=("follower_collisions", lambda s: int((s > 0).sum())),  # the paper's count
                separation_flights=("separations", lambda s: int((s > 0).sum())),
                median_d_min=("d_min", "median"), median_d_max=("d_max", "median"),
                mean_leader_distance=("mean_leader_distance_m", "mean"),
                **({"failed_collision_flights": ("failed_collisions", lambda s: int((s > 0).sum())),
                    "min_failed_d_min": ("failed_d_min", "min")} if faulted(df) else {})).reset_index()
    oracle = out[out.controller == "oracle"].set_index(["experiment", "spawn"])
    rel_min, rel_max = [], []
    for _, r in out.iterrows():
        key = (r.experiment, r.spawn)
        if key in oracle.index:
            rel_min.append(r.median_d_min / oracle.loc[key, "median_d_min"] - 1)
            rel_max.append(r.median_d_max / oracle.loc[key, "median_d_max"] - 1)
        else:
            rel_min.append(np.nan)
            rel_max.append(np.nan)
    out["d_min_vs_oracle"] = rel_min
    out["d_max_vs_oracle"] = rel_max
    out["meets_bar"] = ((out.collision_flights == 0) & (out.separation_flights == 0)
                        & (out.d_min_vs_oracle.abs() <= BAR) & (out.d_max_vs_oracle.abs() <= BAR))
    return out


def markdown_table(summary: pd.DataFrame) -> str:
    """summary.md's table."""
    head = ("| controller | experiment | spawn | flights | with collision (leader incl.) | follower pairs only "
            "| with separation | median d_min [m] | median d_max [m] | mean leader dist [m] | d_min vs oracle "
            "| d_max vs oracle | bar |")
    fault = "failed_collision_flights" in summary  # faults.*: collisions with / closest approach to the failed one
    head += " with collision with the failed follower | closest to it [m] |" if fault else ""
    lines = [head, "|" + "---|" * (15 if fault else 13)]
    for _, r in summary.iterrows():
        lines.append(f"| {r.controller} | {r.experiment} | {r.spawn} | {r.flights} | {r.collision_flights} | "
                     f"{r.follower_collision_flights} | "
                     f"{r.separation_flights} | {r.median_d_min:.2f} | {r.median_d_max:.2f} | "
                     f"{r.mean_leader_distance:.2f} | {r.d_min_vs_oracle:+.0%} | {r.d_max_vs_oracle:+.0%} | "
                     f"{'yes' if r.meets_bar else 'no'} |"
                     + (f" {r.failed_collision_flights} | {r.min_failed_d_min:.2f} |" if fault else ""))
    return "\n".join(lines) + "\n"


def run_evaluate(cfg: I2SLConfig, config_yaml: str, out: Path,
                 on_progress: Callable[[str], None] | None = None, shown_as: Path | None = None) -> dict:
    """Fly every cell for every controller; write metrics.parquet, summary.md, figures, .rrd files.

    Args:
        cfg: the config (``evaluate.*`` selects cells, controllers and recordings).
        config_yaml: saved as config.yaml (``i2sl review`` reads it back).
        out: the directory written into (may be a temporary one renamed afterwards).
        on_progress: called with "experiment/spawn/controller" after each cell.
        shown_as: the directory as the user will find it, in summary.md's paths (default ``out``).
    """
    from i2sl.record import plot_distances, plot_trajectories, write_flight_rrd

    it = cfg.iteration.index
    policy = record_policy(cfg)
    for exp in cfg.evaluate.experiments:  # a fault after a cell's flight ends fails before any flight
        c = cell_config(cfg, exp, cfg.evaluate.spawns[0])
        check_fault_time(c.faults, c.leader, c.experiment.tail_s, exp)
    for exp, spawn in [(e, s) for e in cfg.evaluate.experiments for s in cfg.evaluate.spawns][:1]:
        first = cell_config(cfg, exp, spawn)
        for name in cfg.evaluate.controllers:  # a missing or mismatched model fails before any flight
            make_controller(first, world_from_config(first), name, iteration=it)
    frames = []
    for exp in cfg.evaluate.experiments:
        for spawn in cfg.evaluate.spawns:
            for name in cfg.evaluate.controllers:
                cell = out / f"{exp}-{spawn}-{name}"
                key = (evalcache.cell_key(cell_config(cfg, exp, spawn), name)
                       if cfg.evaluate.cache and name in evalcache.CACHED else None)
                rows = evalcache.load(cfg.paths.cache_dir(), key, cell) if key else None
                if rows is not None:  # flown before by this code on this config: the same flights
                    rows["iteration"] = it
                    frames.append(rows)
                    if on_progress is not None:
                        on_progress(f"{exp}/{spawn}/{name}")
                    continue
                ccfg, log = fly_cell(cfg, exp, spawn, name)
                rows = flight_rows(log, cfg.sim.control_dt, iteration=it, controller=name,
                                   experiment=exp, spawn=spawn, sensor=cfg.sensor.profile)
                cell.mkdir(parents=True)
                recorded = flights_to_record(policy, is_bad(rows).to_numpy(), rows["d_min"].to_numpy(),
                                             cfg.evaluate.max_bad_records)
                for e in recorded:
                    write_flight_rrd(out / rrd_path(exp, spawn, name, int(e)), log, int(e),
                                     title=f"{name} {exp} {spawn} flight {e}" if key else
                                     f"iteration {it} {name} {exp} {spawn} flight {e}",
                                     readings=cfg.evaluate.readings)
                rows["rrd"] = ""
                rows.loc[recorded, "rrd"] = [rrd_path(exp, spawn, name, int(e)) for e in recorded]
                frames.append(rows)
                if cfg.evaluate.figures:
                    title = f"{name} - {exp} - {spawn} spawn" if key else f"iter {it} - {name} - {exp} - {spawn} spawn"
                    plot_trajectories(cell / "trajectory.png", log, 0, title=title)
                    plot_distances(cell / "distances.png", log, 0, title=title,
                                   collision_m=ccfg.sim.collision_distance_m)
                if key:
                    evalcache.store(cfg.paths.cache_dir(), key, rows, cell)
                if on_progress is not None:
                    on_progress(f"{exp}/{spawn}/{name}")
    df = pd.concat(frames, ignore_index=True)
    df.to_parquet(out / "metrics.parquet", index=False)
    summary = summarize(df)
    (out / "summary.md").write_text(f"# Evaluation, iteration {it}, sensor {cfg.sensor.profile}\n\n"
                                    + markdown_table(summary) + "\n"
                                    + worst_markdown(df, str(shown_as or out)))
    (out / "config.yaml").write_text(config_yaml)
    learned = summary[summary.controller == "learned"]
    result = {"iteration": it, "sensor": cfg.sensor.profile, "flights": int(len(df)),
              "recorded_flights": int((df.rrd != "").sum()), "bad_flights": int(is_bad(df).sum()),
              "learned_meets_bar_all_cells": bool(len(learned) and learned.meets_bar.all()),
              "meets_bar_all_cells": {str(c): bool(g.meets_bar.all()) for c, g in summary.groupby("controller")},
              "cells": json.loads(summary.to_json(orient="records"))}
    (out / "summary.json").write_text(json.dumps(result, indent=2))
    return result
