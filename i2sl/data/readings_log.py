"""The readings log: what a real drone records of its wireless readings, in parquet or CSV.

One row per received reading (columns in :data:`i2sl.data.schema.READINGS_COLUMNS`, documented in
``COLUMN_DOCS["readings"]``): at control time ``t_s`` follower ``follower`` read ``source`` (the
leader, or another follower's id) with ``rss_dbm``, ``azimuth_rad``, ``elevation_rad`` and
``valid``. The followers share one control clock: the distinct ``t_s`` values are the control
steps, and a follower's reading of a source that has no row at a step counts as lost. Rows are
sorted by ``t_s``; rows are counted from 1 in messages, the CSV header not counted.

Optional, all 8 or none: the state columns of a 12-channel reading (``sensor.messages``,
:data:`i2sl.contracts.readings.STATE_CHANNELS`): the source's message (``msg_*``, on the same
exchange as the range) and the follower's own estimate (``own_*``, equal in every row of one
follower at one step). A log with them reads as 12-channel readings, one without as 4; such a log
then has a row for every follower at every step (a lost reading keeps the own state).

:func:`log_table` writes a simulated flight's readings in this format (``i2sl readings``);
:func:`read_log` reads and checks one (``i2sl replay``), naming the first offending row of a
bad log.
"""

from __future__ import annotations

import math
import os
import uuid
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa

from i2sl.contracts.readings import (
    AZ,
    EL,
    OWN,
    RSS,
    STATE_CHANNELS,
    VALID,
    channel_count,
    lost_reading,
)
from i2sl.data import schema as S
from i2sl.errors import UserError

SUFFIXES = (".parquet", ".csv")
ANGLE_SLACK = 1e-5  # [rad] rounding room at the ends of the angle ranges
RATE_TOLERANCE = 0.1  # a step interval may differ from the controller's period by this fraction


