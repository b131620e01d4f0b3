"""`i2sl readings RUN` and `i2sl replay LOG`: a flight's readings as a log, and a log through a controller.

``i2sl readings`` takes a flights directory (``i2sl zigzag``'s output: config.yaml and
flight.parquet), flies its flights again exactly as they were flown (same config, seed and
generator), checks that the re-flown commands are the ones flight.parquet holds, and writes one
flight's readings in the log format of :mod:`i2sl.data.readings_log`: what a real drone would
record.

``i2sl replay`` feeds a log, step by step, through the receiver a flight uses (every reading, or
the leader and the k strongest) into any readings controller, and writes the setpoint of every
follower at every step (setpoints.parquet), a Rerun recording of the readings and setpoints over
time (replay.rrd), the config and a summary. On a simulated flight's log the setpoints are the
commands that flight logged, bit for bit, at every step its followers flew (during the leader's
head start the flight's followers hover by rule, whatever a controller would say).

A log with the 8 state columns (12-channel readings) replays through every controller: one that
reads the messages (:func:`reads_messages`) gets all 12 channels, any other the 4 radio ones. A
log without them is refused, in one line, for a controller that reads the messages.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from i2sl.config.compose import load_saved_config, override_key
from i2sl.config.schema import I2SLConfig
from i2sl.contracts.controllers import ReadingsController, TruthController
from i2sl.contracts.readings import CHANNELS, STATE_CHANNELS, channel_count
from i2sl.data import schema as S
from i2sl.data.importers import table_metadata
from i2sl.data.readings_log import ReadingsLog, log_table, read_log, write_log
from i2sl.errors import UserError
from i2sl.rollout.log import FlightLog
from i2sl.rollout.perception import ekf_channels_over
from i2sl.rollout.world import World
from i2sl.workflow.artifacts import require_output_dir
from i2sl.workflow.build import make_controller, trained_radio, world_from_config
from i2sl.workflow.evaluation.flights import fly_flights

FLIGHTS_FILES = ("config.yaml", "flight.parquet")


def refly(run: Path) -> tuple[I2SLConfig, FlightLog]:
    """The config of a flights directory and its flights flown again, checked against flight.parquet.

    Raises:
        UserError: not a flights directory, or the re-flown commands differ from flight.parquet's
            (the code, the model or the config's files changed since).
    """
    run = require_output_dir(run, FLIGHTS_FILES, command="i2sl zigzag", what="a flights directory",
                             example="runs/zigzag")
    cfg = load_saved_config(run / "config.yaml")
    try:
        flown = pq.read_table(run / "flight.parquet", columns=[S.EPISODE, S.STEP, S.AGENT, S.CMD_VX, S.CMD_VY, S.CMD_VZ])
    except Exception as exc:  # noqa: BLE001 - any unreadable file is the user's input
        raise UserError(f"{run / 'flight.parquet'}: unreadable ({type(exc).__name__})") from None
    log = fly_flights(cfg)
    e, t, a = (flown.column(c).to_numpy().astype(np.int64) for c in (S.EPISODE, S.STEP, S.AGENT))
    then = np.stack([flown.column(c).to_numpy() for c in (S.CMD_VX, S.CMD_VY, S.CMD_VZ)], axis=1)
    ok = (e.max(initial=-1) < log.flights and t.max(initial=-1) < len(log.t) and a.max(initial=-1) < log.agents
          and int(log.alive.sum()) * log.agents == len(e))
    if not ok or not np.array_equal(log.cmd[t, e, a].astype(np.float32), then):
        raise UserError(f"{run}: flying its flights again does not give the commands of its flight.parquet "
                        "(the code, the model or a config file changed since); fly it again with `i2sl zigzag`")
    return cfg, log


def write_run_readings(run: Path, out: Path, flight: int = 0) -> dict:
    """Write flight ``flight`` of a flights directory as a readings log (``out``: .parquet or .csv)."""
    cfg, log = refly(run)
    if not 0 <= flight < log.flights:
        raise UserError(f"--flight {flight}: {run} has flights 0..{log.flights - 1}")
    if log.readings.shape[3] != log.readings.shape[2] + 1:
        raise UserError(f"{run}: flown under flocking.max_neighbours={cfg.flocking.max_neighbours}: its readings are "
                        "per link, not per agent; fly it with flocking.max_neighbours=0 to log them")
    steps = np.flatnonzero(log.alive[:, flight])
    readings = log.readings[steps, flight][..., :channel_count(True)]  # relative-EKF channels: replay recomputes them
    write_log(out, log_table(log.t[steps], readings))
    return {"run": str(run), "flight": flight, "seed": int(log.seeds[flight]), "steps": len(steps),
            "followers": log.agents - 1, "controller": log.controller, "rows": len(steps) * (log.agents - 1) ** 2,
            "out": str(out)}


def prepare_replay(path: Path, overrides: list[str]) -> tuple[ReadingsLog, list[str]]:
    """The checked log and the overrides it adds: ``swarm.followers`` is the log's swarm size.

    Raises:
        UserError: a bad log (:func:`i2sl.data.readings_log.read_log`), or ``swarm.followers``
            given as another size than the log's.
    """
    log = read_log(path)
    given = [o.partition("=")[2].strip() for o in overrides if override_key(o) == "swarm.followers"]
    if given and given[-1] != str(log.followers):
        raise UserError(f"swarm.followers={given[-1]}: {path} holds {log.followers} followers (leave swarm.followers "
                        "out: a replay takes the log's swarm size)")
    return log, [] if given else [f"swarm.followers={log.followers}"]


def reads_messages(controller: ReadingsController) -> bool:
    """The controller reads each neighbour's message and its own state (12-channel readings): a model
    trained under ``sensor.messages`` (its ``messages``), or Li et al.'s EKF."""
    from i2sl.control.ekf import EkfController

    return bool(getattr(controller, "messages", False)) or isinstance(controller, EkfController)


def fed_readings(readings: np.ndarray, controller: ReadingsController, where: str, source: object,
                 world: World | None = None) -> np.ndarray:
    """``readings`` (T, [W,] F, N, C) as ``controller`` reads them: the 4 radio channels, the 12 with
    the messages, or those and the relative filter's 3 (a model trained on them: its followers' filters
    run here over the steps in order, ``world``'s filter, from the 12; channels already there are kept).

    Raises:
        UserError: the controller reads the messages and ``source`` (a log) has only the 4 radio channels.
    """
    if not reads_messages(controller):
        return readings[..., :len(CHANNELS)]
    if readings.shape[-1] < len(CHANNELS) + len(STATE_CHANNELS):
        raise UserError(f"{source}: {where} needs the message columns {', '.join(STATE_CHANNELS)}; this log has only "
                        f"the {len(CHANNELS)} radio channels (import it with --messages, or log a flight flown under "
                        "sensor.messages=true)")
    msg = readings[..., :len(CHANNELS) + len(STATE_CHANNELS)]
    if getattr(controller, "relative_filter", None) is None:
        return msg
    if readings.shape[-1] == channel_count(True, True):
        return readings
    if world is None:
        raise ValueError("fed_readings: a controller that reads the relative filter needs the world")
    return ekf_channels_over(msg, world.radio, world.ekf_params, world.sim.control_dt, world.sensor.relative_filter)


def replay_commands(cfg: I2SLConfig, log: ReadingsLog,
                    on_progress: Callable[[int], None] | None = None) -> tuple[np.ndarray, np.ndarray, str]:
    """Feed ``log`` step by step into ``cfg.controller``.

    Returns:
        setpoints (T, F, 3) float32 [m/s], the readings fed (T, F, F + 1, C: 12 to a controller that reads
        the messages, else 4) and the controller's name.

    Raises:
        UserError: a controller that reads true positions, a log at another rate than the
            controller's, more neighbours than the controller holds, a log without the message
            columns for a controller that reads them.
    """
    world = world_from_config(cfg)
    controller = make_controller(cfg, world)
    if isinstance(controller, TruthController):
        raise UserError(f"controller={cfg.controller}: reads true positions, not readings; replay a readings "
                        "controller (learned, exported, distilled, onnx, c, inverted, il4mrc)")
    where = f"controller={cfg.controller}"
    log.check_rate(cfg.sim.control_dt, where)
    limit = getattr(controller, "max_neighbours", None)  # an exported C controller's slots; None: any number
    k = cfg.sensor.k_strongest
    if limit is not None and k > limit:
        raise UserError(f"sensor.k_strongest={k}: {where} holds at most {limit} neighbours")
    if not k:
        log.check_slots(limit, where)
    readings = fed_readings(log.readings(cfg.sensor.sensitivity_dbm), controller, where, log.path, world)
    buffer = world.receiver(getattr(controller, "history", 5))
    controller.reset(1)
    out = np.zeros((log.steps, log.followers, 3), dtype=np.float32)
    for step in range(log.steps):
        window = buffer.push(readings[step][None])
        out[step] = controller.command(window)[0]
        if on_progress is not None:
            on_progress(step)
    return out, readings, controller.name


def setpoints_table(t_s: np.ndarray, cmd: np.ndarray, controller: str) -> pa.Table:
    """One row per follower per step (:func:`i2sl.data.schema.setpoints_schema`)."""
    steps, f, _ = cmd.shape
    rows = steps * f
    flat = np.ascontiguousarray(cmd, dtype=np.float32).reshape(rows, 3)
    return pa.Table.from_arrays([
        pa.array(np.repeat(np.asarray(t_s, np.float64), f)),
        pa.array(np.repeat(np.arange(steps), f).astype(np.int32)),
        pa.array(np.tile(np.arange(1, f + 1), steps).astype(np.int16)),
        *(pa.array(np.ascontiguousarray(flat[:, c])) for c in range(3)),
        pa.repeat(pa.scalar(controller, pa.string()), rows),
    ], schema=S.setpoints_schema())


def run_replay(cfg: I2SLConfig, log: ReadingsLog, config_yaml: str, out: Path, *, rrd: bool = True,
               on_progress: Callable[[int], None] | None = None) -> dict:
    """Replay ``log`` through ``cfg.controller`` and write setpoints.parquet, replay.rrd, config.yaml, summary.json
    into ``out`` (the command's temporary output directory, renamed whole once complete)."""
    note = trained_radio(cfg)  # a model trained under another radio: a line, recorded in summary.json
    cmd, readings, name = replay_commands(cfg, log, on_progress)
    pq.write_table(setpoints_table(log.t_s, cmd, name), out / "setpoints.parquet", compression="zstd")
    (out / "config.yaml").write_text(config_yaml)
    if rrd:
        from i2sl.record.rerun_replay import write_replay_rrd  # rerun at the edge

        write_replay_rrd(out / "replay.rrd", log.t_s, readings, cmd,
                         title=f"replay {log.path.name} - {name}",
                         properties={"log": str(log.path), "controller": name, "followers": log.followers,
                                     "steps": log.steps})
    speed = np.linalg.norm(cmd, axis=-1)
    summary = {"log": str(log.path), "controller": name, "followers": log.followers, "steps": log.steps,
               "channels": int(readings.shape[-1]),
               "duration_s": float(log.t_s[-1] - log.t_s[0]), "rate_hz": cfg.sim.control_hz,
               "lost_share": float(1.0 - (readings[..., 3] > 0.5).sum() / (log.steps * log.followers ** 2)),
               "mean_speed_ms": float(speed.mean()), "max_speed_ms": float(speed.max()),
               "rrd": "replay.rrd" if rrd else None,
               **({"trained_radio": note} if note else {}),
               **{k[5:]: v for k, v in table_metadata(log.path).items()
                  if k in (S.META_SOURCE, S.META_ANGLES, S.META_MESSAGES, S.META_EXPERIMENT)}}
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary
