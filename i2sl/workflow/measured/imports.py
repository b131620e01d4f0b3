"""``i2sl import SOURCE DIR --out LOG``: one measured experiment as a readings log, its truth and its ranges."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path

import numpy as np

from i2sl.config.schema import I2SLConfig
from i2sl.data.importers import IMPORTERS, RangeEncoding, check_out, companion_paths, write_imported
from i2sl.errors import UserError
from i2sl.estimation.own_state import OwnStateNoise
from i2sl.rollout.perception import estimates
from i2sl.sensors.config import SensorConfig
from i2sl.sensors.radios import radio_model


def range_encoding(sensor: SensorConfig) -> RangeEncoding:
    """The range-to-RSS encoding of a ``uwb``-family profile (:mod:`i2sl.sensors.uwb`)."""
    if sensor.family != "uwb":
        raise UserError(f"sensor={sensor.profile}: a measured range is read under a uwb-family profile "
                        f"(family {sensor.family}); use sensor=uwb or a fitted profile")
    radio = radio_model(sensor)
    return RangeEncoding(profile=sensor.profile, p0_dbm=radio.p0_dbm, n=radio.n_los, floor_m=radio.floor_m,
                         sensitivity_dbm=radio.sensitivity_dbm)


def own_state_track(noise: OwnStateNoise, rng: np.random.Generator) -> Callable[[np.ndarray, np.ndarray, float],
                                                                                  np.ndarray]:
    """A function of a truth track (pos, vel (T, N, 3) [m, m/s], dt [s]) giving every robot's own estimate
    (T, N, 4): vx, vy [m/s], yaw rate [rad/s], height [m], drawn step by step as a flight draws it
    (:func:`i2sl.rollout.perception.estimates`: the Flow deck and Kalman noise of ``noise``; true yaw rate 0)."""
    def track(pos: np.ndarray, vel: np.ndarray, dt: float) -> np.ndarray:
        out = np.zeros((*pos.shape[:2], 4))
        state = None
        for k in range(len(pos)):  # a loop over the steps: the velocity error is correlated in time
            state, est = estimates(noise, state, pos[k][None], vel[k][None], dt, rng)
            out[k] = np.concatenate([est.vel_mps[0], est.yaw_rate_radps[0][:, None], est.height_m[0][:, None]], axis=1)
        return out

    return track


def run_import(cfg: I2SLConfig, source: str, src: Path, out: Path, *, leader: str, ends: str = "both",
               hold_s: float = 0.0, messages: bool = False) -> dict:
    """Convert ``src`` with the ``source`` converter at ``cfg.sim.control_hz`` under ``cfg.sensor``'s
    encoding and write the log ``out`` with its truth track and ranges beside it (all or nothing).
    Under a range-only profile (``sensor.uwb.angles=false``) the log's angles are 0.

    ``messages``: the log also gets the message and own-state columns, from the truth track with
    ``cfg.own_state``'s noise (seeded by ``cfg.seed``), flagged ``i2sl.messages=from_truth``.
    """
    if source not in IMPORTERS:
        raise UserError(f"import {source}: unknown source; known: {', '.join(sorted(IMPORTERS))}")
    out = check_out(out)
    extra = {}
    if messages:
        rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, 26]))  # 26: the messages' own stream
        extra = {"own_states": own_state_track(cfg.own_state, rng),
                 "own_state_meta": json.dumps({**asdict(cfg.own_state), "seed": cfg.seed})}
    imported = IMPORTERS[source](Path(src), leader=leader, rate_hz=float(cfg.sim.control_hz),
                                 encoding=range_encoding(cfg.sensor), ends=ends, hold_s=hold_s,
                                 angles=cfg.sensor.uwb.angles, **extra)
    paths = write_imported(out, imported)
    truth, ranges = companion_paths(out)
    return {**imported.summary, "source": source, "log": str(out), "truth": str(truth), "ranges": str(ranges),
            "files": [str(p) for p in paths], "sensor": cfg.sensor.profile}
