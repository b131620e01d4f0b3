"""One flight of a FlightLog as a Rerun recording (.rrd) with a default layout.

Everything time-varying goes through ``send_columns`` (one call per entity for the whole flight)
rather than a per-step ``log`` loop, which is 50-100x slower for thousands of steps. Styling
(colours, radii, labels, series names) is logged once as static data; the viewer joins it with
the per-step data by entity path.

Entities (agent names: "leader" = agent 0, "f<k>" = agent k):
- ``world/agents``: Points3D, N positions per step [m];
- ``world/commands``: Arrows3D, each agent's velocity setpoint drawn at its position [m/s];
- ``world/trails/<agent>``: static LineStrips3D of the agent's whole alive track [m];
- ``metrics/<name>``: one scalar series per per-step metric of the log (``STEP_METRICS``);
- ``readings/f<k>/{rss_dbm,azimuth_rad,elevation_rad}``: N-1 scalar series each, follower k's
  reading of every other agent (series named after the agent read); only with ``readings=True``.
  They are about 60 % of a file (18 float64 series of 6 values per step for 6 followers).
- ``events``: TextLog lines where a collision or separation starts and where the flight ends.
Timelines: ``step`` (sequence, control-step index) and ``t`` (duration, time since the end of
take-off [s]). Only steps where ``log.alive[:, flight]`` is True are written.
"""

from __future__ import annotations

import uuid
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from i2sl.contracts.readings import AZ, EL, RSS
from i2sl.rollout.log import FlightLog
from i2sl.sim.metrics import STEP_METRICS

# matplotlib's tab10 as RGB so the .rrd and the PNG figures colour agents alike:
# leader blue, followers cycle through the other nine.
TAB10 = np.array(
    [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189],
     [140, 86, 75], [227, 119, 194], [127, 127, 127], [188, 189, 34], [23, 190, 207]],
    dtype=np.uint8,
)
AGENT_RADIUS_M = 0.25
READING_CHANNELS = (("rss_dbm", RSS, ""), ("azimuth_rad", AZ, "az "), ("elevation_rad", EL, "el "))
DISTANCE_METRICS = ("d_min", "d_max", "leader_dist_mean", "leader_dist_max")
COUNT_METRICS = ("colliding_pairs", "follower_colliding_pairs", "leader_contacts", "separated")
# d_min orange and d_max blue as in the paper's distance figures.
METRIC_COLOURS = {"d_min": TAB10[1], "d_max": TAB10[0], "leader_dist_mean": TAB10[2],
                  "leader_dist_max": TAB10[7], "colliding_pairs": TAB10[3], "follower_colliding_pairs": TAB10[8],
                  "leader_contacts": TAB10[6],
                  "separated": TAB10[4],
                  "order": TAB10[5], "union": TAB10[9]}


def agent_names(n: int) -> list[str]:
    """Display names of N agents: "leader", "f1", ..., "f<N-1>"."""
    return ["leader"] + [f"f{k}" for k in range(1, n)]


def agent_colours(n: int) -> np.ndarray:
    """(N, 3) uint8 RGB: leader tab:blue, followers the other tab10 colours in turn."""
    followers = TAB10[1 + np.arange(n - 1) % (len(TAB10) - 1)]
    return np.vstack([TAB10[:1], followers])


def write_flight_rrd(path: Path, log: FlightLog, flight: int, *, title: str = "i2sl flight",
                     readings: bool = True) -> Path:
    """Write flight ``flight`` of ``log`` to an .rrd file with a default blueprint.

    Args:
        path: output file (parent directories are created); overwritten if it exists.
        log: the batch of flights; reads ``t`` (T,) [s], ``pos``/``cmd`` (T, E, N, 3) [m], [m/s],
            ``readings`` (T, E, F, N, 4), ``alive`` (T, E) and ``metrics`` (each (T, E)).
        flight: index into the E flights.
        title: recording name shown in the viewer.
        readings: also log every follower's reading series (more than doubles the file).

    Returns:
        ``path``.
    """
    path = Path(path)
    if not 0 <= flight < log.flights:
        raise IndexError(f"flight {flight} out of range for {log.flights} flights")
    rec = open_recording(path, title, _blueprint(log.agents, readings))
    rec.send_property("flight", rr.AnyValues(
        flight=flight, controller=log.controller, seed=int(log.seeds[flight]),
        end_reason=str(log.end_reason[flight]), takeoff_s=float(log.takeoff_s[flight]),
        steps=log.steps_of(flight),
    ))
    log_flight(rec, log, flight, readings=readings)
    close_recording(rec)
    return path


