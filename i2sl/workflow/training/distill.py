"""`i2sl distill iteration=i`: a small onboard controller trained by DAgger against iteration i's network.

1. The student (the ``model`` group; the command selects ``model=tiny``) is fitted to the
   teacher's F1 and F2 outputs on every window of the iteration's aggregate
   (``distill.teacher=expert``: to the oracle's labels instead).
2. ``distill.rounds`` times: the student, exported and flown by the numpy runner, flies
   ``distill.episodes`` collection episodes (the collection world: random pilot, mixed spawn; a
   share ``distill.beta`` of follower-steps by the expert), the teacher labels every visited
   state, the rows join the training data, and the student is fitted again (warm start).
3. ``models/iter<i>/model_small.safetensors`` (the student), ``controller_small.npz`` (its
   torch-free export, flown by ``controller=distilled``) and ``distill.json`` (per round: rows,
   validation error against the teacher, what happened in the student's episodes).
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable

import numpy as np

from i2sl.artefacts.fit import refuse_filter
from i2sl.artefacts.layout import (
    controller_path,
    distill_summary_path,
    model_path,
    small_model_path,
)
from i2sl.config.controllers import flown_filter
from i2sl.config.schema import I2SLConfig
from i2sl.errors import UserError
from i2sl.workflow.collection.lineage import AGGREGATED, require_version
from i2sl.workflow.seeding import derive_rng

ROUND_KEY = 1000  # iteration key of round r's rows: 1000 + r (tracks never meet the aggregate's)


def _fly_round(cfg: I2SLConfig, world, expert, student, round_: int):  # noqa: ANN001, ANN202
    """The student's collection episodes of one round as TrainingData (expert labels), and facts."""
    from i2sl.policy.train import TrainingData
    from i2sl.policy.windows import sort_rows
    from i2sl.rollout.collect import collect_batch
    from i2sl.rollout.dagger import HOLD, LEARNER, DaggerPolicy

    keys = ("episode", "step", "agent", "leader_obs", "neighbor_obs", "label_migration", "label_reynolds", "executed_by")
    parts: list[dict] = []
    n, f, it = cfg.distill.episodes, cfg.swarm.followers, cfg.iteration.index
    per = min(cfg.distill.worlds, n)
    for b, start in enumerate(range(0, n, per)):
        ids = np.arange(start, min(start + per, n))
        rng = derive_rng(cfg.seed, "distill", it, round_, b)
        policy = DaggerPolicy(expert, student, cfg.distill.beta, "coin", 1, len(ids), f, rng)
        student.reset(len(ids))
        collect_batch(world, policy, ids, rng, history=student.history, max_duration_s=cfg.experiment.max_duration_s,
                      chunk_steps=cfg.collect.chunk_steps, background=False,
                      on_chunk=lambda c: parts.append({k: c.samples[k] for k in keys}))
    cols = {k: np.concatenate([p[k] for p in parts]) for k in keys}
    it_col = np.full(len(cols["step"]), ROUND_KEY + round_, np.int64)
    order = sort_rows(it_col, cols["episode"], cols["agent"], cols["step"])
    data = TrainingData(iteration=it_col[order], episode=cols["episode"][order], agent=cols["agent"][order],
                        step=cols["step"][order], leader=cols["leader_obs"][order],
                        neighbours=cols["neighbor_obs"][order].reshape(-1, f - 1, cols["leader_obs"].shape[-1]),
                        label_migration=cols["label_migration"][order].astype(np.float32),
                        label_reynolds=cols["label_reynolds"][order].astype(np.float32))
    steps = np.bincount(cols["episode"] - cols["episode"].min()) // f  # (episodes,) steps flown
    flown = cols["executed_by"] != HOLD  # the head start hovers: nobody's command
    facts = {"episodes": n, "new_rows": len(data),
             "learner_share": float(np.mean(cols["executed_by"][flown] == LEARNER)) if flown.any() else 0.0,
             "episodes_ended_early": int((steps < int(round(cfg.experiment.max_duration_s * cfg.sim.control_hz))).sum())}
    return data, facts


