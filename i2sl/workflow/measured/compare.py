"""``i2sl replay-compare LOG``: a real log through readings controllers, against two references (open loop).

For each controller (``learned``, ``inverted``, ...) the real log is fed step by step exactly as
``i2sl replay`` feeds it (:func:`i2sl.workflow.deployment.replay.replay_commands`), and each follower's
setpoint is compared with:

* (a) the oracle's command (``cfg.flocking``'s expert) on the truth track: true positions and
  velocities of every robot at the step;
* (b) the same controller fed readings simulated under ``cfg.sensor`` at the same true positions
  (``DRAWS`` independent draws): the sim-to-real gap in command space.

|Δ| is the Euclidean norm of the 3-D setpoint difference [m/s]; the table gives its median and
95th percentile over the steps (and draws) per follower. This is open loop: the robots flew
their own paths, not the controller's, so no collision or spacing follows from it.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from i2sl.config.schema import I2SLConfig
from i2sl.contracts.controllers import TruthView
from i2sl.data import schema as S
from i2sl.data.readings_log import ReadingsLog, read_log
from i2sl.errors import UserError
from i2sl.flocking.controllers import OracleController
from i2sl.workflow.build import make_controller, world_from_config
from i2sl.workflow.deployment.replay import fed_readings, prepare_replay, replay_commands
from i2sl.workflow.measured.check import simulate
from i2sl.workflow.measured.tables import log_meta, read_truth

DRAWS = 5  # simulated draws of the readings for reference (b)


def log_overrides(log: Path, overrides: list[str]) -> list[str]:
    """The overrides a log implies (its swarm size), as ``i2sl replay`` adds them."""
    return prepare_replay(Path(log), overrides)[1]


def check_encoding(cfg: I2SLConfig, log: Path) -> None:
    """Refuse a log whose ranges were encoded under another range-to-RSS encoding than ``cfg.sensor``'s."""
    from i2sl.workflow.measured.imports import range_encoding

    raw = log_meta(log).get(S.META_ENCODING)
    if raw is None:
        return
    enc, now = json.loads(raw), range_encoding(cfg.sensor)
    if abs(enc["p0_dbm"] - now.p0_dbm) > 1e-6 or abs(enc["n"] - now.n) > 1e-9:
        raise UserError(f"{log}: its ranges are encoded for sensor={enc['profile']} (P0 {enc['p0_dbm']:.3f} dBm, "
                        f"n {enc['n']:g}); sensor={cfg.sensor.profile} decodes them differently: import it again "
                        f"with sensor={cfg.sensor.profile}")


def oracle_commands(cfg: I2SLConfig, pos: np.ndarray, vel: np.ndarray) -> np.ndarray:
    """(T, F, 3) the expert's command on the truth track ``pos``, ``vel`` (T, N, 3)."""
    oracle = OracleController(cfg.flocking)
    return np.stack([oracle.command(TruthView(pos=pos[k][None], vel=vel[k][None]))[0] for k in range(len(pos))])


def sim_commands(cfg: I2SLConfig, controller_name: str, readings: np.ndarray) -> np.ndarray:
    """(T, W, F, 3) a controller's setpoints on simulated readings (T, W, F, N, C), W worlds at once."""
    world = world_from_config(cfg)
    controller = make_controller(cfg, world, controller_name)
    readings = fed_readings(readings, controller, f"controller={controller_name}", f"sensor={cfg.sensor.profile}", world)
    buffer = world.receiver(getattr(controller, "history", 5))
    controller.reset(readings.shape[1])
    return np.stack([controller.command(buffer.push(readings[k])) for k in range(len(readings))])


def stats_of(d: np.ndarray) -> tuple[float, float]:
    """Median and 95th percentile of |Δ| values."""
    return float(np.median(d)), float(np.percentile(d, 95))


def run_replay_compare(cfg: I2SLConfig, log: Path, controllers: list[str], out: Path, also: str = "") -> dict:
    """The replay table of ``controllers`` on ``log``; writes compare.json and compare.md into ``out``.

    ``also``: a sensor profile (e.g. the fitted ``miluv``, composed on its own as ``i2sl
    radio-check`` does, so no platform override applies) whose simulated readings give a third
    reference (c): the radio's error and sparsity as fitted, without the rest of the real log. It keeps
    the run's channels, so the same controller reads it: with ``sensor.messages`` the messages, and
    under a range-only run (``sensor.uwb.angles=false``) no angles.
    """
    log = Path(log)
    if not controllers:
        raise UserError("--controllers: give at least one readings controller, e.g. learned,inverted")
    real: ReadingsLog = read_log(log)
    truth = read_truth(log)
    if real.steps != len(truth.t_s) or real.followers + 1 != truth.pos.shape[1]:
        raise UserError(f"{log}: the log and its truth track disagree; import it again")
    check_encoding(cfg, log)
    oracle = oracle_commands(cfg, truth.pos, truth.vel)  # (T, F, 3)
    rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, 25]))
    sim = simulate(cfg, truth, rng, DRAWS)  # (T, W, F, N, C)
    sim_also = None
    if also:
        from i2sl.config.compose import load_config

        same = [f"sensor.messages={str(cfg.sensor.messages).lower()}"]
        if cfg.sensor.family == "uwb" and not cfg.sensor.uwb.angles:
            same.append("sensor.uwb.angles=false")
        a_cfg, _ = load_config([f"sensor={also}", f"swarm.followers={real.followers}",
                                f"sim.control_hz={cfg.sim.control_hz}", *same])
        check_encoding(a_cfg, log)
        sim_also = simulate(a_cfg, truth, rng, DRAWS)
    rows, per = [], {}
    for name in controllers:  # a loop over the controllers compared
        c_cfg = _with(cfg, name)
        cmd, _, label = replay_commands(c_cfg, real)  # (T, F, 3): what `i2sl replay` computes
        cs = sim_commands(c_cfg, name, sim)  # (T, W, F, 3)
        ca = sim_commands(c_cfg, name, sim_also) if sim_also is not None else None
        per[name] = {"real": cmd.tolist()}
        for i in range(real.followers):
            a = np.linalg.norm(cmd[:, i] - oracle[:, i], axis=-1)
            b = np.linalg.norm(cmd[:, i, None] - cs[:, :, i], axis=-1).ravel()
            c = np.linalg.norm(cs[:, :, i] - oracle[:, None, i], axis=-1).ravel()
            rows.append({"controller": label, "follower": i + 1, "robot": truth.robots[i + 1],
                         "vs_oracle": stats_of(a), "vs_sim": stats_of(b), "sim_vs_oracle": stats_of(c),
                         "vs_also": None if ca is None else stats_of(np.linalg.norm(cmd[:, i, None] - ca[:, :, i],
                                                                                    axis=-1).ravel()),
                         "mean_speed_ms": float(np.linalg.norm(cmd[:, i], axis=-1).mean()),
                         "oracle_speed_ms": float(np.linalg.norm(oracle[:, i], axis=-1).mean())})
    meta = log_meta(log)
    command = f"i2sl replay-compare {log} --controllers {','.join(controllers)}" + (f" --also {also}" if also else "")
    md = table_markdown(rows, log, command, meta.get(S.META_ANGLES), cfg.sensor.profile, also,
                        messages=meta.get(S.META_MESSAGES))
    result = {"log": str(log), "rows": rows, "sensor": cfg.sensor.profile, "draws": DRAWS, "steps": real.steps,
              "also": also or None, "angles": meta.get(S.META_ANGLES),
              "messages": meta.get(S.META_MESSAGES), "open_loop": True, "command": command, "markdown": md}
    (out / "compare.md").write_text(md)
    (out / "compare.json").write_text(json.dumps({k: v for k, v in result.items() if k != "markdown"}, indent=2))
    return result


def _with(cfg: I2SLConfig, controller: str) -> I2SLConfig:
    from dataclasses import replace

    return replace(cfg, controller=controller)


def table_markdown(rows: list[dict], log: Path, command: str, angles: str | None, sensor: str = "",
                   also: str = "", messages: str | None = None) -> str:
    """The replay table (open loop)."""
    note = " Angles from motion capture (flagged in the log)." if angles == S.ANGLES_FROM_TRUTH else ""
    if messages == S.MESSAGES_FROM_TRUTH:
        note += " Messages and own state from the truth track with the own-state noise (flagged in the log)."
    extra = f" (c) vs same controller on sensor={also} readings |" if also else ""
    out = [f"Open-loop replay of {log.name} (`{command}`): |Δ| of the 3-D setpoint [m/s], median / 95th percentile "
           f"over the steps.{note}", "",
           f"| controller | follower | (a) vs oracle on truth | (b) vs same controller on sensor={sensor} readings |"
           f"{extra} (b) vs oracle | mean setpoint [m/s] | mean oracle [m/s] |",
           "|---|---|---|---|" + ("---|" if also else "") + "---|---|---|"]
    for r in rows:
        f = lambda p: f"{p[0]:.3f} / {p[1]:.3f}"  # noqa: E731
        c = f" {f(r['vs_also'])} |" if also else ""
        out.append(f"| {r['controller']} | {r['follower']} ({r['robot']}) | {f(r['vs_oracle'])} | {f(r['vs_sim'])} |"
                   f"{c} {f(r['sim_vs_oracle'])} | {r['mean_speed_ms']:.3f} | {r['oracle_speed_ms']:.3f} |")
    return "\n".join(out) + "\n"
