"""`i2sl report`: iterations 1..n side by side with the oracle and the sensor baseline (paper Figs. 1-4)."""

from __future__ import annotations

import dataclasses
import json
import multiprocessing
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

from i2sl.artefacts.layout import train_summary_path
from i2sl.config.controllers import for_radio
from i2sl.config.schema import I2SLConfig
from i2sl.errors import UserError
from i2sl.rollout.experiment import fly_experiment
from i2sl.rollout.log import FlightLog
from i2sl.workflow.build import make_controller, world_from_config
from i2sl.workflow.evaluation.evaluate import cell_config, markdown_table, summarize
from i2sl.workflow.evaluation.transfer import reduced_rows, transfer_markdown, transfer_summary
from i2sl.workflow.seeding import derive_rng

# report column -> key of the imitation error file: RMSE and p95 of |Δ| [m/s] against the expert on the
# learner's own flights, F1 and F2, and the sensor-inverted baseline's F2 at the same states (its floor)
OWN_ERROR_COLUMNS = {"own_f1_rmse": "learned_f1_rmse", "own_f1_p95": "learned_f1_p95", "own_f2_rmse": "learned_f2_rmse",
                     "own_f2_p95": "learned_f2_p95", "floor_f2_rmse": "inverted_f2_rmse", "floor_f2_p95": "inverted_f2_p95"}


def iteration_table(cfg: I2SLConfig, evals: list[pd.DataFrame]) -> pd.DataFrame:
    """One row per iteration (learned, all cells pooled), then the oracle and the baseline."""
    rows = []

    def pooled(df: pd.DataFrame, label: str, **extra: object) -> dict:
        return {"row": label, **extra, "flights": len(df),
                "collision_flights": int((df.collisions > 0).sum()),
                "follower_collision_flights": int((df.follower_collisions > 0).sum())
                if "follower_collisions" in df else None,
                "separation_flights": int((df.separations > 0).sum()),
                "floor_flights": int((df.floor_contacts > 0).sum()) if "floor_contacts" in df else None,
                "median_d_min": float(df.d_min.median()), "median_d_max": float(df.d_max.median()),
                "mean_leader_distance": float(df.mean_leader_distance_m.mean())}

    for i, df in enumerate(evals, start=1):
        train = train_summary_path(cfg.paths.models, i)
        t = json.loads(train.read_text()) if train.is_file() else {}
        # the imitation error on the learner's own flights, once `make study` measured it (i2sl.workflow.study.imitation)
        imit = Path(cfg.paths.models).parent / "imitation" / f"iter{i}.json"
        m = json.loads(imit.read_text()) if imit.is_file() else {}
        rows.append(pooled(df[df.controller == "learned"], f"iteration {i}", beta=cfg.beta.beta(i),
                           samples=t.get("samples"), val_loss=t.get("val_loss"),
                           val_nmse_f2=t.get("val_nmse_reynolds"),
                           **{c: m.get(k) for c, k in OWN_ERROR_COLUMNS.items()}))
    last = evals[-1]
    for name, label in (("oracle", f"oracle ({cfg.flocking.expert}, true positions)"),
                        ("inverted", f"sensor-inverted {cfg.flocking.expert}"),
                        ("ekf", f"Li et al.'s EKF + {cfg.flocking.expert}"),
                        ("il4mrc", "IL4MRC (kNN, 7 actions)")):
        if (last.controller == name).any():
            rows.append(pooled(last[last.controller == name], label))
    return pd.DataFrame(rows)


def _cells(df: pd.DataFrame) -> str:
    """The paths and spawns an evaluation flew, in its order, e.g. "zigzag, square and staircase; line and random spawns"."""
    def words(xs: list[str]) -> str:
        return xs[0] if len(xs) == 1 else ", ".join(xs[:-1]) + " and " + xs[-1]
    return f"{words(list(dict.fromkeys(df.experiment)))}; {words(list(dict.fromkeys(df.spawn)))} spawns"


def _md(df: pd.DataFrame) -> str:
    own = [c for c in OWN_ERROR_COLUMNS if c in df and df[c].notna().any()]
    cols = ["row", "beta", "samples", "val_loss", "val_nmse_f2", *own, "flights", "collision_flights",
            "follower_collision_flights", "separation_flights", "floor_flights", "median_d_min", "median_d_max", "mean_leader_distance"]
    head = "| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n"
    body = ""
    for _, r in df.iterrows():
        vals = []
        for c in cols:
            v = r.get(c)
            if v is None or (isinstance(v, float) and np.isnan(v)):
                vals.append("")
            elif isinstance(v, float):
                vals.append(f"{v:.4g}" if c in ("val_loss", "val_nmse_f2", *OWN_ERROR_COLUMNS) else f"{int(v)}" if c in ("samples", "floor_flights") else f"{v:.2f}")
            else:
                vals.append(str(v))
        body += "| " + " | ".join(vals) + " |\n"
    return head + body


