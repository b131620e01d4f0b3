"""``i2sl radio-check LOG --profiles uwb,miluv``: simulated radios against the measured one.

Each profile's readings are simulated at the log's true positions (the truth track, every step,
``WORLDS`` independent draws) with the sensor step every flight uses, and compared with what was
measured:

* the range errors: measured ``range - truth`` of the inter-robot ranges (tag to tag, as the
  source gives them) against simulated ``decoded range - centre distance`` of the received
  readings; two-sample Kolmogorov-Smirnov distance D (and its p-value);
* the loss rate: the share of (step, follower, source) readings not received;
* the update intervals: time between two received readings of the same (follower, source),
  median and 95th percentile, and their KS distance.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from scipy import stats

from i2sl.config.compose import load_config
from i2sl.config.schema import I2SLConfig
from i2sl.contracts.readings import RSS, VALID
from i2sl.data import schema as S
from i2sl.data.readings_log import read_log
from i2sl.errors import UserError
from i2sl.sensors.wireless import invert_range_m
from i2sl.workflow.build import world_from_config
from i2sl.workflow.measured.tables import Truth, read_ranges, read_truth

WORLDS = 20  # independent simulated draws of the whole experiment per profile


def intervals_s(valid: np.ndarray, dt: float) -> np.ndarray:
    """Intervals [s] between consecutive received readings of each link; ``valid`` (T, L) bool."""
    out = [np.diff(np.flatnonzero(valid[:, k])) * dt for k in range(valid.shape[1])]  # a loop over the links
    return np.concatenate(out) if out else np.zeros(0)


def simulate(cfg: I2SLConfig, truth: Truth, rng: np.random.Generator, worlds: int = WORLDS) -> np.ndarray:
    """(T, W, F, N, C) readings of ``cfg.sensor`` at the true positions, ``worlds`` independent draws (C = 12
    with ``sensor.messages``: the messages and own states drawn from the true velocities and heights)."""
    world = world_from_config(cfg)
    pos = np.broadcast_to(truth.pos[:, None], (len(truth.t_s), worlds, *truth.pos.shape[1:]))  # (T, W, N, 3)
    vel = np.broadcast_to(truth.vel[:, None], pos.shape)  # (T, W, N, 3)
    out, state = [], None
    for k in range(len(truth.t_s)):
        r, state = world.sense_step(np.ascontiguousarray(pos[k]), state, rng,
                                    vel=np.ascontiguousarray(vel[k]) if cfg.sensor.messages else None)
        out.append(r)
    return np.stack(out)


def sim_errors(cfg: I2SLConfig, readings: np.ndarray, truth: Truth) -> np.ndarray:
    """Decoded range minus true centre distance [m] of every received simulated reading."""
    world = world_from_config(cfg)
    f = readings.shape[2]
    dist = np.linalg.norm(truth.pos[:, None, :] - truth.pos[:, 1:, None], axis=-1)  # (T, F, N) follower -> agent
    dist = np.broadcast_to(dist[:, None], readings.shape[:-1])
    ok = readings[..., VALID] > 0.5
    ok[:, :, np.arange(f), np.arange(1, f + 1)] = False
    return invert_range_m(world.radio, readings[..., RSS][ok].astype(float)) - dist[ok]


def _row(name: str, err: np.ndarray, lost: float, iv: np.ndarray, real_err: np.ndarray | None,
         real_iv: np.ndarray | None) -> dict:
    ks = stats.ks_2samp(err, real_err) if real_err is not None and err.size else None
    ks_iv = stats.ks_2samp(iv, real_iv) if real_iv is not None and iv.size and real_iv.size else None
    return {"radio": name, "errors": int(err.size), "error_mean_m": float(err.mean()) if err.size else float("nan"),
            "error_std_m": float(err.std()) if err.size else float("nan"),
            "ks_error": float(ks.statistic) if ks else None, "ks_error_p": float(ks.pvalue) if ks else None,
            "loss_rate": lost, "interval_median_s": float(np.median(iv)) if iv.size else float("nan"),
            "interval_p95_s": float(np.percentile(iv, 95)) if iv.size else float("nan"),
            "ks_interval": float(ks_iv.statistic) if ks_iv else None}


def table_markdown(rows: list[dict], log: Path, command: str) -> str:
    """The sim-against-real table."""
    def v(x: float | None, fmt: str) -> str:
        return "-" if x is None or (isinstance(x, float) and np.isnan(x)) else format(x, fmt)

    out = [f"Simulated radios against the measured ranges of {log.name} (`{command}`):", "",
           "| radio | range errors | mean [m] | std [m] | KS D of errors (p) | loss rate per step | "
           "interval median [s] | interval p95 [s] | KS D of intervals |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ks = "-" if r["ks_error"] is None else f"{r['ks_error']:.3f} ({r['ks_error_p']:.2g})"
        out.append(f"| {r['radio']} | {r['errors']} | {v(r['error_mean_m'], '+.3f')} | {v(r['error_std_m'], '.3f')} | "
                   f"{ks} | {r['loss_rate']:.3f} | {v(r['interval_median_s'], '.2f')} | "
                   f"{v(r['interval_p95_s'], '.2f')} | {v(r['ks_interval'], '.3f')} |")
    return "\n".join(out) + "\n"


def run_radio_check(cfg: I2SLConfig, log: Path, profiles: list[str], out: Path) -> dict:
    """Compare ``profiles`` with the measured radio of ``log``; write check.json and check.md into ``out``."""
    log = Path(log)
    if not profiles:
        raise UserError("--profiles: give at least one sensor profile, e.g. uwb,miluv")
    real = read_log(log)
    truth = read_truth(log)
    ranges = read_ranges(log)
    if real.followers + 1 != truth.pos.shape[1] or real.steps != len(truth.t_s):
        raise UserError(f"{log}: the log ({real.steps} steps, {real.followers} followers) and its truth track "
                        f"({len(truth.t_s)} steps, {truth.pos.shape[1]} agents) disagree; import it again")
    inter = ranges[S.KIND].astype(str) == "inter"
    real_err = (ranges[S.RANGE_M] - ranges[S.TRUTH_RANGE_M])[inter]
    dt = cfg.sim.control_dt
    f = real.followers
    valid = (real.readings(-105.0)[..., VALID] > 0.5).reshape(real.steps, -1)  # (T, F (F + 1))
    links = [i * (f + 1) + j for i in range(f) for j in range(f + 1) if j != i + 1]
    real_iv = intervals_s(valid[:, links], dt)
    rows = [_row("measured", real_err, float(1 - valid[:, links].mean()), real_iv, None, None)]
    sims = {}
    for k, name in enumerate(profiles):  # a loop over the profiles compared
        pc, _ = load_config([f"sensor={name}", f"swarm.followers={f}", f"sim.control_hz={cfg.sim.control_hz}"])
        if pc.sensor.family != "uwb":
            raise UserError(f"--profiles {name}: family {pc.sensor.family}; only uwb-family profiles carry a range")
        rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, k]))
        sim = simulate(pc, truth, rng)
        err = sim_errors(pc, sim, truth)
        ok = sim[..., VALID] > 0.5  # (T, W, F, N)
        v = np.moveaxis(ok, 1, 0).reshape(ok.shape[1], ok.shape[0], -1)[:, :, links]  # (W, T, L)
        iv = np.concatenate([intervals_s(w, dt) for w in v])
        rows.append(_row(name, err, float(1 - v.mean()), iv, real_err, real_iv))
        sims[name] = {"rate_hz": pc.sensor.rate_hz, "packet_loss": pc.sensor.packet_loss,
                      "channel": pc.sensor.uwb.channel, "range_sigma_m": pc.sensor.uwb.range_sigma_m}
    command = f"i2sl radio-check {log} --profiles {','.join(profiles)}"
    md = table_markdown(rows, log, command)
    result = {"log": str(log), "rows": rows, "profiles": sims, "worlds": WORLDS, "markdown": md, "command": command}
    (out / "check.md").write_text(md)
    (out / "check.json").write_text(json.dumps({k: v for k, v in result.items() if k != "markdown"}, indent=2))
    return result
