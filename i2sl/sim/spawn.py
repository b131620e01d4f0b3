"""Initial positions of the swarm (batched, explicit RNG)."""

from __future__ import annotations

import numpy as np

from i2sl.errors import UserError
from i2sl.sim.config import SwarmConfig


def line_spawn(worlds: int, swarm: SwarmConfig, z_m: float) -> np.ndarray:
    """The original code's line: x = 0, y = 0, s, 2s, ...; the leader at y = 0.

    Returns:
        (E, N, 3) positions [m].
    """
    n = swarm.agents
    pos = np.zeros((worlds, n, 3))
    pos[:, :, 1] = np.arange(n) * swarm.line_spacing_m
    pos[:, :, 2] = z_m
    return pos


def grid_spawn(worlds: int, swarm: SwarmConfig, z_m: float) -> np.ndarray:
    """Followers on a square horizontal grid behind the leader (any swarm size; no overlap).

    The leader is at the origin, the grid's first row one spacing behind it (-y), centred in x.

    Returns:
        (E, N, 3) positions [m].
    """
    f, s = swarm.followers, swarm.grid_spacing_m
    side = int(np.ceil(np.sqrt(f)))
    k = np.arange(f)
    pos = np.zeros((worlds, f + 1, 3))
    pos[:, 1:, 0] = (k % side - (side - 1) / 2) * s
    pos[:, 1:, 1] = -(1 + k // side) * s
    pos[:, :, 2] = z_m
    return pos


def segment_distance(p: np.ndarray, seg: np.ndarray) -> np.ndarray:
    """Distances (...,) of points p (..., D) from the segments from 0 to seg (D,) or (..., 1, D) [m]."""
    length2 = np.sum(seg * seg, axis=-1)
    t = np.clip(np.sum(p * seg, axis=-1) / np.maximum(length2, 1e-12), 0.0, 1.0)
    return np.linalg.norm(p - t[..., None] * seg, axis=-1)


def path_distance(p: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Horizontal distances (...,) of points p (..., 2) from the polyline 0 -> path[0] -> path[1] ... [m].

    ``path`` (K, 2) holds the polyline's vertices after the origin.
    """
    verts = np.vstack([np.zeros((1, 2)), np.asarray(path, float).reshape(-1, 2)])  # (K + 1, 2)
    d = [segment_distance(p - a, b - a) for a, b in zip(verts[:-1], verts[1:], strict=True)]
    return np.min(np.stack(d), axis=0)


def random_spawn(worlds: int, swarm: SwarmConfig, z_m: float, rng: np.random.Generator,
                 max_tries: int = 200, clear_path_m: np.ndarray | None = None) -> np.ndarray:
    """Leader at the origin, followers uniform in a disc around it, no two closer than the gap.

    Rejection sampling per world, vectorised over worlds (resamples only the worlds that fail);
    where whole draws fail, or the disc has grown for a big swarm (``swarm.spawn_radius_m``), the
    followers are placed one at a time (:func:`_fill`).
    ``clear_path_m`` (K, 3) is the leader's path over its first seconds (vertices after its start):
    the head start, while the followers still hover, and the first seconds after their release,
    while they are still slower than the leader to react. No follower is placed within ``swarm.path_clearance_m``
    of that path, so the leader never flies into a waiting follower (a collision counts the leader).

    Returns:
        (E, N, 3) positions [m].
    """
    n = swarm.agents
    pos = np.zeros((worlds, n, 3))
    todo = np.ones(worlds, dtype=bool)
    radius = swarm.spawn_radius_m
    grown = radius > swarm.random_radius_m
    if grown:  # a big swarm: whole draws would never all fit, place the followers one at a time
        pos[:] = _fill(worlds, swarm, radius, rng, max_tries, clear_path_m)
        todo = np.isnan(pos[:, 1, 0])
    for _ in range(0 if grown else max_tries):
        k = int(todo.sum())
        if k == 0:
            break
        r = swarm.random_radius_m * np.sqrt(rng.random((k, n - 1)))
        phi = rng.random((k, n - 1)) * 2 * np.pi
        cand = np.zeros((k, n, 3))
        cand[:, 1:, 0] = r * np.cos(phi)
        cand[:, 1:, 1] = r * np.sin(phi)
        d = np.linalg.norm(cand[:, :, None, :2] - cand[:, None, :, :2], axis=-1)
        d[:, np.arange(n), np.arange(n)] = np.inf
        ok = d.min(axis=(1, 2)) >= swarm.random_min_gap_m
        if clear_path_m is not None:  # (k, F) distances of followers from the head-start path
            ok &= (path_distance(cand[:, 1:, :2], np.asarray(clear_path_m, float)[..., :2])
                   >= swarm.path_clearance_m).all(axis=1)
        idx = np.flatnonzero(todo)
        pos[idx[ok]] = cand[ok]
        todo[idx[ok]] = False
    if todo.any() and not grown:  # the whole draws failed: place the followers one at a time instead
        pos[todo] = _fill(int(todo.sum()), swarm, radius, rng, max_tries, clear_path_m)
        todo &= np.isnan(pos[:, 1, 0])
    if todo.any():
        raise UserError(f"swarm.spawn=random: could not place {swarm.followers} followers {swarm.random_min_gap_m} m "
                        f"apart within swarm.random_radius_m={swarm.random_radius_m} (and "
                        f"swarm.path_clearance_m={swarm.path_clearance_m} off the leader's path); enlarge the radius "
                        "(or swarm.random_area_m2)")
    pos[:, :, 2] = z_m
    return pos


def _fill(worlds: int, swarm: SwarmConfig, radius: float, rng: np.random.Generator, rounds: int,
          clear_path_m: np.ndarray | None) -> np.ndarray:
    """Followers uniform in a disc of ``radius`` around the leader, re-drawing only the misplaced.

    Each round re-draws every follower that is closer than ``random_min_gap_m`` to an agent of a
    lower index (the leader is agent 0) or within ``path_clearance_m`` of ``clear_path_m``; a
    placed follower stays, so big swarms converge in a few rounds (random sequential addition).

    Returns:
        (W, N, 3) positions [m] with z = 0; NaN rows for worlds not placed within ``rounds``.
    """
    n = swarm.agents
    pos = np.zeros((worlds, n, 3))
    bad = np.ones((worlds, n), dtype=bool)
    bad[:, 0] = False
    lower = np.tril(np.ones((n, n), dtype=bool), k=-1)  # [i, j]: j < i
    for _ in range(rounds):
        w, i = np.nonzero(bad)
        if w.size == 0:
            break
        r = radius * np.sqrt(rng.random(w.size))
        phi = rng.random(w.size) * 2 * np.pi
        pos[w, i, 0] = r * np.cos(phi)
        pos[w, i, 1] = r * np.sin(phi)
        for e in np.unique(w):  # one world at a time: (N, N) distances
            xy = pos[e, :, :2]
            d2 = np.square(xy[:, None, 0] - xy[None, :, 0]) + np.square(xy[:, None, 1] - xy[None, :, 1])
            bad[e] = ((d2 < swarm.random_min_gap_m**2) & lower).any(axis=1)
            if clear_path_m is not None:
                far = path_distance(xy[1:], np.asarray(clear_path_m, float)[..., :2]) >= swarm.path_clearance_m
                bad[e, 1:] |= ~far
    pos[bad.any(axis=1)] = np.nan
    return pos


def spawn(worlds: int, swarm: SwarmConfig, z_m: float, rng: np.random.Generator,
          clear_path_m: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Spawn positions by ``swarm.spawn`` ("line", "random", "mixed" with ``line_share``, or "grid").

    ``clear_path_m``: the leader's first path (K, 3) [m] that random spawns keep clear.

    Returns:
        positions (E, N, 3) [m] and a bool (E,) marking the worlds that start from the line.
    """
    if swarm.spawn == "grid":
        return grid_spawn(worlds, swarm, z_m), np.zeros(worlds, dtype=bool)
    if swarm.spawn == "line":
        line = np.ones(worlds, dtype=bool)
    elif swarm.spawn == "random":
        line = np.zeros(worlds, dtype=bool)
    else:
        line = rng.random(worlds) < swarm.line_share
    pos = np.empty((worlds, swarm.agents, 3))
    if (~line).any():  # only the worlds that do not start from the line draw a random spawn
        pos[~line] = random_spawn(int((~line).sum()), swarm, z_m, rng, clear_path_m=clear_path_m)
    pos[line] = line_spawn(int(line.sum()), swarm, z_m)
    return pos, line
