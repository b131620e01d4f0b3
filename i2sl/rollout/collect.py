"""Collection episodes (paper §3.2) as parallel worlds, streamed out in chunks of rows.

Each chunk holds, for ``chunk_steps`` control steps of every live world, one sample row per
follower (its own readings, the expert's labels, what was executed) and one flight row per agent.
Nothing accumulates beyond a chunk, so collection memory does not grow with the data budget. A
chunk is handed over on a writer thread while the next one is simulated (parquet encoding
releases the GIL), so writing and simulating share the machine's cores.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from i2sl.contracts.readings import neighbour_index
from i2sl.errors import UserError
from i2sl.flocking.experts import expert_command
from i2sl.rollout.faults import Fault, FaultsConfig
from i2sl.rollout.flight import FollowerPolicy, StepRecord, run_flights
from i2sl.rollout.world import World
from i2sl.sim.spawn import spawn


@dataclass(frozen=True, slots=True)
class Chunk:
    """Columns of a chunk of rows (numpy), ready for the data layer's batch builders.

    Attributes:
        samples: dict with episode (R,), step (R,), t (R,), agent (R,), leader_obs (R, C),
            neighbor_obs (R, (F-1)*C) (C reading channels, i2sl.contracts.readings), label_migration / label_reynolds / label_reynolds_sum / label_command / action
            (R, 3) [m/s], executed_by (R,) int8 codes.
        flight: dict with episode, step, t, agent (R',), pos / vel / cmd (R', 3).
    """

    samples: dict[str, np.ndarray]
    flight: dict[str, np.ndarray]


def _columns(rows: int, frows: int, f: int, episode_dtype: np.dtype,
             c: int = 4) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Empty sample (rows) and flight (frows) columns of one chunk, in the dtypes rows are built in (C = c channels)."""
    samples = {"episode": np.empty(rows, episode_dtype), "step": np.empty(rows, np.int32),
               "t": np.empty(rows, np.float32), "agent": np.empty(rows, np.int16),
               "leader_obs": np.empty((rows, c), np.float32), "neighbor_obs": np.empty((rows, (f - 1) * c), np.float32),
               "label_migration": np.empty((rows, 3)), "label_reynolds": np.empty((rows, 3)),
               "label_reynolds_sum": np.empty((rows, 3)),
               "label_command": np.empty((rows, 3)), "action": np.empty((rows, 3)),
               "executed_by": np.empty(rows, np.int8)}
    flight = {"episode": np.empty(frows, episode_dtype), "step": np.empty(frows, np.int32),
              "t": np.empty(frows, np.float32), "agent": np.empty(frows, np.int16),
              "pos": np.empty((frows, 3)), "vel": np.empty((frows, 3)), "cmd": np.empty((frows, 3))}
    return samples, flight


