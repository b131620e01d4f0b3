"""The one schema of every table i2sl writes: column names, arrow types, units and batch builders.

Two tables:

* ``samples``: one row per follower per control step (10 Hz) of a DAgger collection: what the
  follower read, what the oracle would have done (the labels) and what was actually flown.
* ``flight``: one row per agent (leader and followers) per control step: true state and command.

Two more, outside the datasets: the ``readings`` log (what a real drone records, one row per
received reading: :mod:`i2sl.data.readings_log`) and the ``setpoints`` a replay of such a log
writes (one row per follower per step). An imported measured experiment (``i2sl import``,
:mod:`i2sl.data.importers`) adds its ``truth`` track (one row per robot per control step) and its
``ranges`` (one row per measured range), written beside its readings log.

Every arrow schema carries ``i2sl.schema_version`` (and ``samples`` also ``i2sl.followers``) in
its metadata. ``SCHEMA_VERSION`` is ``major.minor``: a minor bump only adds columns, a major bump
changes meaning, so readers refuse another major (:func:`check_schema_version`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pyarrow as pa

from i2sl.contracts.readings import CHANNELS, STATE_CHANNELS, WIDTHS
from i2sl.errors import UserError

SCHEMA_VERSION = "1.2"  # 1.1: flight rows carry their iteration; 1.2: samples carry label_reynolds_sum

SAMPLES = "samples"
FLIGHT = "flight"
TABLES = (SAMPLES, FLIGHT)  # the dataset tables
READINGS = "readings"
SETPOINTS = "setpoints"
TRUTH = "truth"  # an imported experiment's truth track (i2sl import)
RANGES = "ranges"  # an imported experiment's measured ranges (i2sl import)

# schema-metadata keys (bytes in arrow, str here)
META_VERSION = "i2sl.schema_version"
META_TABLE = "i2sl.table"
META_FOLLOWERS = "i2sl.followers"

# columns shared by both tables
EPISODE = "episode"
STEP = "step"
T = "t"
AGENT = "agent"

# samples
ITERATION = "iteration"
LEADER_OBS = "leader_obs"
NEIGHBOR_OBS = "neighbor_obs"
LABEL_MIGRATION = "label_migration"
LABEL_REYNOLDS = "label_reynolds"
LABEL_REYNOLDS_SUM = "label_reynolds_sum"
LABEL_COMMAND = "label_command"
ACTION = "action"
EXECUTED_BY = "executed_by"
BETA = "beta"

# flight
ROLE = "role"
X, Y, Z = "x", "y", "z"
VX, VY, VZ = "vx", "vy", "vz"
CMD_VX, CMD_VY, CMD_VZ = "cmd_vx", "cmd_vy", "cmd_vz"
CONTROLLER = "controller"

# readings log (i2sl readings / i2sl replay)
T_S = "t_s"
FOLLOWER = "follower"
SOURCE = "source"
LEADER_SOURCE = "leader"  # the source of the leader's readings; a neighbour's is its follower id
RSS_DBM, AZIMUTH_RAD, ELEVATION_RAD, VALID = CHANNELS
READINGS_COLUMNS = (T_S, FOLLOWER, SOURCE, RSS_DBM, AZIMUTH_RAD, ELEVATION_RAD, VALID)
# optional: all 8 or none, the message and own-state channels of a 12-channel reading (sensor.messages)
READINGS_STATE_COLUMNS = STATE_CHANNELS
# readings-log metadata an importer adds (i2sl.data.importers)
META_SOURCE, META_EXPERIMENT, META_ANGLES = "i2sl.source", "i2sl.experiment", "i2sl.angles"
META_AGENTS, META_ENCODING, META_ENDS = "i2sl.agents", "i2sl.range_encoding", "i2sl.range_ends"
META_HOLD = "i2sl.hold_s"  # an imported log's readings are held this long [s] (0: none)
ANGLES_FROM_TRUTH = "from_truth"  # META_ANGLES of a log whose angles were computed from motion capture
ANGLES_NONE = "none"  # META_ANGLES of a range-only log (imported under sensor.uwb.angles=false): 0 in both angles
META_MESSAGES = "i2sl.messages"  # where an imported log's state columns come from (MESSAGES_FROM_TRUTH)
MESSAGES_FROM_TRUTH = "from_truth"  # messages and own state: the truth track plus the own-state noise model
META_OWN_STATE = "i2sl.own_state"  # the own-state noise (JSON of i2sl.estimation.own_state.OwnStateNoise) they were drawn with
# truth track and ranges table of an imported experiment
ROBOT, FROM_ROBOT, TO_NODE = "robot", "from_robot", "to_node"
FROM_ID, TO_ID, KIND, RANGE_M, TRUTH_RANGE_M, FPP_DBM = "from_id", "to_id", "kind", "range_m", "truth_range_m", "fpp_dbm"
RANGE_KINDS = ("inter", "anchor")  # a range between two robots, or a robot and a fixed anchor

OBS_CHANNELS = len(CHANNELS)  # 4: rss_dbm, azimuth, elevation, valid
READING_WIDTHS = WIDTHS  # 4, 12 with the message and own-state channels, 15 with the relative EKF's
VEC = 3  # x, y, z of a velocity

EXECUTED_BY_VALUES = ("expert", "learner", "hold", "blend")  # index = the int8 code in the dictionary
ROLES = ("leader", "follower")

_F32 = pa.float32()
# Parquet's compliant nested layout names the list child "element"; declaring it so makes a
# schema read back from disk equal to the declared one (pyarrow's default name is "item").
_ELEMENT = pa.field("element", _F32)


def _vec(width: int) -> pa.DataType:
    """fixed_size_list<float32>[width] with the child named as parquet reads it back."""
    return pa.list_(_ELEMENT, width)

_EXECUTED_TYPE = pa.dictionary(pa.int8(), pa.string())
_FLIGHT_FLOATS = (X, Y, Z, VX, VY, VZ, CMD_VX, CMD_VY, CMD_VZ)


class ColumnDoc(NamedTuple):
    """One row of the column reference (rendered into docs/datasets.md)."""

    column: str
    type: str
    unit: str
    meaning: str


COLUMN_DOCS: dict[str, tuple[ColumnDoc, ...]] = {
    SAMPLES: (
        ColumnDoc(ITERATION, "int16", "-", "DAgger iteration that collected the row (1 = pure expert)"),
        ColumnDoc(EPISODE, "int64", "-", "episode id within its iteration; (iteration, episode) is unique in a version"),
        ColumnDoc(STEP, "int32", "-", "control step within the episode (10 Hz)"),
        ColumnDoc(T, "float32", "s", "time since the end of take-off"),
        ColumnDoc(AGENT, "int16", "-", "follower id, 1..F (0 is the leader)"),
        ColumnDoc(LEADER_OBS, "fixed_size_list<float32>[4]", "dBm, rad, rad, -",
                  "the follower's reading of the leader: rss_dbm, azimuth, elevation, valid"),
        ColumnDoc(NEIGHBOR_OBS, "fixed_size_list<float32>[(F-1)*4]", "dBm, rad, rad, -",
                  "readings of the other followers in ascending id order, 4 values each; with sensor.messages "
                  "both reading columns hold 12 values per reading (the 8 message and own-state channels of "
                  "i2sl.contracts.readings follow the 4)"),
        ColumnDoc(LABEL_MIGRATION, "fixed_size_list<float32>[3]", "m/s", "oracle v_mig (eq. 4)"),
        ColumnDoc(LABEL_REYNOLDS, "fixed_size_list<float32>[3]", "m/s",
                  "oracle v_sep + v_coh (eq. 2 + 3), unbounded"),
        ColumnDoc(LABEL_REYNOLDS_SUM, "fixed_size_list<float32>[3]", "m/s",
                  "the part of label_reynolds that is a plain sum over neighbours (reynolds_safe: v_sep; "
                  "reynolds: 0; olfati_saber, vasarhelyi: all of it); the rest is a mean over them (schema 1.2)"),
        ColumnDoc(LABEL_COMMAND, "fixed_size_list<float32>[3]", "m/s",
                  "oracle command: norm-bounded sum (eq. 5)"),
        ColumnDoc(ACTION, "fixed_size_list<float32>[3]", "m/s", "velocity setpoint actually flown"),
        ColumnDoc(EXECUTED_BY, "dictionary<int8, string>", "-",
                  "who chose the executed action: expert, learner, hold (head start) or blend (beta-weighted sum)"),
        ColumnDoc(BETA, "float32", "-", "DAgger mixing probability of the expert at this iteration"),
    ),
    FLIGHT: (
        ColumnDoc(ITERATION, "int16", "-", "DAgger iteration that flew the row (0 = a flight outside the loop, e.g. the oracle)"),
        ColumnDoc(EPISODE, "int64", "-", "episode id within its iteration; (iteration, episode) is unique in a version"),
        ColumnDoc(STEP, "int32", "-", "control step within the episode (10 Hz)"),
        ColumnDoc(T, "float32", "s", "time since the end of take-off"),
        ColumnDoc(AGENT, "int16", "-", "agent id, 0 = leader, 1..F followers"),
        ColumnDoc(ROLE, "string", "-", "leader or follower"),
        *(ColumnDoc(c, "float32", "m", f"true {c} position (world frame)") for c in (X, Y, Z)),
        *(ColumnDoc(c, "float32", "m/s", f"true {c[1]} velocity") for c in (VX, VY, VZ)),
        *(ColumnDoc(c, "float32", "m/s", f"velocity setpoint, {c[-1]}") for c in (CMD_VX, CMD_VY, CMD_VZ)),
        ColumnDoc(CONTROLLER, "string", "-", "name of the controller that flew the agent"),
    ),
    READINGS: (
        ColumnDoc(T_S, "float64", "s", "time of the follower's control step (a shared control clock; rows sorted by it)"),
        ColumnDoc(FOLLOWER, "int16", "-", "the follower that received the reading, 1..F"),
        ColumnDoc(SOURCE, "string", "-", "who sent it: `leader`, or the id of another follower (`1`..`F`)"),
        ColumnDoc(RSS_DBM, "float32", "dBm", "received signal strength"),
        ColumnDoc(AZIMUTH_RAD, "float32", "rad", "angle of arrival in the horizontal plane, world frame, 0..2 pi"),
        ColumnDoc(ELEVATION_RAD, "float32", "rad", "angle of arrival above the horizontal plane, -pi/2..pi/2"),
        ColumnDoc(VALID, "int8", "-", "1 received, 0 lost (a missing row counts as lost)"),
        *(ColumnDoc(c, "float32", u, f"optional (all 8 or none): {m}") for c, u, m in zip(STATE_CHANNELS, (
            "m/s", "m/s", "rad/s", "m", "m/s", "m/s", "rad/s", "m"), (
            "the source's message, sent on the exchange: its velocity estimate, x (own yaw frame = world frame); "
            "every msg_ column is 0 where valid is 0", "the source's message: its velocity estimate, y",
            "the source's message: its yaw rate", "the source's message: its height above the floor",
            "the follower's own estimate: its velocity, x; every own_ column is the same in all rows of one "
            "follower at one step, received or not", "the follower's own estimate: its velocity, y",
            "the follower's own estimate: its yaw rate", "the follower's own estimate: its height above the floor"),
            strict=True)),
    ),
    SETPOINTS: (
        ColumnDoc(T_S, "float64", "s", "time of the control step, as in the log"),
        ColumnDoc(STEP, "int32", "-", "control step index within the log, from 0"),
        ColumnDoc(FOLLOWER, "int16", "-", "follower id, 1..F"),
        *(ColumnDoc(c, "float32", "m/s", f"velocity setpoint, {c[-1]}") for c in (CMD_VX, CMD_VY, CMD_VZ)),
        ColumnDoc(CONTROLLER, "string", "-", "name of the controller that computed it"),
    ),
    TRUTH: (
        ColumnDoc(T_S, "float64", "s", "control step time, the readings log's clock"),
        ColumnDoc(STEP, "int32", "-", "control step index, from 0"),
        ColumnDoc(AGENT, "int16", "-", "agent id as in the log: 0 the leader, 1..F followers"),
        ColumnDoc(ROBOT, "string", "-", "the robot's name in the source (e.g. ifo002)"),
        *(ColumnDoc(c, "float64", "m", f"motion-capture {c} position of the body centre, world frame") for c in (X, Y, Z)),
        *(ColumnDoc(c, "float64", "m/s", f"{c[1]} velocity, central difference of the mocap track") for c in (VX, VY, VZ)),
    ),
    RANGES: (
        ColumnDoc(T_S, "float64", "s", "time the source logged the range"),
        ColumnDoc(STEP, "int32", "-", "the control step it is read at (the next one), -1 outside the log"),
        ColumnDoc(KIND, "string", "-", "`inter` (robot to robot) or `anchor` (robot to a fixed anchor)"),
        ColumnDoc(FROM_ROBOT, "string", "-", "the robot that initiated the exchange"),
        ColumnDoc(TO_NODE, "string", "-", "the other end: a robot name or `anchor<k>`"),
        ColumnDoc(FROM_ID, "int16", "-", "the source's id of the initiating tag"),
        ColumnDoc(TO_ID, "int16", "-", "the source's id of the other tag or anchor"),
        ColumnDoc(RANGE_M, "float64", "m", "the measured range (as the source corrected it)"),
        ColumnDoc(TRUTH_RANGE_M, "float64", "m", "the true tag-to-tag range (motion capture and moment arms)"),
        ColumnDoc(FPP_DBM, "float64", "dBm", "first-path power, mean of the exchange's receptions (NaN if absent)"),
    ),
}


def column_docs_markdown(table: str) -> str:
    """The column reference of ``table`` as a Markdown table (for docs/datasets.md)."""
    lines = ["| column | type | unit | meaning |", "|---|---|---|---|"]
    lines += [f"| `{d.column}` | {d.type} | {d.unit} | {d.meaning} |" for d in COLUMN_DOCS[table]]
    return "\n".join(lines)


def schema_major(version: str) -> int:
    """The major number of a ``major.minor`` version string (ValueError if malformed)."""
    major, _, minor = version.partition(".")
    if not (major.isdigit() and minor.isdigit()):
        raise ValueError(f"schema version {version!r} is not major.minor")
    return int(major)


def check_schema_version(found: object, where: str) -> None:
    """Raise :class:`UserError` unless ``found`` has the major version this code reads.

    Args:
        found: the version recorded with the data (any type: it comes from a file).
        where: the file it was read from, named in the message.
    """
    try:
        ok = schema_major(str(found)) == schema_major(SCHEMA_VERSION)
    except ValueError:
        raise UserError(f"{where}: invalid schema version {found!r} (expected major.minor)") from None
    if not ok:
        raise UserError(f"{where}: schema version {found} is not readable by this i2sl "
                        f"(reads {schema_major(SCHEMA_VERSION)}.x); re-collect or convert the data")


def _metadata(table: str, **extra: object) -> dict[str, str]:
    return {META_VERSION: SCHEMA_VERSION, META_TABLE: table, **{k: str(v) for k, v in extra.items()}}


def samples_schema(followers: int, channels: int = OBS_CHANNELS) -> pa.Schema:
    """The ``samples`` schema for swarms of ``followers`` followers (F >= 2), ``channels`` per reading.

    F = 1 is refused: ``neighbor_obs`` would be a 0-wide fixed_size_list, which parquet cannot
    round-trip (pyarrow 26 fails to read it back). ``channels`` is 4, or 12 with ``sensor.messages``
    (:mod:`i2sl.contracts.readings`): the message and own-state channels widen both reading columns.
    """
    if followers < 2:
        raise ValueError(f"followers={followers}: must be >= 2 (neighbor_obs needs a neighbour)")
    if channels not in READING_WIDTHS:
        raise ValueError(f"channels={channels}: a reading has {', '.join(map(str, READING_WIDTHS))} channels")
    return pa.schema(
        [
            (ITERATION, pa.int16()),
            (EPISODE, pa.int64()),
            (STEP, pa.int32()),
            (T, _F32),
            (AGENT, pa.int16()),
            (LEADER_OBS, _vec(channels)),
            (NEIGHBOR_OBS, _vec((followers - 1) * channels)),
            (LABEL_MIGRATION, _vec(VEC)),
            (LABEL_REYNOLDS, _vec(VEC)),
            (LABEL_REYNOLDS_SUM, _vec(VEC)),
            (LABEL_COMMAND, _vec(VEC)),
            (ACTION, _vec(VEC)),
            (EXECUTED_BY, _EXECUTED_TYPE),
            (BETA, _F32),
        ],
        metadata=_metadata(SAMPLES, **{META_FOLLOWERS: followers}),
    )


def flight_schema() -> pa.Schema:
    """The ``flight`` schema (one row per agent per control step)."""
    return pa.schema(
        [(ITERATION, pa.int16()), (EPISODE, pa.int64()), (STEP, pa.int32()), (T, _F32), (AGENT, pa.int16()),
         (ROLE, pa.string())]
        + [(c, _F32) for c in _FLIGHT_FLOATS]
        + [(CONTROLLER, pa.string())],
        metadata=_metadata(FLIGHT),
    )


def readings_schema(messages: bool = False, **meta: object) -> pa.Schema:
    """The ``readings`` log schema (one row per follower per source per control step); with ``messages`` the 8
    state columns follow (:data:`READINGS_STATE_COLUMNS`); an importer adds ``meta``."""
    state = [(c, _F32) for c in READINGS_STATE_COLUMNS] if messages else []
    return pa.schema([(T_S, pa.float64()), (FOLLOWER, pa.int16()), (SOURCE, pa.string()), (RSS_DBM, _F32),
                      (AZIMUTH_RAD, _F32), (ELEVATION_RAD, _F32), (VALID, pa.int8()), *state],
                     metadata=_metadata(READINGS, **meta))


def setpoints_schema() -> pa.Schema:
    """The ``setpoints`` schema of a replay (one row per follower per control step)."""
    return pa.schema([(T_S, pa.float64()), (STEP, pa.int32()), (FOLLOWER, pa.int16()), (CMD_VX, _F32),
                      (CMD_VY, _F32), (CMD_VZ, _F32), (CONTROLLER, pa.string())], metadata=_metadata(SETPOINTS))


def truth_schema(**meta: object) -> pa.Schema:
    """The ``truth`` track of an imported experiment (one row per agent per control step)."""
    f64 = pa.float64()
    return pa.schema([(T_S, f64), (STEP, pa.int32()), (AGENT, pa.int16()), (ROBOT, pa.string())]
                     + [(c, f64) for c in (X, Y, Z, VX, VY, VZ)], metadata=_metadata(TRUTH, **meta))


def ranges_schema(**meta: object) -> pa.Schema:
    """The ``ranges`` table of an imported experiment (one row per measured range)."""
    f64 = pa.float64()
    return pa.schema([(T_S, f64), (STEP, pa.int32()), (KIND, pa.string()), (FROM_ROBOT, pa.string()),
                      (TO_NODE, pa.string()), (FROM_ID, pa.int16()), (TO_ID, pa.int16()), (RANGE_M, f64),
                      (TRUTH_RANGE_M, f64), (FPP_DBM, f64)], metadata=_metadata(RANGES, **meta))


def channels_of(schema: pa.Schema) -> int:
    """Channels per reading of a ``samples`` schema (the width of ``leader_obs``: 4, or 12 with messages)."""
    return schema.field(LEADER_OBS).type.list_size


def followers_of(schema: pa.Schema) -> int:
    """F recorded in a ``samples`` schema's metadata (ValueError if absent)."""
    raw = (schema.metadata or {}).get(META_FOLLOWERS.encode())
    if raw is None:
        raise ValueError("schema has no i2sl.followers metadata")
    return int(raw)


