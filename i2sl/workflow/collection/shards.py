"""Collection shards: one iteration's episodes split by seed into independent, resumable pieces.

Shard ``s`` of ``S`` flies episodes ``[s E / S, (s + 1) E / S)`` in batches of ``iteration.worlds``;
batch ``b`` draws from ``derive_rng(seed, "collect", i, s, b)``, so a shard's rows (and, with the
fixed parquet settings, its bytes) depend only on the config, the seed and ``s``, never on which
other shards ran, where, or how many at once.

This module flies a shard and says what its data depends on. Where shards wait, how they are
published, locked and assembled into one version is the data layer's job
(:mod:`i2sl.data.staging`): a shard is flown inside :meth:`~i2sl.data.staging.Staging.write_shard`.
The staging key hashes everything that determines the data (:func:`key_material`: the config
without output paths and scheduling knobs, the seed, the iteration, the learner's checkpoint
bytes, schema and library versions, the package's source code).
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import pyarrow as pa

from i2sl.config.schema import I2SLConfig
from i2sl.contracts.controllers import ReadingsController
from i2sl.data.manifest import file_sha256
from i2sl.data.schema import FLIGHT, SAMPLES, SCHEMA_VERSION, flight_batch, samples_batch
from i2sl.data.staging import Staging, material_key, staging_lock
from i2sl.flocking.controllers import OracleController
from i2sl.rollout.collect import Chunk, collect_batch
from i2sl.rollout.dagger import DaggerPolicy
from i2sl.rollout.world import World
from i2sl.targets import target_fingerprint
from i2sl.workflow.build import make_controller, world_from_config
from i2sl.workflow.seeding import derive_rng

__all__ = ["EXECUTED", "ShardTools", "collect_shard", "code_fingerprint", "key_material", "open_staging",
           "record_episodes", "shard_job", "shard_ranges", "shard_staging", "staging_key", "staging_lock"]

EXECUTED = ("expert", "learner", "hold", "blend")
# keys that change where outputs go or how shards are scheduled, never the rows
_NOT_DATA = ("out", "overwrite", "format", "paths", "evaluate", "report", "sweep")
_NOT_DATA_COLLECT = ("jobs", "rrd_episodes", "shard")


def shard_ranges(episodes: int, shards: int) -> list[tuple[int, int]]:
    """``[first, last)`` episode ids of every shard (contiguous, sizes differ by at most one)."""
    edges = [s * episodes // shards for s in range(shards + 1)]
    return list(zip(edges[:-1], edges[1:], strict=True))


@lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """sha256 over the i2sl package's source files (path and bytes), edits included.

    Part of the staging key, so shards flown by different code (a commit, or an uncommitted edit,
    between a kill and its resume) are never mixed into one version.
    """
    package = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        h.update(f"{path.relative_to(package).as_posix()}\n".encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def key_material(cfg: I2SLConfig) -> dict:
    """Everything that determines a collection's bytes (what the staging key hashes)."""
    from i2sl.artefacts.layout import model_path  # path only, no torch

    conf = dataclasses.asdict(cfg)
    for k in _NOT_DATA:
        conf.pop(k, None)
    for k in _NOT_DATA_COLLECT:
        conf["collect"].pop(k, None)
    it = cfg.iteration.index
    model = model_path(cfg.paths.models, it - 1)
    user = {"user_expert_sha256": target_fingerprint("flocking.target", cfg.flocking.target)
            } if cfg.flocking.expert == "custom" else {}  # the user's expert module's source
    return {**user, "config": conf, "seed": cfg.seed, "iteration": it,
            "learner_sha256": file_sha256(model) if it >= 2 and model.is_file() else None,
            "schema_version": SCHEMA_VERSION, "pyarrow": pa.__version__, "numpy": np.__version__,
            "code_sha256": code_fingerprint()}


def staging_key(cfg: I2SLConfig) -> str:
    """16 hex digits of sha256 over :func:`key_material` (canonical JSON)."""
    return material_key(key_material(cfg))


