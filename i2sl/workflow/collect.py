"""`i2sl collect iteration=i`: DAgger collection into a new dataset version (paper §3.2, eq. 6-7)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from i2sl.config.schema import I2SLConfig
from i2sl.data.schema import FLIGHT, SAMPLES, flight_batch, samples_batch
from i2sl.data.versions import VersionWriter
from i2sl.errors import UserError
from i2sl.flocking.controllers import OracleController
from i2sl.rollout.collect import Chunk, collect_batch
from i2sl.rollout.dagger import DaggerPolicy
from i2sl.rollout.log import FlightLog
from i2sl.sim.metrics import STEP_METRICS
from i2sl.workflow.build import make_controller, world_from_config
from i2sl.workflow.lineage import COLLECTED
from i2sl.workflow.seeding import derive_rng


def check_collect_inputs(cfg: I2SLConfig) -> None:
    """Refuse before anything runs: iteration i >= 2 needs the model of iteration i - 1."""
    from i2sl.policy.checkpoint import model_path  # no torch import: path only

    it = cfg.iteration.index
    if it >= 2 and not model_path(cfg.paths.models, it - 1).is_file():
        raise UserError(f"iteration={it} needs the model of iteration {it - 1}: "
                        f"{model_path(cfg.paths.models, it - 1)} is missing (run `i2sl train iteration={it - 1}`)")


def _records_to_log(recs: list, controller: str, seeds: np.ndarray) -> FlightLog:
    return FlightLog(
        t=np.array([r.t for r in recs]), pos=np.stack([r.pos for r in recs]), vel=np.stack([r.vel for r in recs]),
        cmd=np.stack([r.cmd for r in recs]), readings=np.stack([r.readings for r in recs]),
        alive=np.stack([r.alive for r in recs]),
        metrics={m: np.stack([r.metrics[m] for r in recs]) for m in STEP_METRICS},
        controller=controller, seeds=seeds, takeoff_s=np.zeros(len(seeds)),
        end_reason=np.array(["-"] * len(seeds)))


def run_collect(cfg: I2SLConfig, config: dict, rrd_dir: Path, code_revision: str,
                on_progress: Callable[[int], None] | None = None) -> dict:
    """Collect ``iteration.episodes`` episodes of iteration i under pi_i and commit a version of E_i.

    Args:
        cfg: validated config (experiment=collect is applied by the command).
        config: the resolved config as a plain dict (stored in the manifest).
        rrd_dir: where the first ``collect.rrd_episodes`` episodes are recorded.
        code_revision: code revision for the manifest.
        on_progress: called with the number of finished episodes.

    Returns:
        facts about the collection: dataset, version, rows, beta, episodes, executed shares.
    """
    check_collect_inputs(cfg)
    it = cfg.iteration.index
    beta = cfg.beta.beta(it)
    world = world_from_config(cfg)
    expert = OracleController(cfg.flocking)
    learner = make_controller(cfg, world, "learned", iteration=it - 1) if it >= 2 else None
    history = learner.history if learner is not None else cfg.model.history
    f = cfg.swarm.followers
    episodes, per_batch = cfg.iteration.episodes, min(cfg.iteration.worlds, cfg.iteration.episodes)
    window_steps = max(1, int(round(cfg.beta.window_s * cfg.sim.control_hz)))
    counts = np.zeros(4, dtype=np.int64)
    name = cfg.collect.dataset
    done = 0
    with VersionWriter(cfg.paths.datasets, name, config=config, seed=cfg.seed, code_revision=code_revision,
                       extra={"kind": COLLECTED, "iteration": it, "beta": beta, "mode": cfg.beta.mode, "episodes": episodes}) as writer:

        def write(chunk: Chunk) -> None:
            s = chunk.samples
            counts[:] += np.bincount(s["executed_by"], minlength=4)[:4]
            writer.write(SAMPLES, samples_batch(f, iteration=it, **s, beta=beta))
            fl = chunk.flight
            writer.write(FLIGHT, flight_batch(episode=fl["episode"], step=fl["step"], t=fl["t"], agent=fl["agent"],
                                              pos=fl["pos"], vel=fl["vel"], cmd=fl["cmd"],
                                              controller="dagger" if learner is not None else "oracle"))

        for b, first in enumerate(range(0, episodes, per_batch)):
            ids = np.arange(first, min(first + per_batch, episodes))
            rng = derive_rng(cfg.seed, "collect", it, b)
            policy = DaggerPolicy(expert, learner, beta, cfg.beta.mode, window_steps, len(ids), f, rng)
            if learner is not None:
                learner.reset(len(ids))
            keep = min(cfg.collect.rrd_episodes, len(ids)) if b == 0 else 0
            kept = collect_batch(world, policy, ids, rng, history=history, max_duration_s=cfg.experiment.max_duration_s,
                                 chunk_steps=cfg.collect.chunk_steps, on_chunk=write, keep=keep)
            if keep:
                _record_episodes(rrd_dir, kept, ids[:keep], it, cfg.seed)
            done += len(ids)
            if on_progress is not None:
                on_progress(done)
        version = writer.commit()
    total = int(counts.sum())
    return {"dataset": name, "version": version, "path": str(Path(cfg.paths.datasets) / name / version),
            "iteration": it, "beta": beta, "mode": cfg.beta.mode, "episodes": episodes, "samples": total,
            "flight_hours": total / f / cfg.sim.control_hz / 3600.0,
            "executed_share": {k: (int(c) / total if total else 0.0)
                               for k, c in zip(("expert", "learner", "hold", "blend"), counts, strict=True)}}


def _record_episodes(rrd_dir: Path, kept: list, ids: np.ndarray, iteration: int, seed: int) -> None:
    from i2sl.record import write_flight_rrd

    log = _records_to_log(kept, "dagger", ids.astype(np.int64))
    rrd_dir.mkdir(parents=True, exist_ok=True)
    for e, ep in enumerate(ids):
        write_flight_rrd(rrd_dir / f"iter{iteration}_episode_{int(ep):04d}.rrd", log, e,
                         title=f"collect iteration {iteration} episode {int(ep)} (seed {seed})")