def _suffix(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise UserError(f"{path}: a readings log is .parquet or .csv (got {path.suffix or 'no suffix'!r})")
    return suffix


def log_table(t_s: np.ndarray, readings: np.ndarray) -> pa.Table:
    """A flight's readings as a log: every follower's reading of every other agent at every step.

    Args:
        t_s: (T,) control times [s], increasing.
        readings: (T, F, N, C) agent-indexed readings (agent 0 the leader, a follower's own entry
            is skipped); lost readings are written as they are, with ``valid`` 0. C = 4, or 12
            (``sensor.messages``): then the 8 state columns are written too.
    """
    t_s = np.asarray(t_s, dtype=np.float64)
    r = np.asarray(readings)
    steps, f, n, c = r.shape
    if c not in S.READING_WIDTHS:
        raise ValueError(f"readings of {c} channels: a log holds {S.READING_WIDTHS[0]} or {S.READING_WIDTHS[1]}")
    if n != f + 1:
        raise ValueError(f"readings of {f} followers over {n} agents: the log needs the agent-indexed layout (N = F + 1)")
    follower = np.repeat(np.arange(1, f + 1), n - 1)  # (F (N-1),) per step
    source = np.concatenate([[j for j in range(n) if j != i] for i in range(1, f + 1)])
    picked = r[:, follower - 1, source]  # (T, F (N-1), 4)
    rows = steps * len(follower)
    names = np.array([S.LEADER_SOURCE] + [str(j) for j in range(1, n)], dtype=object)
    columns = [
        pa.array(np.repeat(t_s, len(follower)), pa.float64()),
        pa.array(np.tile(follower, steps).astype(np.int16)),
        pa.array(np.tile(names[source], steps), pa.string()),
        *(pa.array(np.ascontiguousarray(picked[..., c], dtype=np.float32).reshape(rows)) for c in (RSS, AZ, EL)),
        pa.array((picked[..., VALID] > 0.5).astype(np.int8).reshape(rows)),
        *(pa.array(np.ascontiguousarray(picked[..., k], dtype=np.float32).reshape(rows)) for k in range(4, c)),
    ]
    return pa.Table.from_arrays(columns, schema=S.readings_schema(messages=c > 4))


def write_log(path: str | Path, table: pa.Table) -> Path:
    """Write a log table to ``path`` (.parquet or .csv), replaced whole through a temporary file."""
    import pyarrow.csv as pc
    import pyarrow.parquet as pq

    path = Path(path)
    suffix = _suffix(path)
    if path.is_dir():
        raise UserError(f"{path}: is a directory; give a file name such as readings.parquet")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        if suffix == ".parquet":
            pq.write_table(table, tmp, compression="zstd")
        else:  # Arrow writes the shortest text that reads back to the same float32 / float64
            pc.write_csv(table.replace_schema_metadata(None), tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


@dataclass(frozen=True)
class ReadingsLog:
    """A checked log, on the control steps.

    Attributes:
        path: the file it was read from.
        t_s: (T,) the distinct control times [s], increasing.
        values: (T, F, F + 1, C) float32 agent-indexed readings (where ``present``); C = 4, or 12
            when the log has the state columns (then the own state also where not ``present``).
        present: (T, F, F + 1) bool, the log has a row for it.
        step_row: (T,) the first row (from 1) of each step.
        row_follower, row_source: (R,) the follower and the source (agent id, 0 the leader) of every
            row, in file order.
    """

    path: Path
    t_s: np.ndarray
    values: np.ndarray
    present: np.ndarray
    step_row: np.ndarray
    row_follower: np.ndarray
    row_source: np.ndarray

    @property
    def followers(self) -> int:
        """F."""
        return self.values.shape[1]

    @property
    def steps(self) -> int:
        """T."""
        return len(self.t_s)

    @property
    def messages(self) -> bool:
        """The log has the 8 state columns: its readings have 12 channels."""
        return self.values.shape[-1] == channel_count(True)

    def readings(self, floor_dbm: float) -> np.ndarray:
        """(T, F, F + 1, C) float32 readings, a reading without a row (and each own entry) lost:
        RSS ``floor_dbm``, zero angles and messages, valid 0, the own state kept (i2sl.contracts.readings)."""
        lost = lost_reading(self.values.shape[-1], floor_dbm)
        if self.messages:  # a lost reading keeps the follower's own state of the step
            lost = np.broadcast_to(lost, self.values.shape).copy()
            lost[..., OWN] = self.values[..., OWN]
        return np.where(self.present[..., None], self.values, lost).astype(np.float32)

    def check_rate(self, dt_s: float, where: str) -> None:
        """Refuse a log whose steps are not ``dt_s`` apart (within :data:`RATE_TOLERANCE`)."""
        if self.steps < 2:
            return
        gaps = np.diff(self.t_s)
        bad = np.flatnonzero(np.abs(gaps - dt_s) > RATE_TOLERANCE * dt_s)
        if bad.size:
            k = int(bad[0]) + 1
            raise UserError(f"{self.path}: row {self.step_row[k]}: t_s {self.t_s[k]:.6g} s is {gaps[k - 1]:.6g} s after "
                            f"the previous step; {where} runs every {dt_s:.6g} s ({1 / dt_s:.6g} Hz): resample the log "
                            "or set sim.control_hz to its rate")

    def check_slots(self, max_neighbours: int | None, where: str) -> None:
        """Refuse a log in which a follower hears more neighbours than the controller has slots."""
        if max_neighbours is None or self.followers - 1 <= max_neighbours:
            return
        f, s = self.row_follower, self.row_source
        rank = np.where(s < f, s - 1, s - 2)  # 0-based place of the source among the follower's neighbours
        r = int(np.flatnonzero((s > 0) & (rank >= max_neighbours))[0])
        raise UserError(f"{self.path}: row {r + 1}: follower {f[r]} hears {self.followers - 1} neighbours (this row's "
                        f"follower {s[r]} is one too many); {where} holds at most {max_neighbours} "
                        f"(set sensor.k_strongest={max_neighbours} to keep the strongest)")


def _read_table(path: Path) -> pa.Table:
    import pyarrow.csv as pc
    import pyarrow.parquet as pq

    if not path.is_file():
        raise UserError(f"{path}: no such file (a readings log, e.g. written by `i2sl readings RUN`)")
    suffix = _suffix(path)
    try:
        if suffix == ".parquet":
            return pq.read_table(path)
        types = {S.T_S: pa.float64(), S.FOLLOWER: pa.float64(), S.SOURCE: pa.string(), S.RSS_DBM: pa.float32(),
                 S.AZIMUTH_RAD: pa.float32(), S.ELEVATION_RAD: pa.float32(), S.VALID: pa.float64(),
                 **{c: pa.float32() for c in S.READINGS_STATE_COLUMNS}}
        return pc.read_csv(path, convert_options=pc.ConvertOptions(column_types=types))
    except (pa.ArrowInvalid, OSError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise UserError(f"{path}: unreadable as {suffix[1:]}: {first}") from None


def _fail(path: Path, row: int, text: str) -> UserError:
    return UserError(f"{path}: row {row + 1}: {text}")


def _numbers(path: Path, table: pa.Table, name: str) -> np.ndarray:
    try:
        col = table.column(name).cast(pa.float64()).to_numpy(zero_copy_only=False)
    except (pa.ArrowInvalid, pa.ArrowNotImplementedError):
        raise UserError(f"{path}: column {name} is not numeric ({table.schema.field(name).type})") from None
    col = np.asarray(col, dtype=np.float64)
    bad = np.flatnonzero(~np.isfinite(col))
    if bad.size:
        raise _fail(path, int(bad[0]), f"{name} is {col[bad[0]]} (every value must be finite; a lost reading "
                    "has valid 0 and finite values)")
    return col


def read_log(path: str | Path) -> ReadingsLog:
    """Read and check a readings log.

    Raises:
        UserError: naming the first offending row: a missing column, a non-finite value, a
            follower or source that is not a follower of the log, repeated or unsorted
            timestamps, ``valid`` other than 0/1, angles outside their range in radians.
    """
    path = Path(path)
    table = _read_table(path)
    missing = [c for c in S.READINGS_COLUMNS if c not in table.column_names]
    if missing:
        raise UserError(f"{path}: no column {', '.join(missing)} (a readings log has {', '.join(S.READINGS_COLUMNS)})")
    if table.num_rows == 0:
        raise UserError(f"{path}: no rows")
    state = [c for c in S.READINGS_STATE_COLUMNS if c in table.column_names]
    if state and len(state) < len(S.READINGS_STATE_COLUMNS):
        lack = [c for c in S.READINGS_STATE_COLUMNS if c not in state]
        raise UserError(f"{path}: has state columns but no {', '.join(lack)} (the message and own-state columns "
                        f"come all {len(S.READINGS_STATE_COLUMNS)} or none)")
    t = _numbers(path, table, S.T_S)
    fol = _numbers(path, table, S.FOLLOWER)
    chans = {c: _numbers(path, table, c) for c in (S.RSS_DBM, S.AZIMUTH_RAD, S.ELEVATION_RAD, S.VALID)}
    back = np.flatnonzero(np.diff(t) < 0)
    if back.size:
        r = int(back[0]) + 1
        raise _fail(path, r, f"t_s {t[r]:.6g} s is before the previous row's {t[r - 1]:.6g} s: sort the log by time")
    odd = np.flatnonzero((fol != np.round(fol)) | (fol < 1))
    if odd.size:
        raise _fail(path, int(odd[0]), f"follower {fol[odd[0]]:g} is unknown: followers are numbered 1..F")
    fol = fol.astype(np.int64)
    f = int(fol.max())
    absent = sorted(set(range(1, f + 1)) - set(np.unique(fol).tolist()))
    if absent:
        r = int(np.flatnonzero(fol > absent[0])[0])
        raise _fail(path, r, f"follower {fol[r]} is unknown: the log has no follower {absent[0]}, and followers are "
                    f"numbered 1..F without gaps")
    src = _sources(path, table, f, fol)
    valid = chans[S.VALID]
    odd = np.flatnonzero((valid != 0) & (valid != 1))
    if odd.size:
        raise _fail(path, int(odd[0]), f"valid is {valid[odd[0]]:g}: it must be 1 (received) or 0 (lost)")
    az, el = chans[S.AZIMUTH_RAD], chans[S.ELEVATION_RAD]
    for name, v, lo, hi in ((S.AZIMUTH_RAD, az, 0.0, 2 * math.pi), (S.ELEVATION_RAD, el, -math.pi / 2, math.pi / 2)):
        out = np.flatnonzero((v < lo - ANGLE_SLACK) | (v > hi + ANGLE_SLACK))
        if out.size:
            x = v[out[0]]
            hint = " - it looks like degrees; the log is in radians" if abs(x) <= 360 else ""
            raise _fail(path, int(out[0]), f"{name} {x:g} is outside [{lo:.4g}, {hi:.4g}] rad{hint}")
    times, step = np.unique(t, return_inverse=True)
    key = (step * (f + 1) + (fol - 1)) * (f + 1) + src
    order = np.argsort(key, kind="stable")
    dup = np.flatnonzero(np.diff(key[order]) == 0)
    if dup.size:
        first, r = int(order[dup[0]]), int(order[dup[0] + 1])
        who = S.LEADER_SOURCE if src[r] == 0 else f"follower {src[r]}"
        raise _fail(path, r, f"repeats row {first + 1}: follower {fol[r]}'s reading of {who} at t_s {t[r]:.6g} s "
                    "(timestamps must not repeat)")
    values = np.zeros((len(times), f, f + 1, channel_count(bool(state))), dtype=np.float32)
    present = np.zeros((len(times), f, f + 1), dtype=bool)
    for c, name in ((RSS, S.RSS_DBM), (AZ, S.AZIMUTH_RAD), (EL, S.ELEVATION_RAD), (VALID, S.VALID)):
        values[step, fol - 1, src, c] = chans[name].astype(np.float32)
    present[step, fol - 1, src] = True
    step_row = np.zeros(len(times), dtype=np.int64)
    step_row[step[::-1]] = np.arange(len(t), 0, -1)  # the first row of each step, counted from 1
    if state:
        _state_channels(path, table, values, step, fol, src, times)
    return ReadingsLog(path=path, t_s=times, values=values, present=present, step_row=step_row,
                       row_follower=fol, row_source=src)


def _state_channels(path: Path, table: pa.Table, values: np.ndarray, step: np.ndarray, fol: np.ndarray,
                    src: np.ndarray, times: np.ndarray) -> None:
    """Fill ``values`` (T, F, F + 1, 12) in place with the log's 8 state columns, checked: finite, and
    one own state per follower and step (equal in its rows, a row for every follower at every step)."""
    cols = np.stack([_numbers(path, table, c) for c in STATE_CHANNELS], axis=1).astype(np.float32)  # (R, 8)
    values[step, fol - 1, src, 4:] = cols
    own_cols = cols[:, OWN.start - 4:]  # (R, 4)
    seen = np.zeros(values.shape[:2], dtype=bool)  # (T, F)
    seen[step, fol - 1] = True
    if not seen.all():
        k, i = (int(x[0]) for x in np.nonzero(~seen))
        raise UserError(f"{path}: follower {i + 1} has no row at t_s {times[k]:.6g} s: a log with the state columns "
                        "has a row for every follower at every step (its own state; a lost reading has valid 0)")
    first = np.full(values.shape[:2], -1, dtype=np.int64)
    first[step[::-1], fol[::-1] - 1] = np.arange(len(step))[::-1]  # the first row of each (step, follower)
    differ = np.flatnonzero((own_cols != own_cols[first[step, fol - 1]]).any(axis=1))
    if differ.size:
        r = int(differ[0])
        raise _fail(path, r, f"follower {fol[r]}'s own state differs from its row {first[step[r], fol[r] - 1] + 1} at "
                    f"the same t_s {times[step[r]]:.6g} s (the own_* columns are one estimate per follower and step)")
    own = own_cols[first]  # (T, F, 4)
    values[..., OWN] = own[:, :, None, :]


def _sources(path: Path, table: pa.Table, followers: int, fol: np.ndarray) -> np.ndarray:
    """(R,) agent id of each row's source: 0 the leader, else the follower id it names."""
    raw = table.column(S.SOURCE).cast(pa.string()).to_numpy(zero_copy_only=False)
    names, inv = np.unique(raw.astype(str), return_inverse=True)
    ids = np.empty(len(names), dtype=np.int64)
    for k, name in enumerate(names):  # a loop over the distinct sources, not the rows
        text = name.strip()
        if text == S.LEADER_SOURCE:
            ids[k] = 0
        elif text.isdigit() and 1 <= int(text) <= followers:
            ids[k] = int(text)
        else:
            r = int(np.flatnonzero(inv == k)[0])
            raise _fail(path, r, f"source {str(name)!r} is unknown: it is {S.LEADER_SOURCE!r} or a follower of the log "
                        f"(1..{followers})")
    src = ids[inv]
    own = np.flatnonzero(src == fol)
    if own.size:
        raise _fail(path, int(own[0]), f"follower {fol[own[0]]} reads itself (source {src[own[0]]})")
    return src
