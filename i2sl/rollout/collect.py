"""Collection episodes (paper §3.2) as parallel worlds, streamed out in chunks of rows.

Each chunk holds, for ``chunk_steps`` control steps of every live world, one sample row per
follower (its own readings, the expert's labels, what was executed) and one flight row per agent.
Nothing accumulates beyond a chunk, so collection memory does not grow with the data budget.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from i2sl.control.readings import neighbour_index
from i2sl.flocking.reynolds import flocking_command
from i2sl.rollout.flight import FollowerPolicy, StepRecord, run_flights
from i2sl.rollout.world import World
from i2sl.sim.spawn import spawn


@dataclass(frozen=True, slots=True)
class Chunk:
    """Columns of a chunk of rows (numpy), ready for the data layer's batch builders.

    Attributes:
        samples: dict with episode (R,), step (R,), t (R,), agent (R,), leader_obs (R, 4),
            neighbor_obs (R, (F-1)*4), label_migration / label_reynolds / label_command / action
            (R, 3) [m/s], executed_by (R,) int8 codes.
        flight: dict with episode, step, t, agent (R',), pos / vel / cmd (R', 3).
    """

    samples: dict[str, np.ndarray]
    flight: dict[str, np.ndarray]


class _ChunkSink:
    """Turns step records into row columns and hands them out every ``chunk_steps`` steps."""

    def __init__(self, world: World, episode_ids: np.ndarray, chunk_steps: int,
                 on_chunk: Callable[[Chunk], None], keep: int) -> None:
        self.world = world
        self.episode_ids = episode_ids  # (E,) global episode index of each world
        self.chunk_steps = chunk_steps
        self.on_chunk = on_chunk
        f = world.swarm.followers
        self.nb_idx = neighbour_index(f)  # (F, F-1)
        self.rows: list[dict[str, np.ndarray]] = []
        self.frows: list[dict[str, np.ndarray]] = []
        self.keep = keep  # the first `keep` worlds are also kept whole (for recordings)
        self.kept: list[StepRecord] = []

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
        f = self.world.swarm.followers
        lab = flocking_command(self.world.flocking, rec.pos[live])  # labels of every visited state
        r = rec.readings[live]  # (L, F, N, 4)
        nb = np.take_along_axis(r, np.broadcast_to(self.nb_idx[None, :, :, None], (live.size, f, f - 1, 4)), axis=2)
        ep = np.repeat(self.episode_ids[live], f)
        self.rows.append({
            "episode": ep,
            "step": np.full(ep.shape, rec.k, dtype=np.int32),
            "t": np.full(ep.shape, rec.t, dtype=np.float32),
            "agent": np.tile(np.arange(1, f + 1, dtype=np.int16), live.size),
            "leader_obs": r[:, :, 0, :].reshape(-1, 4),
            "neighbor_obs": nb.reshape(-1, (f - 1) * 4),
            "label_migration": lab.migration.reshape(-1, 3),
            "label_reynolds": lab.reynolds.reshape(-1, 3),
            "label_command": lab.command.reshape(-1, 3),
            "action": rec.cmd[live, 1:].reshape(-1, 3),
            "executed_by": rec.executed_by[live].reshape(-1),
        })
        n = f + 1
        fep = np.repeat(self.episode_ids[live], n)
        self.frows.append({
            "episode": fep,
            "step": np.full(fep.shape, rec.k, dtype=np.int32),
            "t": np.full(fep.shape, rec.t, dtype=np.float32),
            "agent": np.tile(np.arange(n, dtype=np.int16), live.size),
            "pos": rec.pos[live].reshape(-1, 3),
            "vel": rec.vel[live].reshape(-1, 3),
            "cmd": rec.cmd[live].reshape(-1, 3),
        })
        if len(self.rows) >= self.chunk_steps:
            self.flush()

    def flush(self) -> None:
        if not self.rows:
            return
        cat = {k: np.concatenate([r[k] for r in self.rows]) for k in self.rows[0]}
        fcat = {k: np.concatenate([r[k] for r in self.frows]) for k in self.frows[0]}
        self.rows, self.frows = [], []
        self.on_chunk(Chunk(samples=cat, flight=fcat))


def collect_batch(world: World, policy: FollowerPolicy, episode_ids: np.ndarray, rng: np.random.Generator, *,
                  history: int, max_duration_s: float, chunk_steps: int, on_chunk: Callable[[Chunk], None],
                  keep: int = 0, on_progress: Callable[[int], None] | None = None) -> list[StepRecord]:
    """Fly one batch of collection episodes (one world each) and stream their rows.

    An episode ends on collision, separation or its time limit (``max_duration_s``).

    Args:
        world: the collection world (random pilot, mixed spawn).
        policy: the executed follower policy (e.g. a :class:`~i2sl.rollout.dagger.DaggerPolicy`).
        episode_ids: (E,) global ids of the episodes flown by this batch.
        rng: generator of this batch.
        history: reading-window length H of the learner.
        max_duration_s: episode time limit [s].
        chunk_steps: control steps per chunk.
        on_chunk: receives every chunk, in order.
        keep: keep the step records of the first ``keep`` worlds whole (for recordings).
        on_progress: called with the step index.

    Returns:
        the step records of the first ``keep`` worlds.
    """
    start, _ = spawn(episode_ids.size, world.swarm, world.sim.takeoff_altitude_m, rng)
    sink = _ChunkSink(world, episode_ids, chunk_steps, on_chunk, keep)
    run_flights(world, policy, start, rng, history=history, max_duration_s=max_duration_s, tail_s=0.0,
                on_step=sink, on_progress=on_progress)
    sink.flush()
    return sink.kept
