"""Which evaluation flights a reviewer opens: every bad flight and the lowest d_min ones.

A flight is *bad* when it had a collision, a separation or a floor contact (``collisions`` /
``separations`` / ``floor_contacts`` of ``metrics.parquet``, see i2sl.sim.metrics; files written
before the floor was counted have no ``floor_contacts``). Flights are named ``EXPERIMENT-SPAWN:INDEX`` (e.g.
``zigzag-line:3``): the cell and the flight's index among the cell's ``evaluate.flights`` parallel
worlds. Every controller of a cell flies the same index from the same spawn and noise streams, so
that name is also what ``i2sl review`` takes.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from i2sl.errors import UserError

LOWEST = 5  # flights of lowest d_min listed in summary.md, over all controllers
COLUMNS = ("controller", "experiment", "spawn", "flight", "seed", "d_min", "d_max", "collisions", "separations",
           "end_reason")


BAR = 0.25  # the bar (issues 4, 9, 11): median d_min and d_max within +-25 % of the oracle's on the same physics


def meets_bar(summary: pd.DataFrame) -> pd.Series:
    """Per summary row: no flight with a collision, a separation or a floor contact, and d_min and
    d_max relative to the oracle (``d_min_vs_oracle``, ``d_max_vs_oracle``) within +-``BAR``."""
    floor = summary.floor_flights == 0 if "floor_flights" in summary else True
    return ((summary.collision_flights == 0) & (summary.separation_flights == 0) & floor
            & (summary.d_min_vs_oracle.abs() <= BAR) & (summary.d_max_vs_oracle.abs() <= BAR))


def bad_events(df: pd.DataFrame) -> pd.Series:
    """Per flight row: its collisions + separations + floor contacts (none in files from before)."""
    return df["collisions"] + df["separations"] + (df["floor_contacts"] if "floor_contacts" in df else 0)


def is_bad(df: pd.DataFrame) -> pd.Series:
    """Per flight row: a collision, a separation or a floor contact happened."""
    return bad_events(df) > 0


def flights_to_record(policy: str, bad: np.ndarray, d_min: np.ndarray | None = None,
                      max_bad: int = 0) -> np.ndarray:
    """Indices of one cell's flights (one controller) that get an .rrd under ``evaluate.record``.

    Args:
        policy: ``all``, ``first_and_bad`` (flight 0 and every bad flight) or ``none``.
        bad: (E,) bool, flight e was bad (:func:`is_bad`).
        d_min: (E,) the flights' d_min [m]; with ``max_bad``, the bad flights kept are the lowest.
        max_bad: record at most this many bad flights per cell, the worst (0: all). A controller
            that fails every flight (IL4MRC) would otherwise fill the disk with recordings that
            ``i2sl review`` regenerates on request.
    """
    bad = np.asarray(bad, dtype=bool)
    if policy == "all":
        return np.arange(len(bad))
    if policy == "none":
        return np.zeros(0, dtype=np.int64)
    keep = bad.copy()
    if max_bad and keep.sum() > max_bad:
        order = np.flatnonzero(keep)
        if d_min is not None:
            order = order[np.argsort(np.asarray(d_min)[order], kind="stable")]
        keep[:] = False
        keep[order[:max_bad]] = True
    keep[:1] = True
    return np.flatnonzero(keep)


def rrd_path(experiment: str, spawn: str, controller: str, flight: int) -> str:
    """The .rrd of one evaluation flight, relative to the evaluation directory."""
    return f"{experiment}-{spawn}-{controller}/flight_{flight:03d}.rrd"


def flight_name(experiment: str, spawn: str, flight: int) -> str:
    """``EXPERIMENT-SPAWN:INDEX``, the flight spec of ``i2sl review``."""
    return f"{experiment}-{spawn}:{flight}"


def parse_flight(spec: str, df: pd.DataFrame) -> tuple[str, str, int]:
    """``zigzag-line:3`` -> ("zigzag", "line", 3), checked against the flights of ``df``.

    Raises:
        UserError: a malformed spec, an unknown cell or a flight index the cell did not fly.
    """
    cell, sep, index = spec.rpartition(":")
    experiment, dash, spawn = cell.partition("-")
    if not sep or not dash or not index.isdigit():
        raise UserError(f"flight {spec!r}: expected EXPERIMENT-SPAWN:INDEX, e.g. zigzag-line:3")
    cells = sorted({f"{e}-{s}" for e, s in zip(df.experiment, df.spawn, strict=True)})
    if cell not in cells:
        raise UserError(f"flight {spec!r}: this evaluation has no cell {cell!r} (cells: {', '.join(cells)})")
    flights = df[(df.experiment == experiment) & (df.spawn == spawn)].flight
    k = int(index)
    if k not in set(flights.tolist()):
        raise UserError(f"flight {spec!r}: cell {cell} flew flights 0..{int(flights.max())}")
    return experiment, spawn, k


def rank(df: pd.DataFrame) -> pd.DataFrame:
    """Flights worst first: bad ones (most collisions + separations + floor contacts first), then by d_min."""
    events = bad_events(df)
    keyed = df.assign(_bad=(events > 0).astype(int), _events=events)
    out = keyed.sort_values(["_bad", "_events", "d_min"], ascending=[False, False, True], kind="stable")
    return out.drop(columns=["_bad", "_events"])


def worst_flight(df: pd.DataFrame, controller: str = "learned") -> pd.Series:
    """The flight ``i2sl review`` shows by default: ``controller``'s worst, else the worst of all."""
    mine = df[df.controller == controller]
    return rank(mine if len(mine) else df).iloc[0]


