"""MILUV (Shalaby et al., IJRR 2025; devkit ``decargroup/miluv``): one experiment -> readings log, truth, ranges.

An experiment directory holds one folder per robot (``ifo001``, ``ifo002``, ...), each with
``mocap.csv`` (``timestamp``, ``pose.position.{x,y,z}``, ~100 Hz) and ``uwb_range.csv`` (one row
per two-way range: ``timestamp``, ``from_id``, ``to_id``, ``range``, ``gt_range``, optional
``fpp1``/``fpp2``). Timestamps are seconds on one clock shared by every file and robot.

How each reading is made:

* Tags: MILUV numbers robot k's two tags 10k and 10k + 1 and the anchors 0..9 (the devkit's
  ``preprocess/process_uwb.py``). A robot's two tags are one source: a range between any tag of
  robot a and any tag of robot b is a reading of b by a, the range as measured (tag to tag; the
  tags sit ~0.23 m from the body centre, so the range is not the centre distance).
* A range appears in both robots' files; it is counted once (same time, same tags).
* Ends: MILUV's initiator computes the double-sided range; ``ends="both"`` gives it to both ends
  (i2sl's ``uwb.channel=tdma``: both ends read the exchange), ``ends="initiator"`` only to the
  initiator.
* Time: a range logged at t is read at the next control step, ceil((t - t0) / dt); when two
  ranges of the same pair land in one step the later one wins. A step without a range reads as
  lost (a ``valid`` 0 row: the log is dense, every follower x source x step).
* Hold (``hold_s`` > 0, off by default): a follower keeps its last reading of a source (range and
  angles as read then) for up to ``hold_s`` seconds, as a receiver that holds its last value
  would; the metadata records it (``i2sl.hold_s``).
* Channel: the range rides in ``rss_dbm`` through the ``uwb`` family's encoding (:class:`RangeEncoding`).
* Angles: MILUV measured none. Azimuth and elevation are computed from the motion-capture body
  centres at the step and the log's metadata says so (``i2sl.angles=from_truth``). Read under a
  range-only radio (``angles=False``: ``sensor.uwb.angles=false``, e.g. ``sensor=uwb_twr``) both
  angles are 0, as that radio writes them (``i2sl.angles=none``).
* Messages (``own_states`` given, ``i2sl import miluv --messages``): the 8 state columns of a
  12-channel reading (:mod:`i2sl.contracts.readings`). Every robot's own estimate (vx, vy, yaw
  rate, height) at every step is ``own_states`` of the truth track (the workflow draws it with the
  own-state noise model, :mod:`i2sl.estimation.own_state`); the source's estimate rides in the
  ``msg_*`` columns only where that pair's range arrived (with ``hold_s``, the one of the step it
  was read at; 0 where lost), the follower's own in the ``own_*`` columns of every row. MILUV's
  robots sent no such messages: the metadata says so (``i2sl.messages=from_truth``). Velocities are
  the world-frame mocap ones and the true yaw rate is taken as 0 (i2sl's fixed yaw, as the EKF and
  the simulator assume), although MILUV's robots turn.

The truth track holds every robot's centre at each step (linear interpolation of mocap) and its
velocity (central difference over +-``VEL_HALF_WINDOW_S``). Bad input raises :class:`UserError`
naming the file and row (rows counted from 1, the header not counted); nothing is written.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pyarrow as pa

from i2sl.data import schema as S
from i2sl.data.importers import Imported, RangeEncoding
from i2sl.errors import UserError

MOCAP = "mocap.csv"
RANGES = "uwb_range.csv"
MOCAP_COLUMNS = ("timestamp", "pose.position.x", "pose.position.y", "pose.position.z")
RANGE_COLUMNS = ("timestamp", "from_id", "to_id", "range", "gt_range")
ROBOT_DIR = re.compile(r"^ifo\d{3}$")
ANCHOR_MAX_ID = 9  # ids 0..9 are anchors; a tag id is 10 k + {0, 1} on robot ifo00k
VEL_HALF_WINDOW_S = 0.05  # velocity: (p(t + h) - p(t - h)) / 2h on the interpolated mocap track [s]
ENDS = ("both", "initiator")
# every robot's own estimate (T, N, 4: vx, vy [m/s], yaw rate [rad/s], height [m]) from the truth track's
# positions and velocities (T, N, 3) at the control period dt [s]
OwnStates = Callable[[np.ndarray, np.ndarray, float], np.ndarray]


def tag_robot(tag: int) -> str:
    """The robot a MILUV tag id belongs to (``27`` -> ``ifo002``)."""
    return f"ifo{tag // 10:03d}"


def _read_csv(path: Path, columns: tuple[str, ...], optional: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    """The named columns of a CSV as float64 arrays, checked: present, numeric, finite, time sorted."""
    import pyarrow.csv as pc

    if not path.is_file():
        raise UserError(f"{path}: no such file")
    try:
        table = pc.read_csv(path)
    except (pa.ArrowInvalid, OSError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise UserError(f"{path}: unreadable as CSV: {first}") from None
    missing = [c for c in columns if c not in table.column_names]
    if missing:
        raise UserError(f"{path}: no column {', '.join(missing)} (MILUV's {path.name} has {', '.join(columns)})")
    if table.num_rows == 0:
        raise UserError(f"{path}: no rows")
    out = {}
    for name in (*columns, *(c for c in optional if c in table.column_names)):
        try:
            col = np.asarray(table.column(name).cast(pa.float64()).to_numpy(zero_copy_only=False), dtype=np.float64)
        except (pa.ArrowInvalid, pa.ArrowNotImplementedError):
            raise UserError(f"{path}: column {name} is not numeric ({table.schema.field(name).type})") from None
        bad = np.flatnonzero(~np.isfinite(col))
        if bad.size and name not in optional:
            raise UserError(f"{path}: row {bad[0] + 1}: {name} is {col[bad[0]]} (must be a finite number)")
        out[name] = col
    t = out["timestamp"]
    back = np.flatnonzero(np.diff(t) < 0)
    if back.size:
        r = int(back[0]) + 1
        raise UserError(f"{path}: row {r + 1}: timestamp {t[r]:.6f} s is before the previous row's {t[r - 1]:.6f} s "
                        "(time must be sorted)")
    return out


def _robots(src: Path, leader: str) -> list[str]:
    if not src.is_dir():
        raise UserError(f"{src}: no such directory (a MILUV experiment, e.g. data/cirObstacles_3_random_0)")
    robots = sorted(p.name for p in src.iterdir() if p.is_dir() and ROBOT_DIR.match(p.name))
    if not robots:
        raise UserError(f"{src}: no robot folder (ifo001/, ...): not a MILUV experiment directory")
    if leader not in robots:
        raise UserError(f"--leader {leader}: unknown; {src} has robots {', '.join(robots)}")
    return robots


def convert(src: Path, *, leader: str, rate_hz: float, encoding: RangeEncoding, ends: str = "both",
            hold_s: float = 0.0, angles: bool = True, own_states: OwnStates | None = None,
            own_state_meta: str = "") -> Imported:
    """Convert one MILUV experiment directory (module docstring).

    Args:
        src: the experiment directory (holding ``ifo00k/`` folders).
        leader: the robot that is agent 0; the others are followers 1..F in name order.
        rate_hz: the control rate of the log [Hz].
        encoding: the range-to-RSS encoding of the ``uwb`` profile the log is read under.
        ends: who reads an inter-robot range: "both" or "initiator".
        hold_s: a reading is held for up to this long [s] (0: a step without a new range is lost).
        angles: the angles from the mocap centres (True), or 0 for a range-only radio (False).
        own_states: with it, the log gets the message and own-state columns (module docstring).
        own_state_meta: what ``own_states`` drew with (recorded as ``i2sl.own_state``).

    Raises:
        UserError: a missing file or column, unsorted time, a robot with ranges but no mocap, an
            unknown leader, no overlap of the robots' mocap.
    """
    src = Path(src)
    if ends not in ENDS:
        raise UserError(f"--ends {ends}: must be one of {', '.join(ENDS)}")
    if not rate_hz > 0:
        raise UserError(f"sim.control_hz={rate_hz}: must be > 0")
    if not (hold_s >= 0 and math.isfinite(hold_s)):
        raise UserError(f"--hold-s {hold_s}: must be >= 0 [s]")
    robots = _robots(src, leader)
    with_mocap = [r for r in robots if (src / r / MOCAP).is_file()]
    for r in robots:
        if r not in with_mocap and (src / r / RANGES).is_file():
            raise UserError(f"{src / r / MOCAP}: no such file: robot {r} has ranges ({src / r / RANGES}) but no mocap")
    if leader not in with_mocap:
        raise UserError(f"{src / leader / MOCAP}: no such file (the leader's mocap)")
    mocap = {r: _read_csv(src / r / MOCAP, MOCAP_COLUMNS) for r in with_mocap}
    files = [src / r / RANGES for r in with_mocap if (src / r / RANGES).is_file()]
    if not files:
        raise UserError(f"{src / leader / RANGES}: no such file (no robot of {src} has ranges)")
    rows = _ranges(files, set(with_mocap))
    order = [leader] + [r for r in with_mocap if r != leader]  # agent id = index
    t0 = max(m["timestamp"][0] for m in mocap.values())
    t1 = min(m["timestamp"][-1] for m in mocap.values())
    dt = 1.0 / rate_hz
    steps = int(math.floor((t1 - t0) / dt + 1e-9)) + 1
    if t1 <= t0 or steps < 2:
        raise UserError(f"{src}: the robots' mocap tracks do not overlap in time ({t0:.3f} s .. {t1:.3f} s)")
    t = t0 + dt * np.arange(steps)  # (T,)
    pos = np.stack([_interp(mocap[r], t) for r in order], axis=1)  # (T, N, 3)
    h = VEL_HALF_WINDOW_S
    vel = np.stack([(_interp(mocap[r], np.minimum(t + h, t1)) - _interp(mocap[r], np.maximum(t - h, t0)))
                    / (np.minimum(t + h, t1) - np.maximum(t - h, t0))[:, None] for r in order], axis=1)
    step = np.ceil((rows["timestamp"] - t0) / dt - 1e-9).astype(np.int64)
    step[(step < 0) | (step >= steps)] = -1
    agents = {r: k for k, r in enumerate(order)}
    meta = {S.META_SOURCE: "miluv", S.META_EXPERIMENT: src.name, S.META_AGENTS: json.dumps(order),
            S.META_ANGLES: S.ANGLES_FROM_TRUTH if angles else S.ANGLES_NONE, S.META_ENDS: ends, S.META_HOLD: f"{hold_s:g}",
            S.META_ENCODING: json.dumps({"profile": encoding.profile, "p0_dbm": encoding.p0_dbm, "n": encoding.n,
                                         "floor_m": encoding.floor_m, "sensitivity_dbm": encoding.sensitivity_dbm})}
    est = None
    if own_states is not None:
        est = np.asarray(own_states(pos, vel, dt), dtype=np.float64)  # (T, N, 4)
        if est.shape != (steps, len(order), 4) or not np.isfinite(est).all():
            raise ValueError(f"own_states gave {est.shape}, not finite ({steps}, {len(order)}, 4)")
        meta = {**meta, S.META_MESSAGES: S.MESSAGES_FROM_TRUTH, S.META_OWN_STATE: own_state_meta}
    readings = _readings(t, pos, rows, step, agents, encoding, ends, meta, int(round(hold_s * rate_hz)), est, angles)
    truth = _truth(t, pos, vel, order, {k: v for k, v in meta.items() if k in (S.META_SOURCE, S.META_EXPERIMENT,
                                                                                 S.META_AGENTS)})
    ranges = _ranges_table(rows, step, {S.META_SOURCE: "miluv", S.META_EXPERIMENT: src.name})
    inter = rows["kind"] == 0
    summary = {"experiment": src.name, "leader": leader, "followers": order[1:], "steps": steps, "rate_hz": rate_hz,
               "t0_s": float(t0), "duration_s": float(t[-1] - t[0]), "ranges": int(len(step)),
               "inter_ranges": int(inter.sum()), "anchor_ranges": int((~inter).sum()),
               "inter_read": int(((step >= 0) & inter).sum()), "ends": ends,
               "hold_s": hold_s, "received_share": float(readings.column(S.VALID).to_numpy().mean()) if readings.num_rows else 0.0,
               "angles": meta[S.META_ANGLES], "messages": S.MESSAGES_FROM_TRUTH if est is not None else None}
    return Imported(readings=readings, truth=truth, ranges=ranges, summary=summary)


def _interp(m: dict[str, np.ndarray], t: np.ndarray) -> np.ndarray:
    """(T, 3) mocap position at times ``t`` (linear)."""
    return np.stack([np.interp(t, m["timestamp"], m[f"pose.position.{a}"]) for a in "xyz"], axis=1)


def _ranges(files: list[Path], robots: set[str]) -> dict[str, np.ndarray]:
    """Every range of the files once, time sorted, each end resolved to a robot (checked) or an anchor."""
    parts = []
    for path in files:
        c = _read_csv(path, RANGE_COLUMNS, optional=("fpp1", "fpp2"))
        fr, to = c["from_id"].astype(np.int64), c["to_id"].astype(np.int64)
        for ids in (fr, to):
            tags = np.flatnonzero(ids > ANCHOR_MAX_ID)
            unknown = [k for k in tags if tag_robot(int(ids[k])) not in robots]
            if unknown:
                k = int(unknown[0])
                raise UserError(f"{path}: row {k + 1}: tag {ids[k]} is on robot {tag_robot(int(ids[k]))}, which has "
                                f"ranges but no mocap ({tag_robot(int(ids[k]))}/{MOCAP})")
        if np.any(fr <= ANCHOR_MAX_ID):
            k = int(np.flatnonzero(fr <= ANCHOR_MAX_ID)[0])
            raise UserError(f"{path}: row {k + 1}: from_id {fr[k]} is an anchor; MILUV's robots initiate every range")
        fpp = [c[k] for k in ("fpp1", "fpp2") if k in c]
        parts.append({"timestamp": c["timestamp"], "from_id": fr, "to_id": to, "range": c["range"],
                      "gt_range": c["gt_range"],
                      "fpp": np.nanmean(np.stack(fpp), axis=0) if fpp else np.full(len(fr), np.nan)})
    cat = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    key = np.stack([cat["timestamp"], cat["from_id"], cat["to_id"]], axis=1)
    _, first = np.unique(key, axis=0, return_index=True)  # one row per (time, from tag, to tag)
    keep = np.sort(first)
    keep = keep[np.argsort(cat["timestamp"][keep], kind="stable")]
    out = {k: v[keep] for k, v in cat.items()}
    out["kind"] = np.where(out["to_id"] > ANCHOR_MAX_ID, 0, 1)  # index into S.RANGE_KINDS
    return out


def _readings(t: np.ndarray, pos: np.ndarray, rows: dict[str, np.ndarray], step: np.ndarray, agents: dict[str, int],
              enc: RangeEncoding, ends: str, meta: dict[str, str], hold: int = 0,
              est: np.ndarray | None = None, angles: bool = True) -> pa.Table:
    """The dense readings log: every follower's reading of every other agent at every step (with ``est``
    (T, N, 4), every agent's own estimate, the 8 state columns too)."""
    steps, n = len(t), len(agents)
    rng_m = np.full((steps, n, n), np.nan)  # [step, receiver agent, source agent]
    use = np.flatnonzero((step >= 0) & (rows["kind"] == 0))  # time sorted: a later range overwrites
    a = np.array([agents[tag_robot(int(x))] for x in rows["from_id"][use]], dtype=np.int64)
    b = np.array([agents[tag_robot(int(x))] for x in rows["to_id"][use]], dtype=np.int64)
    own = a == b
    use, a, b = use[~own], a[~own], b[~own]
    k, recv, sent, value = step[use], a, b, rows["range"][use]
    if ends == "both":  # the responder reads the same exchange; interleaved so that time order is kept
        k, recv, sent, value = (np.stack([x, y], axis=1).reshape(-1) for x, y in
                                ((k, k), (a, b), (b, a), (value, value)))
    key = (k * n + recv) * n + sent
    _, last = np.unique(key[::-1], return_index=True)  # the latest range of each (step, receiver, source)
    last = len(key) - 1 - last
    rng_m[k[last], recv[last], sent[last]] = value[last]
    follower = np.repeat(np.arange(1, n), n - 1)  # (F (N-1),)
    source = np.array([j for i in range(1, n) for j in range(n) if j != i], dtype=np.int64)
    r = rng_m[:, follower, source]  # (T, F (N-1))
    ok = np.isfinite(r)
    at = np.broadcast_to(np.arange(steps)[:, None], r.shape)  # (T, L) the step each reading was read at
    if hold:  # the latest reading of each link, kept for up to `hold` steps
        last = np.maximum.accumulate(np.where(ok, at, -1), axis=0)  # (T, L)
        ok = (last >= 0) & (at - last <= hold)
        at = np.where(ok, last, at)
        r = np.where(ok, r[at, np.arange(r.shape[1])], np.nan)
    rss = np.where(ok, enc.p0_dbm - 10.0 * enc.n * np.log10(np.maximum(np.where(ok, r, 1.0), enc.floor_m)),
                   enc.sensitivity_dbm)
    rel = pos[at, source[None]] - pos[at, follower[None]]  # (T, L, 3) source minus receiver, centres, when read
    dist = np.linalg.norm(rel, axis=-1)
    ok_angle = ok & angles  # a range-only radio writes 0 in both angle channels
    az = np.where(ok_angle, np.mod(np.arctan2(rel[..., 1], rel[..., 0]), 2 * np.pi), 0.0)
    el = np.where(ok_angle, np.arcsin(np.clip(rel[..., 2] / np.maximum(dist, 1e-9), -1.0, 1.0)), 0.0)
    names = np.array([S.LEADER_SOURCE] + [str(j) for j in range(1, n)], dtype=object)
    rows_n = steps * len(follower)
    cols = [pa.array(np.repeat(t, len(follower)), pa.float64()),
            pa.array(np.tile(follower, steps).astype(np.int16)),
            pa.array(np.tile(names[source], steps), pa.string()),
            *(pa.array(np.ascontiguousarray(v, dtype=np.float32).reshape(rows_n)) for v in (rss, az, el)),
            pa.array(ok.astype(np.int8).reshape(rows_n))]
    if est is not None:
        msg = np.where(ok[..., None], est[at, source[None]], 0.0)  # (T, L, 4) the source's, sent with the range
        own = np.broadcast_to(est[:, follower], msg.shape)  # (T, L, 4) the follower's own, every row
        cols += [pa.array(np.ascontiguousarray(v[..., k], dtype=np.float32).reshape(rows_n)) for v in (msg, own)
                 for k in range(4)]
    return pa.Table.from_arrays(cols, schema=S.readings_schema(messages=est is not None, **meta))


