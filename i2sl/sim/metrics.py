"""Swarm metrics: one definition each, used by every command (paper eq. 14-15, SwarmLab).

Per step (arrays (E,)):
- ``d_min`` / ``d_max``: min / max distance over follower pairs (leader excluded, eq. 14-15) [m];
- ``colliding_pairs``: follower pairs whose centres are closer than the collision distance (the
  leader is excluded as in eq. 14: the paper's oracle does not keep its followers off the leader,
  see ``leader_contacts``);
- ``leader_contacts``: followers closer than the collision distance to the leader (reported, not
  a collision);
- ``separated``: 1 when some follower pair is farther apart than the separation distance;
- ``leader_dist_mean`` / ``leader_dist_max``: follower-leader distance, mean / max [m];
- ``order``: SwarmLab order, mean cosine between follower velocities (pairs) in [-1, 1];
- ``union``: SwarmLab union, (F - components) / (F - 1) of the follower graph with links
  shorter than the separation distance; 1 is one connected swarm.
"""

from __future__ import annotations

import numpy as np

STEP_METRICS = ("d_min", "d_max", "colliding_pairs", "leader_contacts", "separated", "leader_dist_mean",
                "leader_dist_max", "order", "union")


def pair_distances(pos: np.ndarray) -> np.ndarray:
    """(E, N, N) distances between all agents [m] of positions (E, N, 3)."""
    diff = pos[:, :, None, :] - pos[:, None, :, :]
    return np.sqrt(np.einsum("eijc,eijc->eij", diff, diff))


def _components(adj: np.ndarray) -> np.ndarray:
    """(E,) number of connected components of boolean adjacency (E, F, F) (self loops added)."""
    f = adj.shape[-1]
    reach = adj | np.eye(f, dtype=bool)
    for _ in range(int(np.ceil(np.log2(max(f, 2))))):  # transitive closure by repeated squaring
        reach = np.einsum("eij,ejk->eik", reach.astype(np.uint8), reach.astype(np.uint8)) > 0
    # a component is counted once at its smallest member: i is smallest if no j < i reaches it
    lower = np.tril(np.ones((f, f), dtype=bool), k=-1)  # [i, j] True where j < i
    return (~(reach & lower).any(axis=-1)).sum(axis=-1)


def step_metrics(pos: np.ndarray, vel: np.ndarray, collision_m: float, separation_m: float) -> dict[str, np.ndarray]:
    """All per-step metrics of E worlds.

    Args:
        pos: (E, N, 3) positions [m], agent 0 the leader.
        vel: (E, N, 3) velocities [m/s].
        collision_m: collision distance [m].
        separation_m: separation distance [m].
    """
    d = pair_distances(pos)  # (E, N, N)
    n = pos.shape[1]
    f = n - 1
    fu = np.triu_indices(f, k=1)
    fd = d[:, 1:, 1:][:, fu[0], fu[1]]  # (E, F(F-1)/2) follower pairs
    lead = d[:, 0, 1:]  # (E, F)
    v = vel[:, 1:, :]
    speed = np.linalg.norm(v, axis=-1)
    unit = v / np.maximum(speed, 1e-9)[..., None]
    cos = np.einsum("eic,ejc->eij", unit, unit)[:, fu[0], fu[1]]
    moving = (speed[:, fu[0]] > 1e-3) & (speed[:, fu[1]] > 1e-3)
    order = np.where(moving.any(axis=-1), (cos * moving).sum(-1) / np.maximum(moving.sum(-1), 1), 1.0)
    comps = _components(d[:, 1:, 1:] < separation_m)
    return {
        "d_min": fd.min(axis=-1),
        "d_max": fd.max(axis=-1),
        "colliding_pairs": (fd < collision_m).sum(axis=-1),
        "leader_contacts": (lead < collision_m).sum(axis=-1),
        "separated": (fd > separation_m).any(axis=-1).astype(np.int64),
        "leader_dist_mean": lead.mean(axis=-1),
        "leader_dist_max": lead.max(axis=-1),
        "order": order,
        "union": (f - comps) / max(f - 1, 1),
    }


def flight_metrics(step: dict[str, np.ndarray], alive: np.ndarray, dt: float) -> dict[str, np.ndarray]:
    """Per-flight summaries of per-step metrics.

    Args:
        step: per-step metrics, each (T, E).
        alive: (T, E) bool, steps each flight actually flew.
        dt: control period [s].

    Returns:
        dict of (E,) arrays: ``collisions`` (onsets of a colliding-pair count increase),
        ``leader_contact_steps`` (steps with a follower within the collision distance of the leader),
        ``separations`` (onsets of separation), ``d_min``, ``d_max`` (extremes over the flight),
        ``mean_leader_distance_m``, ``max_leader_distance_m``, ``mean_order``, ``min_union``,
        ``duration_s``.
    """
    a = alive
    cp = np.where(a, step["colliding_pairs"], 0)
    prev = np.vstack([np.zeros((1, cp.shape[1]), cp.dtype), cp[:-1]])
    sep = np.where(a, step["separated"], 0)
    sprev = np.vstack([np.zeros((1, sep.shape[1]), sep.dtype), sep[:-1]])
    steps = np.maximum(a.sum(axis=0), 1)

    def masked(x: np.ndarray, fill: float) -> np.ndarray:
        return np.where(a, x, fill)

    return {
        "collisions": np.maximum(cp - prev, 0).sum(axis=0),
        "leader_contact_steps": np.where(a, step["leader_contacts"] > 0, False).sum(axis=0),
        "separations": np.maximum(sep - sprev, 0).sum(axis=0),
        "d_min": masked(step["d_min"], np.inf).min(axis=0),
        "d_max": masked(step["d_max"], -np.inf).max(axis=0),
        "mean_leader_distance_m": masked(step["leader_dist_mean"], 0.0).sum(axis=0) / steps,
        "max_leader_distance_m": masked(step["leader_dist_max"], -np.inf).max(axis=0),
        "mean_order": masked(step["order"], 0.0).sum(axis=0) / steps,
        "min_union": masked(step["union"], np.inf).min(axis=0),
        "duration_s": a.sum(axis=0) * dt,
    }