def shard_staging(cfg: I2SLConfig, key: str) -> Staging:
    """The opened staging area of this collection (created with its ``_key.json`` if needed)."""
    return Staging.of(cfg.paths.datasets, cfg.collect.dataset, key, cfg.collect.shards).open(key_material(cfg))


def open_staging(cfg: I2SLConfig, key: str) -> Path:
    """The directory of :func:`shard_staging`."""
    return shard_staging(cfg, key).path


@dataclass
class ShardTools:
    """What flying a shard needs: the world, the expert and (iteration >= 2) the learner."""

    world: World
    expert: OracleController
    learner: ReadingsController | None

    @classmethod
    def build(cls, cfg: I2SLConfig) -> ShardTools:
        """Build them from the config (loads and checks the learner of iteration i - 1)."""
        it = cfg.iteration.index
        world = world_from_config(cfg)
        learner = make_controller(cfg, world, "learned", iteration=it - 1) if it >= 2 else None
        return cls(world=world, expert=OracleController(cfg.flocking), learner=learner)


def collect_shard(cfg: I2SLConfig, shard: int, staging: Path, key: str, *, tools: ShardTools | None = None,
                  rrd_dir: Path | None = None, on_episodes: Callable[[int], None] | None = None) -> dict:
    """Fly shard ``shard`` and publish it as ``staging/shard-<s>`` (complete, or nothing).

    Args:
        cfg: validated collection config.
        shard: shard index in ``[0, collect.shards)``.
        staging: the collection's staging dir (opened: see :func:`shard_staging`).
        key: its staging key (recorded in the marker).
        tools: world and controllers (built from ``cfg`` if None, e.g. in a worker process).
        rrd_dir: shard 0 records its first ``collect.rrd_episodes`` episodes here (None: none).
        on_episodes: called with the number of episodes finished by each batch.

    Returns:
        the shard's done marker (``_done.json``: episodes, executed counts, part files).
    """
    width = max(cfg.collect.sizes(cfg.swarm.followers))  # neighbor_obs holds width - 1 readings
    f = cfg.collect.shard_followers(shard, cfg.swarm.followers)
    if f != cfg.swarm.followers:  # mixed sizes (collect.followers): this shard's own world and learner
        cfg = dataclasses.replace(cfg, swarm=dataclasses.replace(cfg.swarm, followers=f))
        tools = None
    with Staging(staging, key, cfg.collect.shards).write_shard(shard) as out:
        tools = tools or ShardTools.build(cfg)
        it = cfg.iteration.index
        beta = cfg.beta.beta(it)
        first, last = shard_ranges(cfg.iteration.episodes, cfg.collect.shards)[shard]
        per_batch = max(1, min(cfg.iteration.worlds, last - first))
        window_steps = max(1, int(round(cfg.beta.window_s * cfg.sim.control_hz)))
        history = tools.learner.history if tools.learner is not None else cfg.model.history
        controller = "dagger" if tools.learner is not None else "oracle"
        counts = np.zeros(4, dtype=np.int64)

        def write(chunk: Chunk) -> None:
            s = chunk.samples
            counts[:] += np.bincount(s["executed_by"], minlength=4)[:4]
            if width > f:  # a smaller swarm of a mixed collection: the missing neighbours are lost readings
                s = dict(s, neighbor_obs=pad_neighbours(s["neighbor_obs"], width - 1, cfg.sensor.sensitivity_dbm,
                                                           s["leader_obs"].shape[-1]))
            fl = chunk.flight
            flight = flight_batch(iteration=it, episode=fl["episode"], step=fl["step"], t=fl["t"], agent=fl["agent"],
                                  pos=fl["pos"], vel=fl["vel"], cmd=fl["cmd"], controller=controller)
            # the two tables are separate files: the flight table encodes on a lane of its own beside the
            # samples (parquet releases the GIL), each table still written in chunk order, so every file
            # holds the same bytes; the first chunk is written in order, so the tables open in order
            started = SAMPLES in out.parts.sinks
            beside = lane.submit(out.write, FLIGHT, flight) if started else None
            out.write(SAMPLES, samples_batch(width, iteration=it, **s, beta=beta))
            if beside is None:
                out.write(FLIGHT, flight)
            else:
                beside.result()

        # the lane is shut down however the loop ends (a failed chunk included: no idle writer thread left)
        with ThreadPoolExecutor(1, thread_name_prefix="i2sl-flight-writer") as lane:
            for b, start in enumerate(range(first, last, per_batch)):
                ids = np.arange(start, min(start + per_batch, last))
                rng = derive_rng(cfg.seed, "collect", it, shard, b)
                policy = DaggerPolicy(tools.expert, tools.learner, beta, cfg.beta.mode, window_steps, len(ids), f, rng)
                if tools.learner is not None:
                    tools.learner.reset(len(ids))
                keep = min(cfg.collect.rrd_episodes, len(ids)) if (rrd_dir is not None and shard == 0 and b == 0) else 0
                kept = collect_batch(tools.world, policy, ids, rng, history=history,
                                     max_duration_s=cfg.experiment.max_duration_s, chunk_steps=cfg.collect.chunk_steps,
                                     on_chunk=write, keep=keep, reuse_columns=True)  # write keeps no chunk
                if keep:
                    assert rrd_dir is not None
                    record_episodes(rrd_dir, kept, ids[:keep], it, cfg.seed)
                if on_episodes is not None:
                    on_episodes(len(ids))
        out.record(episodes=[first, last], executed=counts.tolist())
    assert out.done is not None
    return out.done


