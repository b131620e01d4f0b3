"""Config-override sweeps (``-m a=1,2 b=x,y``): the cartesian product, one ledger run each."""

from __future__ import annotations

from collections.abc import Callable

import pandas as pd

from i2sl.config.compose import expand_sweep


def run_sweep(overrides: list[str], run_one: Callable[[list[str]], dict | None]) -> pd.DataFrame:
    """Run every combination and return one row per run (its overrides and its result's scalars)."""
    rows = []
    for combo in expand_sweep(overrides):
        result = run_one(combo) or {}
        scalars = {k: v for k, v in result.items() if isinstance(v, int | float | str | bool)}
        rows.append({"overrides": " ".join(combo), **scalars})
    return pd.DataFrame(rows)
