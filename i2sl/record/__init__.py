"""Outputs people look at: Rerun recordings (.rrd) and matplotlib figures of flights.

The submodules are imported lazily so that plotting does not pay for importing rerun and
writing a recording does not pay for importing matplotlib.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from i2sl.record.figures import plot_distances, plot_grid, plot_trajectories
    from i2sl.record.rerun_flight import write_flight_rrd
    from i2sl.record.rerun_review import write_review_rrd

__all__ = ["plot_distances", "plot_grid", "plot_trajectories", "write_flight_rrd", "write_review_rrd"]

_WHERE = {"write_flight_rrd": "rerun_flight", "write_review_rrd": "rerun_review", "plot_trajectories": "figures",
          "plot_distances": "figures", "plot_grid": "figures"}


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        from importlib import import_module

        return getattr(import_module(f"i2sl.record.{_WHERE[name]}"), name)
    raise AttributeError(f"module 'i2sl.record' has no attribute {name!r}")