class _ChunkSink:
    """Turns step records into row columns and hands them out every ``chunk_steps`` steps.

    Rows go straight into the chunk's preallocated columns (no per-step lists, no concatenation).
    With ``reuse_columns`` (:func:`collect_batch`), a chunk's columns are reused once its writer is
    done with them (:meth:`recycle`): a fresh set
    per chunk cost ten times the copying itself in first-touch page faults (5.5 vs 0.5 ms a step
    at E = 1024); at most three sets live at once (filling, queued, being written), as before.
    """

    def __init__(self, world: World, episode_ids: np.ndarray, chunk_steps: int,
                 on_chunk: Callable[[Chunk], None], keep: int, recycle_inline: bool = False) -> None:
        self.recycle_inline = recycle_inline  # on_chunk is done with a chunk when it returns: reuse its columns
        self.world = world
        self.episode_ids = episode_ids  # (E,) global episode index of each world
        self.chunk_steps = chunk_steps
        self.on_chunk = on_chunk
        f = world.swarm.followers
        n = f + 1
        # follower i's readings of the other followers (ascending id) as flat columns of its (F, N) block
        self.nb_flat = (np.arange(f)[:, None] * n + neighbour_index(f)).reshape(-1)  # (F (F-1),)
        self.agents = np.arange(1, f + 1, dtype=np.int16)
        self.flight_agents = np.arange(n, dtype=np.int16)
        self.samples: dict[str, np.ndarray] | None = None
        self.flight: dict[str, np.ndarray] | None = None
        self.steps = 0  # steps with live rows in the current chunk
        self.rows = self.frows = 0  # rows filled in the current chunk
        self.keep = keep  # the first `keep` worlds are also kept whole (for recordings)
        self.kept: list[StepRecord] = []
        self.free: queue.SimpleQueue = queue.SimpleQueue()  # column sets written out, to fill again
        self.handed: dict[int, tuple[dict, dict]] = {}  # id(chunk) -> its column sets, until recycled

    def recycle(self, chunk: Chunk) -> None:
        """``chunk`` has been written and is dropped: its columns may take the next chunk's rows
        (called by the writer thread; any thread may call it)."""
        cols = self.handed.pop(id(chunk), None)
        if cols is not None:
            self.free.put(cols)

    def __call__(self, rec: StepRecord) -> None:
        if self.keep:
            k = self.keep
            self.kept.append(StepRecord(k=rec.k, t=rec.t, pos=rec.pos[:k].copy(), vel=rec.vel[:k].copy(),
                                        cmd=rec.cmd[:k].copy(), readings=rec.readings[:k].copy(),
                                        executed_by=rec.executed_by[:k].copy(), alive=rec.alive[:k].copy(),
                                        metrics={m: v[:k].copy() for m, v in rec.metrics.items()}))
        live = np.flatnonzero(rec.alive)  # (L,)
        if live.size == 0:
            return
        e = rec.alive.size
        f = self.world.swarm.followers
        n = f + 1
        if rec.readings.shape[2] != n:
            raise UserError(f"flocking.max_neighbours={self.world.flocking.max_neighbours}: collection stores every "
                            "follower's readings of every agent; set flocking.max_neighbours=0 to collect")
        if self.samples is None:
            try:  # a written chunk's columns (the same E and C within a batch)
                self.samples, self.flight = self.free.get_nowait()
            except queue.Empty:
                self.samples, self.flight = _columns(self.chunk_steps * e * f, self.chunk_steps * e * n, f,
                                                     self.episode_ids.dtype, rec.readings.shape[-1])
        assert self.flight is not None
        every = live.size == e
        sel = slice(None) if every else live
        # labels of every visited state: the executed expert's answer when it flew this step, else its call
        lab = rec.labels if rec.labels is not None else expert_command(self.world.flocking, rec.pos, rec.vel)
        c = rec.readings.shape[-1]
        r = rec.readings.reshape(e, f * n, c)
        s, a, b = self.samples, self.rows, self.rows + live.size * f
        s["episode"][a:b] = np.repeat(self.episode_ids[sel], f)
        s["step"][a:b] = rec.k
        s["t"][a:b] = rec.t
        s["agent"][a:b].reshape(live.size, f)[:] = self.agents
        s["leader_obs"][a:b].reshape(live.size, f, c)[:] = rec.readings[sel, :, 0, :]
        s["neighbor_obs"][a:b].reshape(live.size, -1, c)[:] = np.take(r, self.nb_flat, axis=1) if every \
            else r[live[:, None], self.nb_flat[None, :]]
        s["label_migration"][a:b].reshape(live.size, f, 3)[:] = lab.migration[sel]
        s["label_reynolds"][a:b].reshape(live.size, f, 3)[:] = lab.reynolds[sel]
        s["label_reynolds_sum"][a:b].reshape(live.size, f, 3)[:] = lab.reynolds_sum[sel]
        s["label_command"][a:b].reshape(live.size, f, 3)[:] = lab.command[sel]
        s["action"][a:b].reshape(live.size, f, 3)[:] = rec.cmd[sel, 1:]
        s["executed_by"][a:b].reshape(live.size, f)[:] = rec.executed_by[sel]
        fl, a, b = self.flight, self.frows, self.frows + live.size * n
        fl["episode"][a:b] = np.repeat(self.episode_ids[sel], n)
        fl["step"][a:b] = rec.k
        fl["t"][a:b] = rec.t
        fl["agent"][a:b].reshape(live.size, n)[:] = self.flight_agents
        fl["pos"][a:b].reshape(live.size, n, 3)[:] = rec.pos[sel]
        fl["vel"][a:b].reshape(live.size, n, 3)[:] = rec.vel[sel]
        fl["cmd"][a:b].reshape(live.size, n, 3)[:] = rec.cmd[sel]
        self.rows += live.size * f
        self.frows += live.size * n
        self.steps += 1
        if self.steps >= self.chunk_steps:
            self.flush()

    def flush(self) -> None:
        if not self.steps:
            return
        assert self.samples is not None and self.flight is not None
        chunk = Chunk(samples={k: v[:self.rows] for k, v in self.samples.items()},
                      flight={k: v[:self.frows] for k, v in self.flight.items()})
        self.handed[id(chunk)] = (self.samples, self.flight)
        self.samples = self.flight = None
        self.steps = self.rows = self.frows = 0
        self.on_chunk(chunk)
        if self.recycle_inline:
            self.recycle(chunk)