def _truth(t: np.ndarray, pos: np.ndarray, vel: np.ndarray, order: list[str], meta: dict[str, str]) -> pa.Table:
    steps, n = len(t), len(order)
    rows = steps * n
    cols = [pa.array(np.repeat(t, n), pa.float64()), pa.array(np.repeat(np.arange(steps), n).astype(np.int32)),
            pa.array(np.tile(np.arange(n), steps).astype(np.int16)), pa.array(np.tile(np.array(order, object), steps)),
            *(pa.array(np.ascontiguousarray(a[..., k]).reshape(rows)) for a in (pos, vel) for k in range(3))]
    return pa.Table.from_arrays(cols, schema=S.truth_schema(**meta))


def _ranges_table(rows: dict[str, np.ndarray], step: np.ndarray, meta: dict[str, str]) -> pa.Table:
    to = rows["to_id"]
    to_node = np.array([tag_robot(int(x)) if x > ANCHOR_MAX_ID else f"anchor{int(x)}" for x in to], dtype=object)
    cols = [pa.array(rows["timestamp"]), pa.array(step.astype(np.int32)),
            pa.array(np.array(S.RANGE_KINDS, dtype=object)[rows["kind"]], pa.string()),
            pa.array(np.array([tag_robot(int(x)) for x in rows["from_id"]], dtype=object), pa.string()),
            pa.array(to_node, pa.string()), pa.array(rows["from_id"].astype(np.int16)), pa.array(to.astype(np.int16)),
            pa.array(rows["range"]), pa.array(rows["gt_range"]), pa.array(rows["fpp"])]
    return pa.Table.from_arrays(cols, schema=S.ranges_schema(**meta))