# ---------------------------------------------------------------------------------------------
# batch builders: numpy in, RecordBatch out, no Python loop over rows


def _column(name: str, values: object, rows: int, dtype: type) -> pa.Array:
    """A 1-D column of ``rows`` values; a scalar is broadcast (e.g. one beta per iteration)."""
    arr = np.asarray(values)
    if arr.ndim == 0:
        arr = np.broadcast_to(arr, (rows,))
    if arr.shape != (rows,):
        raise ValueError(f"{name}: shape {arr.shape}, expected ({rows},)")
    return pa.array(np.ascontiguousarray(arr, dtype=dtype))


def _fixed(name: str, values: object, rows: int, width: int) -> pa.FixedSizeListArray:
    """A fixed_size_list<float32>[width] column from any (rows, ...) array of rows*width values."""
    arr = np.asarray(values, dtype=np.float32)
    if arr.shape[:1] != (rows,) or arr.size != rows * width:
        raise ValueError(f"{name}: shape {arr.shape}, expected ({rows}, {width}) values per row")
    flat = pa.array(np.ascontiguousarray(arr).reshape(-1))  # zero-copy for contiguous float32
    return pa.FixedSizeListArray.from_arrays(flat, type=_vec(width))


def _codes(name: str, values: object, rows: int, vocabulary: tuple[str, ...]) -> np.ndarray:
    """int8 codes into ``vocabulary`` from strings or already-coded ints (scalar broadcast)."""
    arr = np.asarray(values)
    if arr.ndim == 0:
        arr = np.broadcast_to(arr, (rows,))
    if arr.shape != (rows,):
        raise ValueError(f"{name}: shape {arr.shape}, expected ({rows},)")
    if arr.dtype.kind in "iu":
        codes = arr.astype(np.int8)
        bad = (arr < 0) | (arr >= len(vocabulary))
    else:
        words = arr.astype(str)
        codes = np.full(rows, -1, dtype=np.int8)
        for code, word in enumerate(vocabulary):  # a loop over the vocabulary, not the rows
            codes[words == word] = code
        bad = codes < 0
    if bad.any():
        raise ValueError(f"{name}: values must be one of {vocabulary}, got {np.unique(arr[bad])[:5]}")
    return codes