def worst_flights(df: pd.DataFrame, lowest: int = LOWEST) -> pd.DataFrame:
    """Every bad flight, the ``lowest`` of lowest d_min, and each controller's lowest d_min.

    Returns one row per flight (columns ``COLUMNS``, ``rrd`` if ``df`` has it, and ``why``),
    worst first as :func:`rank` orders them.
    """
    why: dict[int, list[str]] = {}
    for i, row in df[is_bad(df)].iterrows():
        why.setdefault(i, []).append(" and ".join(w for w, n in (("collision", row.collisions),
                                                                  ("separation", row.separations),
                                                                  ("floor contact", row.get("floor_contacts", 0)))
                                                  if n > 0))
    for k, i in enumerate(df.sort_values("d_min", kind="stable").index[:lowest]):
        why.setdefault(i, []).append(f"lowest d_min #{k + 1}")
    for name, group in df.groupby("controller", sort=False):
        i = group.d_min.idxmin()
        if not any(w.startswith("lowest") for w in why.get(i, [])):
            why.setdefault(i, []).append(f"lowest d_min of {name}")
    cols = [*COLUMNS, *(c for c in ("floor_contacts", "rrd") if c in df.columns)]
    picked = rank(df.loc[list(why), cols])
    return picked.assign(why=["; ".join(why[i]) for i in picked.index]).reset_index(drop=True)


def worst_markdown(df: pd.DataFrame, run_dir: str, lowest: int = LOWEST) -> str:
    """summary.md's section on the worst flights, with where to open each of them.

    Args:
        df: metrics.parquet's rows (with an ``rrd`` column: path relative to the run, "" if none).
        run_dir: the evaluation directory as the user will type it (in the commands shown).
        lowest: how many lowest-d_min flights to list.
    """
    worst = worst_flights(df, lowest)
    bad = int(is_bad(df).sum())
    lines = [
        "## Worst flights",
        "",
        f"{bad} of {len(df)} flights had a collision, a separation or a floor contact; all of them are listed, with the "
        f"{lowest} lowest d_min overall and each controller's lowest. `.rrd`: that flight's recording "
        f"(`rerun PATH`). `review`: flies the flight again with every controller on the same seed into one "
        f"side-by-side recording (flights are deterministic per seed, so unrecorded ones are regenerated).",
        "",
        "| controller | cell | flight | seed | d_min [m] | d_max [m] | collisions | separations | end | why "
        "| .rrd | review |",
        "|" + "---|" * 12,
    ]
    for r in worst.itertuples(index=False):
        rrd = getattr(r, "rrd", "")
        shown = f"`{run_dir}/{rrd}`" if rrd else "not recorded"
        cmd = f"`i2sl review {run_dir} {flight_name(r.experiment, r.spawn, int(r.flight))}`"
        lines.append(f"| {r.controller} | {r.experiment}-{r.spawn} | {int(r.flight)} | {int(r.seed)} | {r.d_min:.2f} "
                     f"| {r.d_max:.2f} | {int(r.collisions)} | {int(r.separations)} | {r.end_reason} | {r.why} "
                     f"| {shown} | {cmd} |")
    return "\n".join(lines) + "\n"
