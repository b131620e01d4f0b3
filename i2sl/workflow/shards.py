"""Collection shards: one iteration's episodes split by seed into independent, resumable pieces.

Shard ``s`` of ``S`` flies episodes ``[s E / S, (s + 1) E / S)`` in batches of ``iteration.worlds``;
batch ``b`` draws from ``derive_rng(seed, "collect", i, s, b)``, so a shard's rows (and, with the
fixed parquet settings, its bytes) depend only on the config, the seed and ``s``, never on which
other shards ran, where, or how many at once.

Shards of one collection meet in a staging area that no reader ever lists::

    <datasets>/<name>/.staging-<key>/_key.json           what <key> was computed from
    <datasets>/<name>/.staging-<key>/.lock               held by a local `i2sl collect` while it runs
    <datasets>/<name>/.staging-<key>/shard-0003/         finished: samples/, flight/, _done.json
    <datasets>/<name>/.staging-<key>/.tmp-shard-0003-*/  being written (removed if its writer died)

``<key>`` hashes everything that determines the data (the config without output paths and
scheduling knobs, the seed, the iteration, the learner's checkpoint bytes, schema and library
versions, the package's source code). A shard is written under a temporary name, its ``_done.json`` (file list with rows,
bytes, sha256) is written last, and the directory is renamed to ``shard-<s>``: a shard is either
complete or absent. :func:`assemble` then adopts every shard's parts, in shard order, into one
:class:`~i2sl.data.versions.VersionWriter`, so the content hash depends only on the shard layout.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import shutil
import socket
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import pyarrow as pa

from i2sl.config.schema import I2SLConfig
from i2sl.control.interface import ReadingsController
from i2sl.data.manifest import file_sha256, fsync_dir, load_manifest, version_dirs
from i2sl.data.parts import PartWriter
from i2sl.data.schema import FLIGHT, SAMPLES, SCHEMA_VERSION, flight_batch, samples_batch
from i2sl.data.versions import VersionWriter, writer_gone
from i2sl.errors import UserError
from i2sl.flocking.controllers import OracleController
from i2sl.rollout.collect import Chunk, collect_batch
from i2sl.rollout.dagger import DaggerPolicy
from i2sl.rollout.world import World
from i2sl.workflow.build import make_controller, world_from_config
from i2sl.workflow.seeding import derive_rng

STAGING_PREFIX = ".staging-"
DONE = "_done.json"
KEY_FILE = "_key.json"
LOCK = ".lock"
WRITER = "_writer.json"
EXECUTED = ("expert", "learner", "hold", "blend")
# keys that change where outputs go or how shards are scheduled, never the rows
_NOT_DATA = ("out", "paths", "evaluate", "report")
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
    from i2sl.policy.paths import model_path  # path only, no torch

    conf = dataclasses.asdict(cfg)
    for k in _NOT_DATA:
        conf.pop(k, None)
    for k in _NOT_DATA_COLLECT:
        conf["collect"].pop(k, None)
    it = cfg.iteration.index
    model = model_path(cfg.paths.models, it - 1)
    return {"config": conf, "seed": cfg.seed, "iteration": it,
            "learner_sha256": file_sha256(model) if it >= 2 and model.is_file() else None,
            "schema_version": SCHEMA_VERSION, "pyarrow": pa.__version__, "numpy": np.__version__,
            "code_sha256": code_fingerprint()}


def staging_key(cfg: I2SLConfig) -> str:
    """16 hex digits of sha256 over :func:`key_material` (canonical JSON)."""
    text = json.dumps(key_material(cfg), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def staging_dir(cfg: I2SLConfig, key: str | None = None) -> Path:
    """``<datasets>/<name>/.staging-<key>`` of this collection."""
    return Path(cfg.paths.datasets) / cfg.collect.dataset / f"{STAGING_PREFIX}{key or staging_key(cfg)}"


def open_staging(cfg: I2SLConfig, key: str) -> Path:
    """Create the staging dir (and its ``_key.json``) if needed; its path."""
    path = staging_dir(cfg, key)
    path.mkdir(parents=True, exist_ok=True)
    if not (path / KEY_FILE).is_file():
        _write_json(path / KEY_FILE, {"key": key, "shards": cfg.collect.shards, **key_material(cfg)})
    return path


@contextmanager
def staging_lock(staging: Path) -> Iterator[None]:
    """Hold the staging dir's lock (one local `i2sl collect` per collection at a time)."""
    import fcntl

    with open(staging / LOCK, "a") as f:
        try:
            fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise UserError(f"{staging}: another `i2sl collect` with this config is running; "
                            "wait for it to finish or stop it") from None
        try:
            yield
        finally:
            fcntl.flock(f.fileno(), fcntl.LOCK_UN)


