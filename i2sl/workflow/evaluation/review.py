"""`i2sl review RUN [FLIGHT]`: one evaluation flight flown again by every controller, one .rrd.

RUN is an ``i2sl evaluate`` output directory (config.yaml, metrics.parquet, summary.json). A flight
is named ``EXPERIMENT-SPAWN:INDEX`` (i2sl.workflow.evaluation.worst); without one, the learned controller's
worst flight is shown. Each controller flies the whole cell again exactly as the evaluation did
(:func:`i2sl.workflow.evaluation.evaluate.fly_cell`: same config, seed and generator), so the chosen flight
is the same flight, and its re-flown d_min / d_max are compared with metrics.parquet.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from i2sl.config.compose import load_saved_config
from i2sl.config.schema import I2SLConfig
from i2sl.errors import UserError
from i2sl.sim.metrics import flight_metrics
from i2sl.workflow.artifacts import require_output_dir
from i2sl.workflow.evaluation.evaluate import fly_cell
from i2sl.workflow.evaluation.transfer import reduced_rows
from i2sl.workflow.evaluation.worst import flight_name, parse_flight, worst_flight

EVALUATION_FILES = ("config.yaml", "metrics.parquet", "summary.json")
METRIC_KEYS = ("d_min", "d_max", "collisions", "separations")


def load_evaluation(run: Path) -> tuple[I2SLConfig, pd.DataFrame]:
    """The config and the per-flight rows of an evaluation directory.

    Raises:
        UserError: ``run`` is not a directory, lacks one of ``EVALUATION_FILES``, or they do not read.
    """
    run = require_output_dir(run, EVALUATION_FILES, command="i2sl evaluate", what="an evaluation",
                             example="runs/chain/eval-iter3")
    cfg = load_saved_config(run / "config.yaml")
    try:
        df = pd.read_parquet(run / "metrics.parquet")
    except Exception as exc:  # noqa: BLE001 - any unreadable file is the user's input
        raise UserError(f"{run / 'metrics.parquet'}: unreadable ({type(exc).__name__})") from None
    need = {"controller", "experiment", "spawn", "flight", "seed", *METRIC_KEYS}
    if not need <= set(df.columns) or df.empty:
        raise UserError(f"{run / 'metrics.parquet'}: not an evaluation's flight table "
                        f"(needs columns {', '.join(sorted(need))})")
    return cfg, reduced_rows(df)  # transfer cells (other physics) are not re-flown here


def pick_flight(df: pd.DataFrame, spec: str | None) -> tuple[str, str, int, str]:
    """(experiment, spawn, flight, why it was picked) of ``spec``, or the worst flight without one."""
    if spec is not None:
        return (*parse_flight(spec, df), "as asked")
    w = worst_flight(df)
    why = ("collision" if w.collisions > 0 else "separation" if w.separations > 0
           else "floor contact" if w.get("floor_contacts", 0) > 0 else "lowest d_min")
    return str(w.experiment), str(w.spawn), int(w.flight), f"worst flight of {w.controller} ({why})"


def run_review(run: Path, spec: str | None, out: Path,
               on_progress: Callable[[str], None] | None = None) -> dict:
    """Fly the flight again with every controller of the evaluation and write one recording.

    Args:
        run: the evaluation directory.
        spec: ``EXPERIMENT-SPAWN:INDEX`` or None (the worst flight, see :func:`pick_flight`).
        out: the .rrd to write (replaced whole, through a temporary file).
        on_progress: called with a controller's name once it has flown.

    Returns:
        flight, seed, why, output path and, per controller, the re-flown metrics next to the
        evaluation's (``reproduced``: all of ``METRIC_KEYS`` equal).
    """
    from i2sl.record import write_review_rrd  # rerun at the edge

    run, out = Path(run), Path(out)
    cfg, df = load_evaluation(run)
    experiment, spawn, k, why = pick_flight(df, spec)
    if out.is_dir():
        raise UserError(f"--out {str(out)!r}: is a directory; give a file name such as review.rrd")
    cell = df[(df.experiment == experiment) & (df.spawn == spawn) & (df.flight == k)]
    controllers = list(dict.fromkeys(cell.controller))  # in the evaluation's order
    flights, rows = [], {}
    for name in controllers:
        ccfg, log = fly_cell(cfg, experiment, spawn, name)
        fm = flight_metrics(log.metrics, log.alive, ccfg.sim.control_dt)
        then = cell[cell.controller == name].iloc[0]
        now = {m: float(fm[m][k]) for m in METRIC_KEYS}
        rows[name] = {**now, "evaluated": {m: float(then[m]) for m in METRIC_KEYS},
                      "reproduced": all(np.isclose(now[m], float(then[m]), rtol=1e-9, atol=1e-12) for m in METRIC_KEYS),
                      "end_reason": str(log.end_reason[k]), "rrd": str(then.get("rrd", "") or "")}
        flights.append((name, log, k))
        if on_progress is not None:
            on_progress(name)
    name = flight_name(experiment, spawn, k)
    seed = int(cell.seed.iloc[0])
    tmp = out.with_name(f".{out.name}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        write_review_rrd(tmp, flights, title=f"review {run.name} {name} (iteration {cfg.iteration.index})",
                         collision_m=cfg.sim.collision_distance_m,
                         properties={"run": str(run), "cell": f"{experiment}-{spawn}", "flight": k, "seed": seed,
                                     "iteration": cfg.iteration.index, "controllers": controllers})
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    return {"flight": name, "seed": seed, "why": why, "iteration": cfg.iteration.index, "out": str(out),
            "controllers": rows}
