"""PNG figures of flights in the style of the paper: x-y tracks (Fig. 1/3), distances (Fig. 2/4).

Figures are built with ``matplotlib.figure.Figure`` and rendered by the Agg canvas directly,
never through pyplot: no display is needed, no global backend is switched for the caller, and
no figure is left registered in pyplot's figure manager (so nothing accumulates across calls).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Literal

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from i2sl.rollout.log import FlightLog

FIGSIZE_IN = (6.0, 5.0)
PANEL_IN = (4.5, 4.0)  # one panel of a grid
DPI = 110
# tab10: leader blue, followers the other nine in turn (same as the .rrd recordings).
TAB10 = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
         "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")
D_MIN_COLOUR, D_MAX_COLOUR = TAB10[1], TAB10[0]  # orange / blue as in the paper

Kind = Literal["trajectory", "distances"]


def agent_colour(k: int) -> str:
    """Colour of agent ``k``: the leader (0) blue, followers cycling through the rest of tab10."""
    return TAB10[0] if k == 0 else TAB10[1 + (k - 1) % (len(TAB10) - 1)]


def plot_trajectories(path: Path, log: FlightLog, flight: int, title: str = "") -> Path:
    """Top view (x-y) of every agent's track in one flight, saved as a PNG.

    Args:
        path: output PNG (parent directories are created).
        log: the flights; reads ``pos`` (T, E, N, 3) [m] and ``alive`` (T, E).
        flight: index into the E flights.
        title: axes title; empty for a default naming the controller and seed.

    Returns:
        ``path``.
    """
    fig = Figure(figsize=FIGSIZE_IN, dpi=DPI)
    draw_trajectories(fig.add_subplot(), log, flight, title or _default_title(log, flight))
    return _save(fig, path)


def plot_distances(path: Path, log: FlightLog, flight: int, title: str = "",
                   collision_m: float = 0.5) -> Path:
    """Min/max follower-pair distance over time in one flight, saved as a PNG.

    Args:
        path: output PNG (parent directories are created).
        log: the flights; reads ``t`` (T,) [s], ``metrics["d_min"]``/``["d_max"]`` (T, E) [m]
            and ``alive`` (T, E).
        flight: index into the E flights.
        title: axes title; empty for a default naming the controller and seed.
        collision_m: collision distance drawn as a dashed line [m].

    Returns:
        ``path``.
    """
    fig = Figure(figsize=FIGSIZE_IN, dpi=DPI)
    draw_distances(fig.add_subplot(), log, flight, title or _default_title(log, flight), collision_m)
    return _save(fig, path)


def plot_grid(path: Path, panels: Sequence[tuple[str, FlightLog, int]], kind: Kind = "trajectory",
              *, collision_m: float = 0.5, columns: int = 3) -> Path:
    """Several flights side by side (e.g. DAgger iterations vs oracle vs baseline), one PNG.

    Args:
        path: output PNG (parent directories are created).
        panels: (title, log, flight) per panel, laid out row by row.
        kind: "trajectory" for x-y tracks, "distances" for d_min/d_max over time.
        collision_m: collision distance of the distance panels [m].
        columns: panels per row at most.

    Returns:
        ``path``.
    """
    if kind not in ("trajectory", "distances"):
        raise ValueError(f"kind must be 'trajectory' or 'distances', not {kind!r}")
    if not panels:
        raise ValueError("plot_grid needs at least one panel")
    cols = max(1, min(columns, len(panels)))
    rows = -(-len(panels) // cols)
    fig = Figure(figsize=(PANEL_IN[0] * cols, PANEL_IN[1] * rows), dpi=DPI)
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax, (title, log, flight) in zip(axes.flat, panels, strict=False):
        if kind == "trajectory":
            draw_trajectories(ax, log, flight, title)
        else:
            draw_distances(ax, log, flight, title, collision_m)
    for ax in axes.flat[len(panels):]:
        ax.set_axis_off()  # unused cells of the last row
    return _save(fig, path)


def draw_trajectories(ax: Axes, log: FlightLog, flight: int, title: str) -> None:
    """Draw the x-y tracks of flight ``flight`` on ``ax`` (leader thicker, start o, end x)."""
    pos = log.pos[log.alive[:, flight], flight]  # (S, N, 3) [m]
    for k in range(log.agents):
        leader = k == 0
        colour = agent_colour(k)
        xy = pos[:, k, :2]
        ax.plot(xy[:, 0], xy[:, 1], color=colour, lw=2.4 if leader else 1.1,
                zorder=3 if leader else 2, label="leader" if leader else f"f{k}")
        if len(xy):
            ax.plot(*xy[0], marker="o", ms=6 if leader else 4, color=colour, zorder=4)
            ax.plot(*xy[-1], marker="x", ms=6 if leader else 4, color=colour, zorder=4)
    if not len(pos):
        _no_steps(ax)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    # past ~8 agents a legend hides the tracks; the leader alone is still worth naming
    handles, labels = ax.get_legend_handles_labels()
    if log.agents > 8:
        handles, labels = handles[:1], labels[:1]
    for marker, name in (("o", "start"), ("x", "end")):
        handles.append(Line2D([], [], color="0.4", marker=marker, ls="none"))
        labels.append(name)
    ax.legend(handles, labels, loc="best", fontsize="small", framealpha=0.8)


def draw_distances(ax: Axes, log: FlightLog, flight: int, title: str, collision_m: float) -> None:
    """Draw d_min (orange) and d_max (blue) of flight ``flight`` over t [s] on ``ax``."""
    alive = log.alive[:, flight]
    t = np.asarray(log.t)[alive]
    ax.plot(t, log.metrics["d_max"][alive, flight], color=D_MAX_COLOUR, lw=1.5, label="d_max")
    ax.plot(t, log.metrics["d_min"][alive, flight], color=D_MIN_COLOUR, lw=1.5, label="d_min")
    ax.axhline(collision_m, color="k", ls="--", lw=1.0, label=f"collision ({collision_m:g} m)")
    if not len(t):
        _no_steps(ax)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("distance [m]")
    ax.set_ylim(bottom=0.0)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small", framealpha=0.8)


def _default_title(log: FlightLog, flight: int) -> str:
    return (f"{log.controller}, seed {int(log.seeds[flight])} "
            f"({log.end_reason[flight]}, {log.steps_of(flight)} steps)")


def _no_steps(ax: Axes) -> None:
    ax.text(0.5, 0.5, "no steps flown", transform=ax.transAxes, ha="center", va="center")


def _save(fig: Figure, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    FigureCanvasAgg(fig)  # attach Agg explicitly: independent of whatever backend is active
    fig.savefig(path, dpi=DPI, format="png")
    fig.clear()
    return path