def _fly_panels(zcfg: I2SLConfig, flights: list[tuple[str, int]]) -> list[FlightLog]:
    """One flight of the zigzag cell ``zcfg`` per (controller, iteration), each from the report's generator."""
    world = world_from_config(zcfg)
    return [fly_experiment(world, make_controller(zcfg, world, name, iteration=it), zcfg.experiment,
                           derive_rng(zcfg.seed, "report"), zcfg.seed) for name, it in flights]


def panel_logs(zcfg: I2SLConfig, flights: list[tuple[str, int]], jobs: int = 1) -> list[FlightLog]:
    """The report's panel flights (:func:`_fly_panels`), in order.

    With ``jobs=2`` a forked process flies the second half (the report's: the last iteration's
    learner and the references) while this one flies the first: the report is the chain's last
    step, on the critical path with both cores free. Each flight depends only on its controller
    and the report's seed, so the logs are the same either way (tests/workflow/test_report_panels.py).
    The fork happens only while torch is not imported yet (no torch threads are copied into the
    child); otherwise every flight is flown here.
    """
    own, theirs = flights[:len(flights) // 2], flights[len(flights) // 2:]
    if jobs == 1 or not own or "torch" in sys.modules:
        return _fly_panels(zcfg, flights)
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("fork")) as pool:
        forked = pool.submit(_fly_panels, zcfg, theirs)
        return _fly_panels(zcfg, own) + forked.result()


def run_report(cfg: I2SLConfig, out: Path) -> dict:
    """Write report.md, iterations.csv and figure grids into ``out``."""
    from i2sl.record import plot_grid

    n = cfg.report.iterations
    evals = []
    for i in range(1, n + 1):
        p = Path(f"{cfg.report.evals}{i}") / "metrics.parquet"
        if not p.is_file():
            raise UserError(f"report: {p} is missing (run `i2sl evaluate iteration={i} out={p.parent}`)")
        evals.append(pd.read_parquet(p))
    transfer = transfer_summary(evals[-1])  # the last evaluation's transfer cells, if it flew any,
    beside = Path(f"{cfg.report.evals}{n}").parent / f"transfer-iter{n}" / "metrics.parquet"  # else `make transfer`'s
    if transfer.empty and beside.is_file():
        transfer = transfer_summary(pd.read_parquet(beside))
    evals = [reduced_rows(df) for df in evals]
    table = iteration_table(cfg, evals)
    table.to_csv(out / "iterations.csv", index=False)
    # the same zigzag flight (seed, line spawn) for every controller, like Figs. 1-4
    zcfg = dataclasses.replace(cell_config(cfg, "zigzag", "line"),
                               experiment=dataclasses.replace(cell_config(cfg, "zigzag", "line").experiment, flights=1))
    baselines = [("sensor-inverted", "inverted"), ("Li et al.'s EKF", "ekf")]  # the ones this radio flies
    flown = for_radio(["inverted"], cfg.sensor)  # inverted needs angles; ekf joins where there are messages
    specs = [(f"iteration {i}", "learned", i) for i in range(1, n + 1)] + [("oracle", "oracle", n)] + [
        (lab, b, n) for lab, b in baselines if b in flown]
    logs = panel_logs(zcfg, [(name, it) for _, name, it in specs], jobs=cfg.report.jobs)
    panels = [(label, log, 0) for (label, _, _), log in zip(specs, logs, strict=True)]
    plot_grid(out / "trajectories.png", panels, kind="trajectory", columns=min(len(panels), 3))
    plot_grid(out / "distances.png", panels, kind="distances", columns=min(len(panels), 3),
              collision_m=cfg.sim.collision_distance_m)
    final = summarize(evals[-1])
    text = (f"# I2SL report: {n} iterations, model={cfg.model.name}, sensor={cfg.sensor.profile}\n\n"
            f"Learned rows pool every evaluation flight of that iteration ({_cells(evals[-1])}); the oracle "
            "and the baseline rows come from the last iteration's evaluation (same seeds).\n\n"
            + _md(table) + f"\n## Iteration {n} per cell\n\n" + markdown_table(final)
            + (f"\n## Transfer (iteration {n}): trained in the reduced model, flown on other physics\n\n"
               + transfer_markdown(transfer) if not transfer.empty else "")
            + "\n![trajectories](trajectories.png)\n\n![distances](distances.png)\n")
    specmap = Path(cfg.report.evals).parent / "specmap"  # `make specmap` writes it beside the evaluations
    if (specmap / "report.md").is_file():
        import shutil

        for png in sorted(specmap.glob("heatmap_*.png")):
            shutil.copy2(png, out / png.name)
        text += "\n" + (specmap / "report.md").read_text().replace("\n## ", "\n### ").replace("# Sensor", "## Sensor", 1)
    (out / "report.md").write_text(text)
    return {"iterations": n, "rows": json.loads(table.to_json(orient="records")),
            "final_meets_bar": bool(final[final.controller == "learned"].meets_bar.all())}