def pad_neighbours(obs: np.ndarray, k: int, floor_dbm: float, channels: int = 4) -> np.ndarray:
    """(R, k*C) readings: ``obs`` (R, K*C), K <= k, followed by k - K lost readings [floor_dbm, 0, ...].

    A lost reading (valid = 0) is what the set model masks out of its pooling, so a padded row
    means exactly the K received neighbours of its own swarm.
    """
    rows, c = obs.shape[0], channels
    pad = np.zeros((rows, k - obs.shape[1] // c, c), dtype=obs.dtype)
    pad[..., 0] = floor_dbm
    return np.concatenate([obs.reshape(rows, -1, c), pad], axis=1).reshape(rows, k * c)


_WATCHED: list[int] = []  # the parent pid a worker process already watches


def _exit_with_parent(parent: int) -> None:
    """In a worker process: exit at once when the process that started it dies (e.g. SIGKILL).

    Orphaned loky workers would otherwise finish every shard already queued to them, using
    the CPU for a collection nobody waits for. Their half-written shard dirs are removed by the
    next run (:meth:`i2sl.data.staging.Staging.clean_dead_writers`).

    Args:
        parent: the pid of the collecting process, sent with the job. A worker that starts its
            first job after that process died (it was still starting up) has been re-parented
            already: it exits before flying anything, instead of watching its new parent.
    """
    if os.getppid() != parent:
        os._exit(1)
    if _WATCHED == [parent]:
        return
    _WATCHED[:] = [parent]

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.2)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="i2sl-exit-with-parent").start()


def shard_job(cfg: I2SLConfig, shard: int, staging: Path, key: str, rrd_dir: Path | None, parent: int) -> dict:
    """:func:`collect_shard` in a joblib worker process: builds its own tools, dies with ``parent``."""
    _exit_with_parent(parent)
    return collect_shard(cfg, shard, staging, key, rrd_dir=rrd_dir)


def record_episodes(rrd_dir: Path, kept: list, ids: np.ndarray, iteration: int, seed: int) -> None:
    """Write the kept episodes of a batch as .rrd recordings."""
    from i2sl.record import write_flight_rrd
    from i2sl.rollout.log import FlightLog

    log = FlightLog.from_records(kept, controller="dagger", seeds=ids.astype(np.int64),
                                 takeoff_s=np.zeros(len(ids)), end_reason=np.array(["-"] * len(ids)))
    rrd_dir.mkdir(parents=True, exist_ok=True)
    for e, ep in enumerate(ids):
        write_flight_rrd(rrd_dir / f"iter{iteration}_episode_{int(ep):04d}.rrd", log, e,
                         title=f"collect iteration {iteration} episode {int(ep)} (seed {seed})")
