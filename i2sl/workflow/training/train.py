"""`i2sl train iteration=i`: fit F1 and F2 on E after iteration i and save a checkpoint."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pyarrow as pa

from i2sl.config.schema import I2SLConfig
from i2sl.contracts.readings import channel_count
from i2sl.data.reading import open_version
from i2sl.data.schema import LABEL_REYNOLDS_SUM, SAMPLES, channels_of, followers_of
from i2sl.errors import UserError
from i2sl.workflow.collection.lineage import AGGREGATED, require_version

COLUMNS = ["iteration", "episode", "agent", "step", "leader_obs", "neighbor_obs", "label_migration", "label_reynolds"]


def _fixed(col: pa.ChunkedArray, width: int) -> np.ndarray:
    flat = pa.concat_arrays([c.flatten() for c in col.chunks]) if col.num_chunks else pa.array([], pa.float32())
    return flat.to_numpy(zero_copy_only=False).reshape(-1, width)


def load_training_data(path: Path, split: bool = False):  # noqa: ANN201 - returns policy.train.TrainingData
    """Read the samples of a dataset version into sorted numpy arrays (a TrainingData).

    ``split`` also reads ``label_reynolds_sum`` (schema 1.2), which ``model.pooling=split`` trains on.
    """
    from i2sl.policy.train import TrainingData
    from i2sl.policy.windows import sort_rows

    ds = open_version(path)
    columns = COLUMNS + ([LABEL_REYNOLDS_SUM] if split else [])
    if split and LABEL_REYNOLDS_SUM not in ds.columns(SAMPLES):
        raise UserError(f"{path}: model.pooling=split needs the {LABEL_REYNOLDS_SUM} column, which datasets "
                        "collected before schema 1.2 lack; re-collect, or train with model.pooling=mean")
    table = ds.read_table(SAMPLES, columns=columns)
    followers = followers_of(ds.schema(SAMPLES))
    c = channels_of(ds.schema(SAMPLES))
    if table.num_rows == 0:
        raise UserError(f"{path}: the samples table is empty")
    cols = {c: table.column(c) for c in columns}
    key = {c: cols[c].to_numpy() for c in ("iteration", "episode", "agent", "step")}
    order = sort_rows(key["iteration"], key["episode"], key["agent"], key["step"])
    k = followers - 1
    data = TrainingData(
        iteration=key["iteration"][order], episode=key["episode"][order], agent=key["agent"][order],
        step=key["step"][order],
        leader=_fixed(cols["leader_obs"], c)[order],
        neighbours=_fixed(cols["neighbor_obs"], c * k)[order].reshape(-1, k, c),
        label_migration=_fixed(cols["label_migration"], 3)[order],
        label_reynolds=_fixed(cols["label_reynolds"], 3)[order],
        label_reynolds_sum=_fixed(cols[LABEL_REYNOLDS_SUM], 3)[order] if split else None,
    )
    return data, followers


def run_train(cfg: I2SLConfig, config: dict, on_batch: Callable[[int, int, int], None] | None = None) -> dict:
    """Train the iteration's model and save ``models/iter<i>/model.safetensors`` (+ train.json)."""
    from i2sl.artefacts.layout import model_path, train_summary_path
    from i2sl.policy.checkpoint import load_checkpoint, save_checkpoint
    from i2sl.policy.features import FeatureLayout
    from i2sl.policy.train import train_model

    it = cfg.iteration.index
    path = require_version(cfg.paths.datasets, cfg.collect.dataset, AGGREGATED, it)
    data, followers = load_training_data(path, split=cfg.model.pooling == "split")
    layout = FeatureLayout(encoding=cfg.model.angle_encoding, history=cfg.model.history, followers=followers,
                           floor_dbm=cfg.sensor.sensitivity_dbm, messages=data.leader.shape[-1] > channel_count(False),
                           ekf=data.leader.shape[-1] > channel_count(True), relative_filter=cfg.sensor.relative_filter)
    init = None
    prev = model_path(cfg.paths.models, it - 1)
    if it >= 2 and cfg.iteration.init_from == "previous" and prev.is_file():
        net, prev_cfg, _ = load_checkpoint(prev)
        if prev_cfg == cfg.model and net.layout == layout:
            init = net
    result = train_model(data, cfg.model, cfg.trainer, layout, seed=cfg.seed, init=init, on_batch=on_batch)
    out = model_path(cfg.paths.models, it)
    summary = {"iteration": it, "model": cfg.model.name, "dataset": str(path), "dataset_version": path.name,
               "samples": len(data), "train_rows": result.train_rows, "val_rows": result.val_rows,
               "best_epoch": result.best_epoch, "best_epoch_f1": result.best_epoch_f1, "epochs_run": len(result.epochs), "val_loss": result.val_loss,
               "val_mse_migration": result.val_mse_migration, "val_mse_reynolds": result.val_mse_reynolds,
               "val_nmse_reynolds": result.val_nmse_reynolds, "warm_start": init is not None,
               "followers": followers}
    save_checkpoint(out, result.net, cfg.model, {**summary, "config": config})
    train_summary_path(cfg.paths.models, it).write_text(json.dumps({**summary, "epochs": result.epochs}, indent=2))
    from i2sl.workflow.training.il4mrc import fit_iteration_il4mrc

    return {**summary, "checkpoint": str(out), **(fit_iteration_il4mrc(cfg, path) if cfg.il4mrc.fit else {})}
