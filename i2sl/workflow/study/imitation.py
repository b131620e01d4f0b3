"""Imitation error where it counts: on flights the learned controller flew (its own state distribution).

Ross et al. 2011 (DAgger, §3) bound a learner's cost by its error under the distribution of states
it induces itself, not under the expert's; the validation loss of ``i2sl train`` is the latter (the
aggregate's held-out episodes, flown mostly by the expert). Here the learned controller flies the
evaluation cells (the same seeds as ``i2sl evaluate``, so the same spawns and noise streams), and at
every state it visited the expert's answer from the true positions is compared with:

- the learner's F1 output (against the expert's migration term, eq. 4) and F2 output (against its
  Reynolds terms, eq. 2 + 3), and its bounded command (against the expert's, eq. 5);
- the sensor-inverted baseline's terms on the same reading windows. It knows the radio model, so its
  error is a floor for a controller that reads only the readings under this radio.

Per part: the RMSE of the vector difference, sqrt(mean |Δ|^2), and the 95th percentile of |Δ| [m/s],
over every live follower-step after the leader's head start.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from i2sl.config.controllers import for_radio
from i2sl.config.schema import I2SLConfig
from i2sl.contracts.controllers import ReadingsController
from i2sl.contracts.readings import ReadingWindow
from i2sl.flocking.experts import expert_command
from i2sl.rollout.experiment import fly_experiment
from i2sl.workflow.build import make_controller, world_from_config
from i2sl.workflow.evaluation.evaluate import cell_config
from i2sl.workflow.seeding import derive_rng

PARTS = ("f1", "f2", "command")  # F1 vs migration, F2 vs Reynolds, the bounded sum vs the expert's command


class HeadProbe(ReadingsController):
    """Flies the learned controller and keeps, per call, its heads' and the inverted baseline's terms.

    ``keep`` scales the heads before they are summed and bounded: (1, 1) flies the learned
    controller exactly (the same torch operations as :class:`~i2sl.policy.controller.LearnedController`);
    (1, 0) is "F2 off" and (0, 1) "F1 off" (the ablations of :mod:`i2sl.workflow.study.tables`).
    """

    name = "learned"

    def __init__(self, learned, inverted=None, keep: tuple[float, float] = (1.0, 1.0)) -> None:  # noqa: ANN001
        self.learned = learned
        self.inverted = inverted
        self.keep = keep
        self.history = learned.history
        self.calls: list[tuple[np.ndarray, ...]] = []

    def reset(self, worlds: int) -> None:
        self.calls = []
        if self.inverted is not None:
            self.inverted.reset(worlds)

    def observe(self, window: ReadingWindow) -> None:
        """The head start: a baseline with an estimator (controller=ekf) keeps it running."""
        if self.inverted is not None:
            self.inverted.observe(window)

    def command(self, window: ReadingWindow) -> np.ndarray:
        e, f = window.readings.shape[:2]
        mig, rey = self.learned.heads(window)  # (E F, 3) each
        if self.keep != (1.0, 1.0):
            mig, rey = mig * self.keep[0], rey * self.keep[1]
        cmd = self.learned.bound(mig, rey).reshape(e, f, 3)
        if self.inverted is not None:
            imig, irey = self.inverted.heads(window)
            self.calls.append((mig.double().numpy().reshape(e, f, 3), rey.double().numpy().reshape(e, f, 3), cmd,
                               imig, irey))
        return cmd


def baseline_of(cfg: I2SLConfig) -> str:
    """The readings-only floor of a radio: the inverted baseline, or Li et al.'s EKF where the radio ranges only."""
    return "inverted" if "inverted" in for_radio(["inverted"], cfg.sensor) else "ekf"


def _stats(delta: np.ndarray) -> dict[str, float]:
    """RMSE and p95 of |Δ| [m/s] of differences (R, 3)."""
    d = np.linalg.norm(delta, axis=-1)
    return {"rmse": float(np.sqrt(np.mean(d**2))) if d.size else float("nan"),
            "p95": float(np.percentile(d, 95)) if d.size else float("nan")}


def cell_errors(cfg: I2SLConfig, exp: str, spawn: str, iteration: int) -> dict[str, np.ndarray]:
    """The differences (R, 3) of each part of one cell's flights, learner and baseline, at the learner's states."""
    ccfg = cell_config(cfg, exp, spawn)
    world = world_from_config(ccfg)
    probe = HeadProbe(make_controller(ccfg, world, "learned", iteration=iteration),
                      make_controller(ccfg, world, baseline_of(ccfg)))
    rng = derive_rng(cfg.seed, "evaluate", exp, spawn)  # the evaluation's generator: the same flights
    log = fly_experiment(world, probe, ccfg.experiment, rng, cfg.seed)
    calls = len(probe.calls)
    if not calls:  # every flight ended within the leader's head start: no state the learner flew
        return {}
    t0 = log.pos.shape[0] - calls  # the head start: steps before the first call
    pos, vel = log.pos[t0:], log.vel[t0:]  # (T, E, N, 3)
    t, e, n, _ = pos.shape
    lab = expert_command(world.flocking, pos.reshape(t * e, n, 3), vel.reshape(t * e, n, 3))
    live = np.broadcast_to(log.alive[t0:, :, None], (t, e, n - 1)).reshape(-1)  # (T E F,)
    got = [np.stack([c[i] for c in probe.calls]).reshape(-1, 3)[live] for i in range(5)]
    ref = [x.reshape(-1, 3)[live] for x in (lab.migration, lab.reynolds, lab.command)]
    return {"learned_f1": got[0] - ref[0], "learned_f2": got[1] - ref[1], "learned_command": got[2] - ref[2],
            "inverted_f1": got[3] - ref[0], "inverted_f2": got[4] - ref[1]}


def imitation_errors(cfg: I2SLConfig, iteration: int, flights: int) -> dict:
    """Per controller and part, RMSE and p95 of |Δ| [m/s] over every evaluation cell (``flights`` each)."""
    cfg = dataclasses.replace(cfg, evaluate=dataclasses.replace(cfg.evaluate, flights=flights))
    deltas: dict[str, list[np.ndarray]] = {}
    for exp in cfg.evaluate.experiments:
        for spawn in cfg.evaluate.spawns:
            for k, v in cell_errors(cfg, exp, spawn, iteration).items():
                deltas.setdefault(k, []).append(v)
    out: dict = {"iteration": iteration, "flights_per_cell": flights, "cells": len(cfg.evaluate.experiments)
                 * len(cfg.evaluate.spawns), "baseline": baseline_of(cfg)}  # the "inverted_*" keys hold its errors
    for k, parts in deltas.items():
        d = np.concatenate(parts)
        out["states"] = int(len(d))
        for stat, v in _stats(d).items():
            out[f"{k}_{stat}"] = v
    return out
