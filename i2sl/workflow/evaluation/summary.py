"""The flight-summary aggregation shared by evaluate, generalize and the transfer cells.

One row per group of ``metrics.parquet`` rows (a cell and a controller): how many flights, how
many had a collision (the leader included), a follower-follower collision (the paper's count), a
separation or a floor contact (``floor_flights``, where the metrics have it), the median d_min / d_max and the mean leader distance; then each row's medians
against the reference controller (the oracle) of the same group.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd


def _flights_with(column: str) -> tuple[str, object]:
    return column, lambda s: int((s > 0).sum())


def flight_summary(df: pd.DataFrame, by: Sequence[str], *, first: Sequence[str] = (),
                   extra: dict[str, tuple[str, object]] | None = None) -> pd.DataFrame:
    """Aggregate flight rows per ``by`` group (in order of appearance).

    ``first`` columns (constant within a group) come first; ``extra`` named aggregations last.
    """
    g = df.groupby(list(by), sort=False)
    floor = {"floor_flights": _flights_with("floor_contacts")} if "floor_contacts" in df else {}  # not in older files
    return g.agg(**{c: (c, "first") for c in first},
                 flights=("flight", "size"),
                 collision_flights=_flights_with("collisions"),  # the leader included
                 follower_collision_flights=_flights_with("follower_collisions"),  # the paper's count
                 separation_flights=_flights_with("separations"), **floor,
                 median_d_min=("d_min", "median"), median_d_max=("d_max", "median"),
                 mean_leader_distance=("mean_leader_distance_m", "mean"),
                 **(extra or {})).reset_index()


def failed_follower_columns() -> dict[str, tuple[str, object]]:
    """The ``extra`` aggregations of flights with a failed follower (``faults.*``)."""
    return {"failed_collision_flights": _flights_with("failed_collisions"),
            "min_failed_d_min": ("failed_d_min", "min")}


def reference_rows(summary: pd.DataFrame, keys: Sequence[str], reference: str = "oracle") -> pd.DataFrame:
    """For every summary row, the ``reference`` controller's row of the same ``keys`` (NaN where none)."""
    keys = list(keys)
    ref = summary[summary.controller == reference].set_index(keys)
    at = pd.MultiIndex.from_frame(summary[keys]) if len(keys) > 1 else pd.Index(summary[keys[0]])
    return ref.reindex(at)


def versus_reference(summary: pd.DataFrame, ref: pd.DataFrame) -> pd.DataFrame:
    """Add ``d_min_vs_oracle`` / ``d_max_vs_oracle``: each median relative to the reference's, minus 1."""
    summary["d_min_vs_oracle"] = summary.median_d_min.to_numpy() / ref.median_d_min.to_numpy(dtype=float) - 1
    summary["d_max_vs_oracle"] = summary.median_d_max.to_numpy() / ref.median_d_max.to_numpy(dtype=float) - 1
    return summary


def no_more_collisions(summary: pd.DataFrame, ref: pd.DataFrame) -> np.ndarray:
    """Per row: a reference exists and the row had no more collision flights than it."""
    theirs = ref.collision_flights.to_numpy(dtype=float)
    return ~np.isnan(theirs) & (summary.collision_flights.to_numpy() <= theirs)
