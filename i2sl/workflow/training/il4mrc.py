"""Fit the IL4MRC baseline on the aggregate E after iteration i (called by ``i2sl train``; numpy only)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from i2sl.artefacts.layout import il4mrc_path
from i2sl.control.il4mrc import ACTIONS, discretise, features, fit_il4mrc, save_il4mrc
from i2sl.data.reading import open_version
from i2sl.data.schema import OBS_CHANNELS, SAMPLES, channels_of, followers_of
from i2sl.errors import UserError
from i2sl.policy.windows import sort_rows, split_by_episode, window_index
from i2sl.sensors.radios import radio_model
from i2sl.workflow.seeding import derive_rng

if TYPE_CHECKING:  # the annotation only: the schema's controller registry reaches torch's builder
    from i2sl.config.schema import I2SLConfig

COLUMNS = ["iteration", "episode", "agent", "step", "leader_obs", "neighbor_obs", "label_command"]
VAL_ROWS = 5000  # held-out rows whose vote is scored (a cap keeps the score cheap)


def _fixed(table, name: str, width: int) -> np.ndarray:  # noqa: ANN001 - pyarrow table
    col = table.column(name).combine_chunks()
    return col.flatten().to_numpy(zero_copy_only=False).reshape(-1, width)


def radio_rows(table, followers: int, channels: int, order: np.ndarray) -> np.ndarray:  # noqa: ANN001 - pyarrow
    """(R, F, 4) each sample's 4 radio channels, leader first as in flight, rows in ``order``.

    ``channels`` is the samples' width per reading (:func:`i2sl.data.schema.channels_of`); the
    message and own-state channels after the radio ones are dropped (IL4MRC reads RSS only).
    """
    lead = _fixed(table, "leader_obs", channels)[order, :OBS_CHANNELS]  # (R, 4)
    nb = _fixed(table, "neighbor_obs", channels * (followers - 1))[order]
    nb = nb.reshape(-1, followers - 1, channels)[..., :OBS_CHANNELS]  # (R, F-1, 4)
    return np.concatenate([lead[:, None, :], nb], axis=1)


def fit_iteration_il4mrc(cfg: I2SLConfig, path: Path) -> dict:
    """Fit IL4MRC on the dataset version ``path`` and save ``models/iter<i>/il4mrc.npz``.

    Rows of a held-out ``il4mrc.val_fraction`` of the episodes are never references; up to
    5000 of them score the vote against the expert's discretised command.
    """
    ds = open_version(path)
    table = ds.read_table(SAMPLES, columns=COLUMNS)
    f = followers_of(ds.schema(SAMPLES))
    c = channels_of(ds.schema(SAMPLES))  # 4, or more with the message channels: IL4MRC reads the 4 radio ones
    if table.num_rows == 0:
        raise UserError(f"{path}: the samples table is empty")
    key = {c: table.column(c).to_numpy() for c in ("iteration", "episode", "agent", "step")}
    order = sort_rows(key["iteration"], key["episode"], key["agent"], key["step"])
    key = {c: v[order] for c, v in key.items()}
    rows = radio_rows(table, f, c, order)  # (R, F, 4)
    command = _fixed(table, "label_command", 3)[order]  # (R, 3) [m/s]
    del table
    icfg = cfg.il4mrc
    win = window_index(key["iteration"], key["episode"], key["agent"], key["step"], icfg.states)  # (R, S)
    rng = derive_rng(cfg.seed, "il4mrc", cfg.iteration.index)
    val = (split_by_episode(key["iteration"], key["episode"], icfg.val_fraction, rng)
           if icfg.val_fraction > 0 else np.zeros(len(rows), dtype=bool))
    train = np.flatnonzero(~val)
    radio = radio_model(cfg.sensor)
    meta = {"iteration": cfg.iteration.index, "dataset": str(path), "dataset_version": path.name,
            "hold_below_ms": icfg.hold_below_ms, "val_fraction": icfg.val_fraction, "seed": cfg.seed,
            "sensor": cfg.sensor.profile}
    model = fit_il4mrc(rows, command[train], icfg, radio, rng, window=win[train], meta=meta)
    accuracy = None
    held = np.flatnonzero(val)
    if len(held):
        held = np.sort(rng.choice(held, size=min(VAL_ROWS, len(held)), replace=False))
        pred = model.predict(features(rows[win[held]], radio, model.lost_m))
        accuracy = float(np.mean(pred == discretise(command[held], icfg.hold_below_ms)))
        rmse = float(np.sqrt(np.mean(np.sum((ACTIONS[pred] * icfg.speed_ms - command[held]) ** 2, axis=1))))
        model.meta.update(val_rows=int(len(held)), val_accuracy=accuracy, val_rmse_ms=rmse)
    out = save_il4mrc(il4mrc_path(cfg.paths.models, cfg.iteration.index), model)
    return {"il4mrc": str(out), "il4mrc_refs": int(len(model.refs)), "il4mrc_val_accuracy": accuracy,
            "il4mrc_label_counts": model.meta["label_counts"]}