class _Writer:
    """Hands chunks to ``on_chunk`` in order on one background thread, at most ``depth`` waiting.

    Encoding and compressing parquet releases the GIL, so it overlaps the simulation on a second
    core. An error in ``on_chunk`` stops the collection at the next chunk and is raised there.
    """

    def __init__(self, on_chunk: Callable[[Chunk], None], depth: int = 1,
                 written: Callable[[Chunk], None] | None = None) -> None:
        self.on_chunk = on_chunk
        self.written = written  # told of each chunk once on_chunk is done with it
        self.queue: queue.Queue[Chunk | None] = queue.Queue(maxsize=depth)
        self.error: BaseException | None = None
        self.cancel = False
        self.thread = threading.Thread(target=self._run, name="i2sl-chunk-writer", daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while True:
            chunk = self.queue.get()
            if chunk is None:
                return
            if self.error is None and not self.cancel:
                try:
                    self.on_chunk(chunk)
                except BaseException as exc:  # noqa: BLE001 - handed to the simulating thread
                    self.error = exc
                else:
                    if self.written is not None:
                        self.written(chunk)
            del chunk  # the writer keeps no reference to a chunk it finished

    def _raise(self) -> None:
        if self.error is not None:
            raise self.error

    def submit(self, chunk: Chunk) -> None:
        self._raise()
        self.queue.put(chunk)

    def close(self, failed: bool) -> None:
        """Wait for the queued chunks (drop them if ``failed``), then raise the writer's error."""
        self.cancel = failed
        self.queue.put(None)
        self.thread.join()
        if not failed:
            self._raise()


def collect_fault(cfg: FaultsConfig, worlds: int, followers: int, rng: np.random.Generator) -> Fault | None:
    """The failed followers of a batch of collection episodes, None without any.

    Each episode fails one uniformly drawn follower with probability ``cfg.collect_share`` at
    ``cfg.time_s`` (a fixed ``cfg.follower`` stays fixed). Nothing is drawn (the batch's stream
    is untouched) unless a fault is configured with a share > 0.
    """
    if not cfg.active or cfg.collect_share <= 0:
        return None
    hit = rng.random(worlds) < cfg.collect_share  # (E,)
    agent = rng.integers(1, followers + 1, size=worlds) if cfg.follower < 1 else np.full(worlds, cfg.follower)
    return Fault(agent=np.where(hit, agent, -1).astype(np.int64), time_s=cfg.time_s, radio_on=cfg.radio_on)


def collect_batch(world: World, policy: FollowerPolicy, episode_ids: np.ndarray, rng: np.random.Generator, *,
                  history: int, max_duration_s: float, chunk_steps: int, on_chunk: Callable[[Chunk], None],
                  keep: int = 0, on_progress: Callable[[int], None] | None = None,
                  background: bool = True, reuse_columns: bool = False) -> list[StepRecord]:
    """Fly one batch of collection episodes (one world each) and stream their rows.

    An episode ends on collision, separation or its time limit (``max_duration_s``). With
    ``faults.collect_share`` > 0 that share of episodes (drawn from ``rng``) has a failed
    follower (:func:`collect_fault`).

    Args:
        world: the collection world (random pilot, mixed spawn).
        policy: the executed follower policy (e.g. a :class:`~i2sl.rollout.dagger.DaggerPolicy`).
        episode_ids: (E,) global ids of the episodes flown by this batch.
        rng: generator of this batch.
        history: reading-window length H of the learner.
        max_duration_s: episode time limit [s].
        chunk_steps: control steps per chunk.
        on_chunk: receives every chunk, in order, all of them before this returns.
        keep: keep the step records of the first ``keep`` worlds whole (for recordings).
        on_progress: called with the step index.
        background: call ``on_chunk`` on a writer thread (one at a time, in order) while the
            next chunk is simulated; False calls it inline.
        reuse_columns: ``on_chunk`` keeps nothing of a chunk once it returns (it writes it out), so
            its columns take a later chunk's rows (no fresh pages per chunk); off, every chunk
            keeps columns of its own.

    Returns:
        the step records of the first ``keep`` worlds.
    """
    start, _ = spawn(episode_ids.size, world.swarm, world.sim.takeoff_altitude_m, rng)
    fault = collect_fault(world.faults, episode_ids.size, world.swarm.followers, rng)
    sink = _ChunkSink(world, episode_ids, chunk_steps, on_chunk, keep, recycle_inline=reuse_columns and not background)
    writer = _Writer(on_chunk, written=sink.recycle if reuse_columns else None) if background else None
    if writer is not None:
        sink.on_chunk = writer.submit
    failed = True
    try:
        run_flights(world, policy, start, rng, history=history, max_duration_s=max_duration_s, tail_s=0.0,
                    on_step=sink, on_progress=on_progress, fault=fault)
        sink.flush()
        failed = False
    finally:
        if writer is not None:
            writer.close(failed)
    return sink.kept