def samples_batch(
    followers: int,
    *,
    iteration: object,
    episode: object,
    step: object,
    t: object,
    agent: object,
    leader_obs: np.ndarray,
    neighbor_obs: np.ndarray,
    label_migration: np.ndarray,
    label_reynolds: np.ndarray,
    label_reynolds_sum: np.ndarray,
    label_command: np.ndarray,
    action: np.ndarray,
    executed_by: object,
    beta: object,
) -> pa.RecordBatch:
    """R ``samples`` rows from numpy arrays (row r = one follower at one step).

    Args:
        followers: F, fixes the width of ``neighbor_obs``.
        iteration, episode, step, t, agent: (R,) or scalars (broadcast); t in [s], agent 1..F.
        leader_obs: (R, C) reading of the leader, C = 4 or 12 (see i2sl.contracts.readings).
        neighbor_obs: (R, F-1, C) or (R, (F-1)*C) readings of the other followers, ascending id.
        label_migration, label_reynolds, label_reynolds_sum, label_command: (R, 3) oracle terms [m/s].
        action: (R, 3) executed velocity setpoint [m/s].
        executed_by: (R,) or scalar, "expert"/"learner"/"hold"/"blend" or their codes 0/1/2/3.
        beta: (R,) or scalar expert mixing probability.

    Returns:
        A batch with exactly :func:`samples_schema` (followers).
    """
    rows = int(np.shape(leader_obs)[0])
    channels = int(np.shape(leader_obs)[-1]) if np.ndim(leader_obs) == 2 else OBS_CHANNELS
    schema = samples_schema(followers, channels)
    codes = _codes(EXECUTED_BY, executed_by, rows, EXECUTED_BY_VALUES)
    columns = [
        _column(ITERATION, iteration, rows, np.int16),
        _column(EPISODE, episode, rows, np.int64),
        _column(STEP, step, rows, np.int32),
        _column(T, t, rows, np.float32),
        _column(AGENT, agent, rows, np.int16),
        _fixed(LEADER_OBS, leader_obs, rows, channels),
        _fixed(NEIGHBOR_OBS, neighbor_obs, rows, (followers - 1) * channels),
        _fixed(LABEL_MIGRATION, label_migration, rows, VEC),
        _fixed(LABEL_REYNOLDS, label_reynolds, rows, VEC),
        _fixed(LABEL_REYNOLDS_SUM, label_reynolds_sum, rows, VEC),
        _fixed(LABEL_COMMAND, label_command, rows, VEC),
        _fixed(ACTION, action, rows, VEC),
        pa.DictionaryArray.from_arrays(pa.array(codes), pa.array(EXECUTED_BY_VALUES)),
        _column(BETA, beta, rows, np.float32),
    ]
    return pa.RecordBatch.from_arrays(columns, schema=schema)


