"""`i2sl collect iteration=i`: DAgger collection into a new dataset version (paper §3.2, eq. 6-7).

The episodes are flown as ``collect.shards`` seed shards (:mod:`i2sl.workflow.shards`), up to
``collect.jobs`` at a time in local worker processes (joblib, loky backend), or one per cluster
job through :mod:`i2sl.cli.hydra_entry`. Finished shards wait in an invisible staging area; once
all are there they are adopted into one version. A collection killed at any moment leaves no
visible version; ``resume=True`` flies only the missing shards and gives the same content hash
as an uninterrupted run.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from i2sl.config.schema import I2SLConfig
from i2sl.data.manifest import load_manifest
from i2sl.data.versions import clean_temp
from i2sl.errors import ConfigError, UserError
from i2sl.workflow.lineage import COLLECTED
from i2sl.workflow.shards import (
    EXECUTED,
    ShardTools,
    assemble,
    clean_dead_writers,
    collect_shard,
    committed_version,
    discard_staging,
    finished_shards,
    open_staging,
    shard_job,
    shard_ranges,
    staging_dir,
    staging_key,
    staging_lock,
)


def check_collect_inputs(cfg: I2SLConfig) -> None:
    """Refuse before anything runs: a missing learner, more shards than episodes, beta < 1 at i = 1."""
    from i2sl.policy.paths import model_path  # no torch import: path only

    it = cfg.iteration.index
    if it >= 2 and not model_path(cfg.paths.models, it - 1).is_file():
        raise UserError(f"iteration={it} needs the model of iteration {it - 1}: "
                        f"{model_path(cfg.paths.models, it - 1)} is missing (run `i2sl train iteration={it - 1}`)")
    if cfg.collect.shards > cfg.iteration.episodes:
        raise ConfigError(f"collect.shards={cfg.collect.shards}: must be <= iteration.episodes="
                          f"{cfg.iteration.episodes} (every shard flies at least one episode)")
    if it == 1 and cfg.beta.beta(it) < 1.0:
        raise ConfigError(f"beta.value={cfg.beta.value}: iteration 1 has no learner to mix with, "
                          "so its beta must be 1 (use beta=exponential or beta=linear)")


def run_collect(cfg: I2SLConfig, config: dict, rrd_dir: Path | None, code_revision: str,
                on_progress: Callable[[int], None] | None = None, *, resume: bool = False,
                assemble_only: bool = False) -> dict:
    """Collect ``iteration.episodes`` episodes of iteration i under pi_i and commit a version of E_i.

    Args:
        cfg: validated config (experiment=collect is applied by the command).
        config: the resolved config as a plain dict (stored in the manifest).
        rrd_dir: where shard 0 records its first ``collect.rrd_episodes`` episodes (None: nowhere).
        code_revision: code revision for the manifest.
        on_progress: called with the number of finished episodes.
        resume: keep the finished shards of an interrupted collection with the same config and
            fly only the others (without it, finished shards are refused, never silently reused).
        assemble_only: fly nothing; commit the shards that cluster jobs left in the staging area
            (a missing shard is an error).

    Returns:
        facts about the collection: dataset, version, rows, beta, episodes, executed shares.
    """
    check_collect_inputs(cfg)
    shards = cfg.collect.shards
    tools = None if assemble_only else ShardTools.build(cfg)  # checks the learner before writing
    key = staging_key(cfg)
    staging = staging_dir(cfg, key)
    dataset_dir = staging.parent
    existed = staging.exists()
    done = finished_shards(staging, shards, key)
    resume = resume or assemble_only
    old = committed_version(dataset_dir, key) if len(done) == shards else None
    if old is not None:  # killed after its commit, before clean-up: the data is in that version
        discard_staging(staging)
        if resume:
            return _summary(cfg, old.name, done, resumed=shards)
        existed, done = False, {}
    if done and not resume:
        raise UserError(f"{staging}: {len(done)} of {shards} shard(s) of an interrupted collection with "
                        "this config are finished; add --resume to continue it (same data as an "
                        "uninterrupted run), or remove that directory to start over")
    if assemble_only and len(done) < shards:
        missing = [s for s in range(shards) if s not in done]
        raise UserError(f"{staging}: shard(s) {missing} of {shards} are not finished (run them with "
                        "`python -m i2sl.cli.hydra_entry collect.shard=<s> ...`, or fly them here "
                        "with `i2sl collect ... --resume`)")
    resumed = len(done)
    new_dirs = [d for d in (dataset_dir, dataset_dir.parent) if not d.exists()]
    staging = open_staging(cfg, key)
    try:
        with staging_lock(staging):
            clean_dead_writers(staging)  # shards and versions whose writer was killed
            clean_temp(cfg.paths.datasets, cfg.collect.dataset)
            done = finished_shards(staging, shards, key)
            _fly_missing(cfg, staging, key, done, tools, rrd_dir, on_progress)
            extra = {"kind": COLLECTED, "iteration": cfg.iteration.index, "beta": cfg.beta.beta(cfg.iteration.index),
                     "mode": cfg.beta.mode, "episodes": cfg.iteration.episodes, "shards": shards,
                     "staging_key": key}
            version = assemble(cfg, staging, done, config=config, code_revision=code_revision, extra=extra)
    except UserError:
        if not existed and not finished_shards(staging, shards, key):
            discard_staging(staging)  # a user mistake leaves nothing behind
            for d in new_dirs:
                if d.is_dir() and not any(d.iterdir()):
                    d.rmdir()
        raise
    except KeyboardInterrupt as exc:
        if finished_shards(staging, shards, key):
            exc.add_note(f"finished shards are kept in {staging}: rerun with --resume to continue")
        raise
    discard_staging(staging)
    return _summary(cfg, version, done, resumed)


def _fly_missing(cfg: I2SLConfig, staging: Path, key: str, done: dict[int, dict], tools: ShardTools | None,
                 rrd_dir: Path | None, on_progress: Callable[[int], None] | None) -> None:
    """Fly every shard not in ``done`` (adding it there), in worker processes if ``collect.jobs`` > 1."""
    ranges = shard_ranges(cfg.iteration.episodes, cfg.collect.shards)
    todo = [s for s in range(cfg.collect.shards) if s not in done]
    finished = sum(ranges[s][1] - ranges[s][0] for s in done)
    if on_progress is not None:
        on_progress(finished)
    if not todo:
        return
    jobs = min(cfg.collect.jobs, len(todo))
    if jobs == 1:
        assert tools is not None

        def step(n: int) -> None:
            nonlocal finished
            finished += n
            if on_progress is not None:
                on_progress(finished)

        for s in todo:
            done[s] = collect_shard(cfg, s, staging, key, tools=tools, rrd_dir=rrd_dir if s == 0 else None,
                                    on_episodes=step)
        return
    from joblib import Parallel, delayed

    # loky: fresh worker processes (no fork of a process holding torch threads); each builds
    # its own world and learner, and joblib caps each worker's BLAS/OpenMP threads.
    parallel = Parallel(n_jobs=jobs, backend="loky", return_as="generator_unordered")
    for d in parallel(delayed(shard_job)(cfg, s, staging, key, rrd_dir if s == 0 else None) for s in todo):
        done[d["shard"]] = d
        finished += d["episodes"][1] - d["episodes"][0]
        if on_progress is not None:
            on_progress(finished)


def _summary(cfg: I2SLConfig, version: str, done: dict[int, dict], resumed: int) -> dict:
    counts = [sum(d["executed"][k] for d in done.values()) for k in range(len(EXECUTED))]
    total = sum(counts)
    name = cfg.collect.dataset
    f = cfg.swarm.followers
    path = Path(cfg.paths.datasets) / name / version
    return {"dataset": name, "version": version, "path": str(path),
            "content_hash": load_manifest(path)["content_hash"], "seed": cfg.seed,
            "iteration": cfg.iteration.index, "beta": cfg.beta.beta(cfg.iteration.index), "mode": cfg.beta.mode,
            "episodes": cfg.iteration.episodes, "samples": total, "shards": cfg.collect.shards,
            "resumed_shards": resumed, "flight_hours": total / f / cfg.sim.control_hz / 3600.0,
            "executed_share": {k: (c / total if total else 0.0) for k, c in zip(EXECUTED, counts, strict=True)}}