def run_distill(cfg: I2SLConfig, config: dict, on_round: Callable[[int], None] | None = None) -> dict:
    """Distill iteration i's network into ``cfg.model`` (see the module docstring); a summary."""
    from i2sl.artefacts.export_npz import export_net, net_arrays
    from i2sl.artefacts.onboard import OnboardController, OnboardNet
    from i2sl.flocking.controllers import OracleController
    from i2sl.policy.checkpoint import load_checkpoint, save_checkpoint
    from i2sl.policy.distill import concat, relabel, teacher_labels
    from i2sl.policy.features import FeatureLayout
    from i2sl.policy.train import train_model
    from i2sl.workflow.build import world_from_config
    from i2sl.workflow.training.train import load_training_data

    t0 = time.monotonic()
    if cfg.model.pooling == "split":
        raise UserError("model.pooling=split: the distilled student is fitted to one F2 label (the teacher's or "
                        "the expert's total); distill with model.pooling=mean (model=tiny does)")
    it = cfg.iteration.index
    teacher_file = model_path(cfg.paths.models, it)
    if not teacher_file.is_file():
        raise UserError(f"no model for iteration {it}: {teacher_file} is missing (run `i2sl train iteration={it}`)")
    teacher, teacher_cfg, _ = load_checkpoint(teacher_file)
    flown = flown_filter(cfg)
    if teacher.layout.channel_filter != flown:  # the student flies this run's readings: channels 12..14 as the teacher's
        raise UserError(refuse_filter(teacher_file, teacher.layout.channel_filter, flown))
    if teacher.layout.floor_dbm != cfg.sensor.sensitivity_dbm:
        raise UserError(f"{teacher_file}: trained with sensor sensitivity {teacher.layout.floor_dbm} dBm, "
                        f"this run's sensor.sensitivity_dbm is {cfg.sensor.sensitivity_dbm}")
    data, followers = load_training_data(require_version(cfg.paths.datasets, cfg.collect.dataset, AGGREGATED, it))
    if teacher_cfg.name == "paper" and followers != cfg.swarm.followers:
        raise UserError(f"swarm.followers={cfg.swarm.followers}: the teacher is a model=paper network for {followers}")
    layout = FeatureLayout(encoding=cfg.model.angle_encoding, history=cfg.model.history, followers=followers,
                           floor_dbm=cfg.sensor.sensitivity_dbm, messages=teacher.layout.messages,
                           ekf=teacher.layout.ekf, relative_filter=teacher.layout.relative_filter)
    trainer = dataclasses.replace(cfg.trainer, max_epochs=cfg.distill.epochs)
    by_teacher = cfg.distill.teacher == "model"
    train = relabel(data, *teacher_labels(teacher, data)) if by_teacher else data
    result = train_model(train, cfg.model, trainer, layout, seed=cfg.seed)
    rounds = [{"round": 0, "rows": len(train), "val_mse_migration": result.val_mse_migration,
               "val_mse_reynolds": result.val_mse_reynolds, "epochs_run": len(result.epochs)}]
    if on_round is not None:
        on_round(0)
    world = world_from_config(cfg)
    expert = OracleController(cfg.flocking)
    meta = {"model": dict(cfg.model.__dict__), "layout": layout.to_dict(), "vmax_ms": cfg.flocking.vmax_ms}
    for r in range(1, cfg.distill.rounds + 1):
        student = OnboardController(OnboardNet(net_arrays(result.net), meta), cfg.flocking.vmax_ms, name="distilled")
        new, facts = _fly_round(cfg, world, expert, student, r)
        if by_teacher:
            new = relabel(new, *teacher_labels(teacher, new))
        train = concat(train, new)
        result = train_model(train, cfg.model, trainer, layout, seed=cfg.seed + r, init=result.net)
        rounds.append({"round": r, "rows": len(train), **facts, "val_mse_migration": result.val_mse_migration,
                       "val_mse_reynolds": result.val_mse_reynolds, "epochs_run": len(result.epochs)})
        if on_round is not None:
            on_round(r)
    out = small_model_path(cfg.paths.models, it)
    summary = {"iteration": it, "teacher": str(teacher_file), "labels": cfg.distill.teacher, "model": cfg.model.name,
               "hidden": cfg.model.hidden, "layers": cfg.model.layers, "activation": cfg.model.activation,
               "rounds": rounds, "wall_s": round(time.monotonic() - t0, 1)}
    save_checkpoint(out, result.net, cfg.model, {**summary, "followers": followers, "config": config})
    ctrl = export_net(controller_path(cfg.paths.models, it, small=True), result.net, cfg.model,
                      vmax_ms=cfg.flocking.vmax_ms, source={"checkpoint": str(out), "teacher": str(teacher_file),
                                                            "iteration": it})
    onboard = OnboardNet(net_arrays(result.net), meta)
    summary.update({"checkpoint": str(out), "controller": str(ctrl), "parameters": onboard.parameters(),
                    "flops_per_decision": onboard.flops(followers - 1)})
    distill_summary_path(cfg.paths.models, it).write_text(json.dumps(summary, indent=2))
    return summary