def _write_json(path: Path, data: dict) -> None:
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(data, f, indent=1, sort_keys=True)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def shard_name(shard: int) -> str:
    """Directory name of a finished shard."""
    return f"shard-{shard:04d}"


def read_done(staging: Path, shard: int, key: str) -> dict | None:
    """The ``_done.json`` of a finished shard, or None if it is absent or unusable."""
    path = staging / shard_name(shard)
    try:
        done = json.loads((path / DONE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(done, dict) or done.get("shard") != shard or done.get("key") != key:
        return None
    for entries in done.get("tables", {}).values():
        for e in entries:
            p = path / e["path"]
            if not p.is_file() or p.stat().st_size != e["bytes"]:
                return None
    return done


def finished_shards(staging: Path, shards: int, key: str) -> dict[int, dict]:
    """``{shard: done marker}`` of every complete shard in ``staging``."""
    if not staging.is_dir():
        return {}
    found = {s: read_done(staging, s, key) for s in range(shards)}
    return {s: d for s, d in found.items() if d is not None}


def clean_dead_writers(staging: Path) -> None:
    """Remove temporary shard dirs whose writer process is gone (killed) on this host."""
    for tmp in staging.glob(".tmp-shard-*"):
        if writer_gone(tmp):
            shutil.rmtree(tmp, ignore_errors=True)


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
        staging: the collection's staging dir (see :func:`open_staging`).
        key: its staging key (recorded in the marker).
        tools: world and controllers (built from ``cfg`` if None, e.g. in a worker process).
        rrd_dir: shard 0 records its first ``collect.rrd_episodes`` episodes here (None: none).
        on_episodes: called with the number of episodes finished by each batch.

    Returns:
        the shard's ``_done.json`` content.
    """
    t0 = time.monotonic()
    tools = tools or ShardTools.build(cfg)
    it, f = cfg.iteration.index, cfg.swarm.followers
    beta = cfg.beta.beta(it)
    first, last = shard_ranges(cfg.iteration.episodes, cfg.collect.shards)[shard]
    per_batch = max(1, min(cfg.iteration.worlds, last - first))
    window_steps = max(1, int(round(cfg.beta.window_s * cfg.sim.control_hz)))
    history = tools.learner.history if tools.learner is not None else cfg.model.history
    controller = "dagger" if tools.learner is not None else "oracle"
    counts = np.zeros(4, dtype=np.int64)
    tmp = staging / f".tmp-{shard_name(shard)}-{uuid.uuid4().hex[:8]}"
    tmp.mkdir()
    (tmp / WRITER).write_text(json.dumps({"pid": os.getpid(), "host": socket.gethostname(),
                                          "started_at": time.time()}))
    parts = PartWriter(tmp)
    try:
        def write(chunk: Chunk) -> None:
            s = chunk.samples
            counts[:] += np.bincount(s["executed_by"], minlength=4)[:4]
            parts.write(SAMPLES, samples_batch(f, iteration=it, **s, beta=beta))
            fl = chunk.flight
            parts.write(FLIGHT, flight_batch(iteration=it, episode=fl["episode"], step=fl["step"], t=fl["t"], agent=fl["agent"],
                                             pos=fl["pos"], vel=fl["vel"], cmd=fl["cmd"], controller=controller))

        for b, start in enumerate(range(first, last, per_batch)):
            ids = np.arange(start, min(start + per_batch, last))
            rng = derive_rng(cfg.seed, "collect", it, shard, b)
            policy = DaggerPolicy(tools.expert, tools.learner, beta, cfg.beta.mode, window_steps, len(ids), f, rng)
            if tools.learner is not None:
                tools.learner.reset(len(ids))
            keep = min(cfg.collect.rrd_episodes, len(ids)) if (rrd_dir is not None and shard == 0 and b == 0) else 0
            kept = collect_batch(tools.world, policy, ids, rng, history=history,
                                 max_duration_s=cfg.experiment.max_duration_s, chunk_steps=cfg.collect.chunk_steps,
                                 on_chunk=write, keep=keep)
            if keep:
                assert rrd_dir is not None
                record_episodes(rrd_dir, kept, ids[:keep], it, cfg.seed)
            if on_episodes is not None:
                on_episodes(len(ids))
        tables = parts.close()
        done = {"key": key, "shard": shard, "shards": cfg.collect.shards, "episodes": [first, last],
                "executed": counts.tolist(), "host": socket.gethostname(), "pid": os.getpid(),
                "wall_s": round(time.monotonic() - t0, 3),
                "tables": {t: [{k: e[k] for k in ("path", "rows", "bytes", "sha256")} for e in info["files"]]
                           for t, info in tables.items()}}
        (tmp / WRITER).unlink()
        _write_json(tmp / DONE, done)  # the marker is the last thing written
        fsync_dir(tmp)
        try:
            os.rename(tmp, staging / shard_name(shard))
        except OSError:  # another job finished the same shard first: same bytes, keep theirs
            shutil.rmtree(tmp, ignore_errors=True)
            if read_done(staging, shard, key) is None:
                raise
        fsync_dir(staging)
        return done
    except BaseException:
        parts.abort()
        shutil.rmtree(tmp, ignore_errors=True)
        raise


_WATCHED: list[int] = []  # the parent pid a worker process already watches


def _exit_with_parent() -> None:
    """In a worker process: exit at once when the process that started it dies (e.g. SIGKILL).

    Orphaned loky workers would otherwise finish every shard already queued to them, using
    the CPU for a collection nobody waits for. Their half-written shard dirs are removed by the
    next run (:func:`clean_dead_writers`).
    """
    parent = os.getppid()
    if _WATCHED == [parent]:
        return
    _WATCHED[:] = [parent]

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.2)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="i2sl-exit-with-parent").start()


def shard_job(cfg: I2SLConfig, shard: int, staging: Path, key: str, rrd_dir: Path | None) -> dict:
    """:func:`collect_shard` in a joblib worker process: builds its own tools, dies with its parent."""
    _exit_with_parent()
    return collect_shard(cfg, shard, staging, key, rrd_dir=rrd_dir)


def committed_version(dataset_dir: Path, key: str) -> Path | None:
    """A committed version already assembled from the staging area ``key``, if any."""
    for _, _, path in reversed(version_dirs(dataset_dir)):
        try:
            if load_manifest(path).get("extra", {}).get("staging_key") == key:
                return path
        except UserError:
            continue
    return None


def assemble(cfg: I2SLConfig, staging: Path, done: dict[int, dict], *, config: dict, code_revision: str,
             extra: dict) -> str:
    """Commit one version holding every shard's parts, adopted in shard order; its id.

    Args:
        cfg: the collection config.
        staging: the staging dir holding ``shard-<s>`` for every shard.
        done: ``{shard: marker}`` for all ``collect.shards`` shards.
        config: resolved config recorded in the manifest.
        code_revision: code revision recorded in the manifest.
        extra: other manifest facts.
    """
    missing = [s for s in range(cfg.collect.shards) if s not in done]
    if missing:
        raise UserError(f"{staging}: shard(s) {missing} of {cfg.collect.shards} are not finished")
    with VersionWriter(cfg.paths.datasets, cfg.collect.dataset, config=config, seed=cfg.seed,
                       code_revision=code_revision, extra=extra) as writer:
        for s in range(cfg.collect.shards):
            for table in (SAMPLES, FLIGHT):
                for e in done[s]["tables"].get(table, []):
                    writer.adopt(table, staging / shard_name(s) / e["path"], sha256=e["sha256"])
        return writer.commit()


def discard_staging(staging: Path) -> None:
    """Remove a staging area (first renamed to a temp name, so it vanishes in one step)."""
    if not staging.exists():
        return
    gone = staging.parent / f".tmp-{staging.name.lstrip('.')}-{uuid.uuid4().hex[:8]}"
    os.rename(staging, gone)
    shutil.rmtree(gone, ignore_errors=True)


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
