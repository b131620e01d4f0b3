"""Reference flights flown once: the oracle, the sensor-inverted baseline and Li et al.'s EKF do not
depend on the iteration, so their evaluation cells are cached across iterations (``evaluate.cache``).

A flight is a pure function of its cell config, the root seed and the code (every generator is
derived from the seed; see :mod:`i2sl.workflow.seeding`), so a cell flown by the same code on the
same config gives the same rows and the same recordings. The cache key is sha256 over exactly
what such a flight reads: the cell config without the learning side (iteration, β, model weights,
trainer, paths), the controller, the recording choices, and the package's source fingerprint;
with ``flocking.expert=custom`` also the source of the user's expert module (the oracle and the
inverted baseline fly it). ``controller=custom`` is never cached here (it is not in :data:`CACHED`);
a transfer cell that flies it keys on its module's source (``evaluate._fly_transfer``).
An entry is ``<cache>/<key>/``: ``rows.parquet`` and the cell directory's files (recordings,
figures), written under a temporary name and renamed, so a reader never sees half an entry.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import shutil
import uuid
from pathlib import Path

import pandas as pd

from i2sl.config.schema import I2SLConfig
from i2sl.targets import target_fingerprint

CACHED = ("oracle", "inverted", "ekf")  # controllers whose flights do not depend on the iteration
_LEARNING = ("iteration", "beta", "collect", "trainer", "paths", "report", "out", "overwrite", "format", "controller",
             "evaluate", "sweep")


def cell_key(ccfg: I2SLConfig, controller: str) -> str:
    """24 hex digits identifying a reference cell's flights (see the module docstring)."""
    from i2sl.workflow.collection.shards import code_fingerprint

    conf = dataclasses.asdict(ccfg)
    for k in _LEARNING:
        conf.pop(k, None)
    conf["model"] = {"history": ccfg.model.history}  # the inverted baseline averages H readings
    ev = ccfg.evaluate
    conf["recording"] = {"record": ev.record, "rrd": ev.rrd, "readings": ev.readings, "figures": ev.figures,
                         "max_bad_records": ev.max_bad_records,
                         "flights": ev.flights}
    user = (target_fingerprint("flocking.target", ccfg.flocking.target) if ccfg.flocking.expert == "custom"
            else None)
    blob = json.dumps({"cell": conf, "controller": controller, "code": code_fingerprint(), "user_expert": user},
                      sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:24]


def load(cache: Path, key: str, cell_dir: Path) -> pd.DataFrame | None:
    """The cached rows of ``key`` with its files copied into ``cell_dir``, or None on a miss."""
    entry = Path(cache) / key
    if not (entry / "rows.parquet").is_file():
        return None
    cell_dir.mkdir(parents=True, exist_ok=True)
    for f in (entry / "files").rglob("*"):
        if f.is_file():
            dst = cell_dir / f.relative_to(entry / "files")
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(f, dst)
    return pd.read_parquet(entry / "rows.parquet")


def store(cache: Path, key: str, rows: pd.DataFrame, cell_dir: Path) -> None:
    """Save a freshly flown reference cell (atomic; a concurrent writer of the same key is harmless)."""
    cache = Path(cache)
    cache.mkdir(parents=True, exist_ok=True)
    tmp = cache / f".tmp-{key}-{uuid.uuid4().hex[:8]}"
    shutil.copytree(cell_dir, tmp / "files")
    rows.to_parquet(tmp / "rows.parquet", index=False)
    try:
        os.rename(tmp, cache / key)
    except OSError:  # already there (another process stored the same flights): keep that one
        shutil.rmtree(tmp, ignore_errors=True)
