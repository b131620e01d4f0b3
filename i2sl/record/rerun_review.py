"""One recording of the same flight flown by several controllers, side by side (``i2sl review``).

Each controller's flight is logged with :func:`i2sl.record.rerun_flight.log_flight` under its own
prefix, so the entities are those of a flight recording one level down:
``<controller>/world/{agents,commands,trails/<agent>}``, ``<controller>/metrics/<name>`` and
``<controller>/events``; ``limits/collision_m`` is the collision distance as a flat line. The
blueprint puts one 3-D view per controller in a row, and below them every controller's d_min and
d_max in one plot (a colour per controller, d_min drawn thicker), collisions / separation and
the event log. Reading series are left out: they are per controller and would triple the file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from i2sl.record.rerun_flight import TAB10, close_recording, log_flight, open_recording
from i2sl.rollout.log import FlightLog

# controller -> series colour (tab10): learned red, oracle blue, sensor baseline green
CONTROLLER_COLOURS = {"learned": TAB10[3], "oracle": TAB10[0], "inverted": TAB10[2]}


def _lighter(rgb: np.ndarray) -> np.ndarray:
    """Halfway to white: the d_max and separation series of a controller."""
    return (np.asarray(rgb, dtype=np.float64) * 0.5 + 127.5).astype(np.uint8)


def controller_colour(name: str, index: int) -> np.ndarray:
    """RGB uint8 of controller ``name`` (the index-th), tab10 for names without a fixed colour."""
    return CONTROLLER_COLOURS.get(name, TAB10[(4 + index) % len(TAB10)])


def write_review_rrd(path: Path, flights: list[tuple[str, FlightLog, int]], *, title: str,
                     collision_m: float, properties: dict[str, object] | None = None) -> Path:
    """Write one recording holding flight ``k`` of each ``(controller, log, k)``.

    Args:
        path: output .rrd (parents created, overwritten).
        flights: (controller name, its log, flight index); names must be distinct entity names.
        title: recording name shown in the viewer.
        collision_m: collision distance drawn as a line in the distance plot [m].
        properties: recording properties shown in the viewer (cell, flight, seed, run...).

    Returns:
        ``path``.
    """
    names = [name for name, _, _ in flights]
    if len(set(names)) != len(names):
        raise ValueError(f"controller names must be distinct: {names}")
    rec = open_recording(path, title, review_blueprint(names))
    if properties:
        rec.send_property("review", rr.AnyValues(**properties))
    span: tuple[int, float] = (-1, 0.0)  # last alive step of any flight and its time [s]
    for i, (name, log, k) in enumerate(flights):
        c = controller_colour(name, i)
        colours = {"d_min": c, "d_max": _lighter(c), "colliding_pairs": c, "separated": _lighter(c)}
        log_flight(rec, log, k, prefix=f"{name}/", readings=False, label=f"{name} ", metric_colours=colours)
        alive = np.flatnonzero(log.alive[:, k])
        if len(alive) and alive[-1] > span[0]:
            span = (int(alive[-1]), float(log.t[alive[-1]]))
    rec.log("limits/collision_m", rr.SeriesLines(names=f"collision {collision_m:g} m", colors=TAB10[7],
                                                 widths=1.0), static=True)
    t0 = float(flights[0][1].t[0]) if flights else 0.0
    rec.send_columns("limits/collision_m",
                     indexes=[rr.TimeColumn("step", sequence=np.array([0, max(span[0], 0)], dtype=np.int64)),
                              rr.TimeColumn("t", duration=np.array([t0, span[1]]))],
                     columns=rr.Scalars.columns(scalars=np.full(2, collision_m)))
    close_recording(rec)
    return path


def review_blueprint(names: list[str]) -> rrb.Blueprint:
    """A 3-D view per controller on top; d_min / d_max of all, collisions and events below."""
    whole = rrb.TimeAxis(view_range=rrb.TimeRange(start=rrb.TimeRangeBoundary.infinite(),
                                                   end=rrb.TimeRangeBoundary.infinite()))  # the whole flight
    views = [rrb.Spatial3DView(name=name, origin=f"/{name}/world", contents=f"/{name}/world/**")
             for name in names]
    distances = rrb.TimeSeriesView(
        name="d_min (thick) / d_max [m]", origin="/",
        contents=[*(f"/{n}/metrics/{m}" for n in names for m in ("d_min", "d_max")), "/limits/collision_m"],
        axis_x=whole, plot_legend=rrb.PlotLegend(corner="RightTop"))
    counts = rrb.TimeSeriesView(name="colliding pairs / separated", origin="/",
                                contents=[f"/{n}/metrics/{m}" for n in names for m in ("colliding_pairs", "separated")],
                                axis_x=whole, plot_legend=rrb.PlotLegend(corner="RightTop"))
    events = rrb.TextLogView(name="events", origin="/", contents=[f"/{n}/events" for n in names])
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(*views),
            rrb.Horizontal(distances, rrb.Vertical(counts, events), column_shares=[3, 2]),
            row_shares=[3, 2],
        ),
        # the side panels closed so the views get the screen; the time panel shrunk to its scrubber,
        # paused at the start (click an event to jump to it)
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline="t", state="collapsed", play_state="paused"),
    )