def open_recording(path: Path, title: str, blueprint: rrb.Blueprint) -> rr.RecordingStream:
    """A recording streamed into ``path`` (parents created) with ``blueprint`` as its layout."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # A fresh recording id per file: the default id is shared by the whole process, so two
    # flights written by one process would otherwise merge into one recording in the viewer.
    rec = rr.RecordingStream("i2sl", recording_id=uuid.uuid4())
    rec.save(path, default_blueprint=blueprint)
    rec.send_recording_name(title)
    return rec


def close_recording(rec: rr.RecordingStream) -> None:
    """Flush and close the file sink (writes the footer, so the file is complete afterwards)."""
    rec.flush()
    rec.disconnect()


def log_flight(rec: rr.RecordingStream, log: FlightLog, flight: int, *, prefix: str = "",
               readings: bool = True, label: str = "",
               metric_colours: dict[str, np.ndarray] | None = None) -> None:
    """Log flight ``flight`` of ``log`` into ``rec`` under the entity prefix ``prefix``.

    Args:
        rec: an open recording.
        log: the batch of flights (see :func:`write_flight_rrd`).
        flight: index into the E flights.
        prefix: entity path prefix, e.g. ``"learned/"`` ("" for the top level).
        readings: also log the per-follower reading series.
        label: prepended to every metric series name (e.g. ``"learned "``).
        metric_colours: colours [RGB uint8] of metric series, overriding ``METRIC_COLOURS``.
    """
    n = log.agents
    steps = np.flatnonzero(log.alive[:, flight])
    pos = np.ascontiguousarray(log.pos[steps, flight], dtype=np.float32)  # (S, N, 3) [m]
    colours = METRIC_COLOURS | (metric_colours or {})
    _log_static_styles(rec, log, n, agent_names(n), pos, prefix, readings, label, colours)
    if len(steps) == 0:
        return
    index = [rr.TimeColumn("step", sequence=steps.astype(np.int64)),
             rr.TimeColumn("t", duration=np.asarray(log.t, dtype=np.float64)[steps])]
    _send_world(rec, index, log, flight, steps, pos, prefix)
    _send_metrics(rec, index, log, flight, steps, prefix)
    if readings:
        _send_readings(rec, index, log, flight, steps, prefix)
    _send_events(rec, log, flight, steps, prefix)


def _log_static_styles(rec: rr.RecordingStream, log: FlightLog, n: int, names: list[str], pos: np.ndarray,
                       prefix: str, readings: bool, label: str, metric_colours: dict[str, np.ndarray]) -> None:
    """Colours, radii, labels, series names and the static trails."""
    colours = agent_colours(n)
    rec.log(f"{prefix}world/agents", rr.Points3D.from_fields(
        radii=np.full(n, AGENT_RADIUS_M, np.float32), colors=colours, labels=names,
        show_labels=True), static=True)
    rec.log(f"{prefix}world/commands", rr.Arrows3D.from_fields(colors=colours), static=True)
    for k in range(n):
        if len(pos) > 1:
            rec.log(f"{prefix}world/trails/{names[k]}", rr.LineStrips3D(
                [pos[:, k]], colors=colours[k], radii=0.03 if k == 0 else 0.015), static=True)
    for name in _metric_names(log):
        rec.log(f"{prefix}metrics/{name}", rr.SeriesLines(
            names=label + name, colors=metric_colours.get(name, TAB10[7]),
            widths=2.0 if name in ("d_min", "d_max") else 1.0), static=True)
    if not readings:
        return
    f = log.readings.shape[2]
    for i in range(f):
        others = [j for j in range(n) if j != i + 1]
        for channel, _, series in READING_CHANNELS:
            rec.log(f"{prefix}readings/f{i + 1}/{channel}", rr.SeriesLines(
                names=[series + names[j] for j in others], colors=colours[others]), static=True)


def _send_world(rec: rr.RecordingStream, index: list[rr.TimeColumn], log: FlightLog, flight: int,
                steps: np.ndarray, pos: np.ndarray, prefix: str) -> None:
    """Agent positions and commanded velocities, N instances per step."""
    s, n, _ = pos.shape
    per_step = [n] * s
    flat = pos.reshape(-1, 3)
    rec.send_columns(f"{prefix}world/agents", indexes=index,
                     columns=rr.Points3D.columns(positions=flat).partition(per_step))
    cmd = np.asarray(log.cmd[steps, flight], dtype=np.float32).reshape(-1, 3)
    rec.send_columns(f"{prefix}world/commands", indexes=index,
                     columns=rr.Arrows3D.columns(origins=flat, vectors=cmd).partition(per_step))


def _metric_names(log: FlightLog) -> list[str]:
    """Metric names of the log, the documented ones first in their documented order."""
    known = [m for m in STEP_METRICS if m in log.metrics]
    return known + sorted(set(log.metrics) - set(known))


def _send_metrics(rec: rr.RecordingStream, index: list[rr.TimeColumn], log: FlightLog, flight: int,
                  steps: np.ndarray, prefix: str) -> None:
    """One scalar per step per metric (integer counts are plotted as floats)."""
    for name in _metric_names(log):
        values = np.asarray(log.metrics[name][steps, flight], dtype=np.float64)
        rec.send_columns(f"{prefix}metrics/{name}", indexes=index, columns=rr.Scalars.columns(scalars=values))


def _send_readings(rec: rr.RecordingStream, index: list[rr.TimeColumn], log: FlightLog,
                   flight: int, steps: np.ndarray, prefix: str) -> None:
    """Each follower's RSS/azimuth/elevation of the N-1 other agents, N-1 scalars per step.

    Lost readings keep the values the sensor layer gives them (sensitivity floor, zero angles)
    so the plots show exactly what the controller saw.
    """
    r = log.readings[steps, flight]  # (S, F, N, 4)
    s, f, n, _ = r.shape
    per_step = [n - 1] * s
    for i in range(f):
        others = [j for j in range(n) if j != i + 1]
        for channel, c, _ in READING_CHANNELS:
            values = np.ascontiguousarray(r[:, i, others, c], dtype=np.float64).reshape(-1)
            rec.send_columns(f"{prefix}readings/f{i + 1}/{channel}", indexes=index,
                             columns=rr.Scalars.columns(scalars=values).partition(per_step))


def _send_events(rec: rr.RecordingStream, log: FlightLog, flight: int, steps: np.ndarray, prefix: str) -> None:
    """TextLog lines where a collision or a separation starts, and where the flight ends."""
    rows: list[tuple[int, str, str]] = []  # (step, level, text)
    for metric, what in (("colliding_pairs", "collision"), ("separated", "separation")):
        if metric not in log.metrics:
            continue
        on = np.asarray(log.metrics[metric][steps, flight]) > 0  # (S,)
        starts = np.flatnonzero(on & ~np.concatenate([[False], on[:-1]]))
        for k in starts:
            count = int(log.metrics[metric][steps[k], flight])
            rows.append((int(steps[k]), "WARN", f"{what}: {count} follower pair(s)"))
    reason = str(log.end_reason[flight])
    rows.append((int(steps[-1]), "INFO" if reason == "time" else "ERROR", f"flight ends: {reason}"))
    rows.sort()
    at = np.array([r[0] for r in rows], dtype=np.int64)
    rec.send_columns(f"{prefix}events", indexes=[
        rr.TimeColumn("step", sequence=at),
        rr.TimeColumn("t", duration=np.asarray(log.t, dtype=np.float64)[at])],
        columns=rr.TextLog.columns(text=[r[2] for r in rows], level=[r[1] for r in rows]))


def _blueprint(n: int, readings: bool = True) -> rrb.Blueprint:
    """3-D swarm view on the left; distances, collisions, events (and readings) on the right.

    Views name entities that may be absent (e.g. a metric an older log lacks): the viewer just
    shows nothing for those.
    """
    metrics = [
        rrb.TimeSeriesView(name="distances [m]", origin="/metrics",
                           contents=[f"/metrics/{m}" for m in DISTANCE_METRICS]),
        rrb.TimeSeriesView(name="collisions / separation", origin="/metrics",
                           contents=[f"/metrics/{m}" for m in COUNT_METRICS]),
    ]
    swarm = rrb.TimeSeriesView(name="order / union", origin="/metrics",
                               contents=["/metrics/order", "/metrics/union"])
    events = rrb.TextLogView(name="events", origin="/events")
    tabs = [swarm, events]
    if readings:
        tabs = [*(_reading_tab(f"f{k}") for k in range(1, n)), *tabs]
    right = rrb.Vertical(*metrics, rrb.Tabs(*tabs, name="readings" if readings else "swarm"),
                         row_shares=[2, 1, 3 if readings else 1])
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(name="swarm", origin="/world", contents="/world/**"),
            right,
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline="t"),
        collapse_panels=False,
    )


def _reading_tab(a: str) -> rrb.Vertical:
    """Follower ``a``'s RSS plot above its azimuth / elevation plot."""
    return rrb.Vertical(
        rrb.TimeSeriesView(name=f"{a} RSS [dBm]", origin=f"/readings/{a}", contents=f"/readings/{a}/rss_dbm"),
        rrb.TimeSeriesView(name=f"{a} azimuth / elevation [rad]", origin=f"/readings/{a}",
                           contents=[f"/readings/{a}/azimuth_rad", f"/readings/{a}/elevation_rad"]),
        name=a,
    )