def flight_batch(
    *,
    iteration: object,
    episode: object,
    step: object,
    t: object,
    agent: object,
    pos: np.ndarray,
    vel: np.ndarray,
    cmd: np.ndarray,
    controller: str | object,
    role: object | None = None,
) -> pa.RecordBatch:
    """R ``flight`` rows from numpy arrays (row r = one agent at one step).

    Args:
        iteration, episode, step, t, agent: (R,) or scalars (broadcast); t in [s], agent 0 = leader.
        pos: (R, 3) true positions [m].
        vel: (R, 3) true velocities [m/s].
        cmd: (R, 3) velocity setpoints [m/s].
        controller: controller name, a scalar or (R,) strings.
        role: (R,) "leader"/"follower" (or codes 0/1); default derived from ``agent == 0``.

    Returns:
        A batch with exactly :func:`flight_schema`.
    """
    rows = int(np.shape(pos)[0])
    agent_col = _column(AGENT, agent, rows, np.int16)
    if role is None:
        codes = (agent_col.to_numpy() != 0).astype(np.int8)
    else:
        codes = _codes(ROLE, role, rows, ROLES)
    # string columns are stored plain (parquet dictionary-encodes them on disk anyway)
    role_col = pa.DictionaryArray.from_arrays(pa.array(codes), pa.array(ROLES)).cast(pa.string())
    ctrl = np.asarray(controller)
    if ctrl.ndim == 0:
        ctrl_col = pa.repeat(pa.scalar(str(ctrl), pa.string()), rows)
    elif ctrl.shape == (rows,):
        ctrl_col = pa.array(ctrl.astype(str), pa.string())
    else:
        raise ValueError(f"controller: shape {ctrl.shape}, expected () or ({rows},)")
    vecs = []
    for name, arr in (("pos", pos), ("vel", vel), ("cmd", cmd)):
        a = np.asarray(arr, dtype=np.float32)
        if a.shape != (rows, VEC):
            raise ValueError(f"{name}: shape {a.shape}, expected ({rows}, 3)")
        vecs += [pa.array(np.ascontiguousarray(a[:, k])) for k in range(VEC)]
    columns = [
        _column(ITERATION, iteration, rows, np.int16),
        _column(EPISODE, episode, rows, np.int64),
        _column(STEP, step, rows, np.int32),
        _column(T, t, rows, np.float32),
        agent_col,
        role_col,
        *vecs,
        ctrl_col,
    ]
    return pa.RecordBatch.from_arrays(columns, schema=flight_schema())
