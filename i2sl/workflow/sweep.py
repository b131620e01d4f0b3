"""Config-override sweeps (``-m a=1,2 b=x,y``): the cartesian product, one ledger run each.

Each combination trains into its own models directory (the previous iteration's model is copied
in, so warm starts and ``iteration >= 2`` work), then flies a short evaluation of the learned
controller; the table lists validation loss and evaluation metrics side by side.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import pandas as pd

from i2sl.config.compose import expand_sweep, load_config


def combo_overrides(base: list[str], sweep_dir: Path, k: int) -> list[str]:
    """The overrides of combination k with its own models directory (previous model copied in)."""
    cfg, _ = load_config(base)
    models = sweep_dir / f"combo{k:02d}" / "models"
    prev = Path(cfg.paths.models) / f"iter{cfg.iteration.index - 1}"
    if cfg.iteration.index >= 2 and prev.is_dir():
        shutil.copytree(prev, models / prev.name, dirs_exist_ok=True)
    models.mkdir(parents=True, exist_ok=True)
    return [*base, f"paths.models={models}"]


def run_sweep(overrides: list[str], sweep_dir: Path, train_one: Callable[[list[str]], dict | None],
              evaluate_one: Callable[[list[str]], dict | None]) -> pd.DataFrame:
    """Train and evaluate every combination; one row per combination."""
    rows = []
    combos = expand_sweep(overrides)
    varied = [i for i in range(len(combos[0])) if len({c[i] for c in combos}) > 1]  # the swept keys
    for k, combo in enumerate(combos):
        ov = combo_overrides(combo, sweep_dir, k)
        t = train_one(ov) or {}
        ev = evaluate_one([*ov, f"out={sweep_dir / f'combo{k:02d}' / 'evaluate'}"]) or {}
        cells = [c for c in ev.get("cells", []) if c.get("controller") == "learned"]
        rows.append({
            "overrides": " ".join(combo[i] for i in varied), "val_loss": t.get("val_loss"), "val_nmse_f2": t.get("val_nmse_reynolds"),
            "collision_flights": sum(c["collision_flights"] for c in cells),
            "separation_flights": sum(c["separation_flights"] for c in cells),
            "median_d_min": min((c["median_d_min"] for c in cells), default=None),
            "median_d_max": max((c["median_d_max"] for c in cells), default=None),
            "meets_bar": all(c["meets_bar"] for c in cells) if cells else None,
        })
    table = pd.DataFrame(rows)
    table.to_csv(sweep_dir / "sweep.csv", index=False)
    return table
