"""Swarm metrics: one definition each, used by every command (paper eq. 14-15, SwarmLab).

Per step (arrays (E,)):
- ``d_min`` / ``d_max``: min / max distance over follower pairs (leader excluded, eq. 14-15) [m];
- ``colliding_pairs``: pairs of airframes whose centres are closer than the collision distance,
  **the leader included** (a follower on the leader crashes as surely as two followers do):
  ``follower_colliding_pairs + leader_contacts``;
- ``follower_colliding_pairs``: follower pairs only (the leader excluded as in eq. 14, the
  paper's count, kept so its numbers stay comparable);
- ``leader_contacts``: followers closer than the collision distance to the leader;
- ``separated``: 1 when some follower pair is farther apart than the separation distance;
- ``leader_dist_mean`` / ``leader_dist_max``: follower-leader distance, mean / max [m];
- ``order``: SwarmLab order, mean cosine between follower velocities (pairs) in [-1, 1];
- ``union``: SwarmLab union, (F - components) / (F - 1) of the follower graph with links
  shorter than the separation distance; 1 is one connected swarm;
- ``excluded_contacts``: agents (the leader included) closer than the collision distance to an
  excluded follower (a failed one, see :func:`step_metrics`); 0 without one;
- ``excluded_dist_min``: distance from that follower to the nearest other agent, the leader
  included [m]; NaN without one (a gap in a plot);
- ``z_min``: the lowest follower's altitude above the floor (z = 0) [m];
- ``floor_contacts``: followers within ``floor_contact_m`` of the floor (0: the floor stops them),
  which a real vehicle would not survive either; not a collision (the pair counts stay pairs);
- ``d_min_scaled``: the smallest collision-scaled distance over every pair, the leader included:
  below 1 is a collision. For the sphere it is the centre distance over the collision distance;
  for an ellipsoid of horizontal radius a and vertical radius c (a platform's collision model,
  Crazyswarm's downwash ellipsoid) it is |(dx / a, dy / a, dz / c)|.

A pair collides when its centres are closer than the collision distance (the sphere, the default)
or, with ``ellipsoid=(a, c)``, when its scaled distance is below 1.

Up to :data:`EXACT_MAX_FOLLOWERS` followers every pair is looked at (exact). Past that, or when
the caller passes the followers' k nearest neighbours (the oracle's cut-off), nothing is O(F^2):
``d_min`` and ``colliding_pairs`` come from the k-nearest lists (exact unless a follower has more
than k others within the collision distance); ``d_max`` is the largest distance among the agents
that are extreme along :data:`DIAMETER_DIRECTIONS` directions, a lower bound of the true value
within a factor cos(theta) (theta < 14.3 deg, the covering angle of the directions and their
opposites, so >= 0.969 d_max), exact whenever the farthest pair are extreme along one of them
(the usual case for a compact swarm); ``separated`` compares that
estimate; ``union`` counts the components of the k-nearest graph (links shorter than the
separation distance), which can split a swarm whose linking pairs are in no one's k nearest.
``order`` and the leader metrics are exact O(F) sums at any size.
"""

from __future__ import annotations

import numpy as np

from i2sl.sim.neighbours import Neighbours, nearest

STEP_METRICS = ("d_min", "d_max", "colliding_pairs", "follower_colliding_pairs", "leader_contacts", "separated", "leader_dist_mean",
                "leader_dist_max", "order", "union", "excluded_contacts", "excluded_dist_min", "d_min_scaled", "z_min",
                "floor_contacts")
EXACT_MAX_FOLLOWERS = 64  # above this many followers, pair metrics use the k-nearest structure
METRIC_NEIGHBOURS = 8  # k of that structure when the caller does not pass one
DIAMETER_DIRECTIONS = 64  # directions (a half sphere) whose extreme agents estimate d_max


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


def _order(vel: np.ndarray) -> np.ndarray:
    """(E,) mean cosine over pairs of moving followers, from velocities (E, F, 3), in O(F).

    sum_{i<j} u_i . u_j = (|sum_i u_i|^2 - sum_i |u_i|^2) / 2 over the moving followers' unit
    velocities u (speed > 1 mm/s); 1 when fewer than two move.
    """
    speed = np.sqrt(np.einsum("efc,efc->ef", vel, vel))  # (E, F)
    moving = speed > 1e-3
    unit = vel * (moving / np.maximum(speed, 1e-9))[..., None]  # zero for the ones that hover
    total = unit.sum(axis=1)  # (E, 3)
    m = moving.sum(axis=1)
    pairs = m * (m - 1) / 2
    dots = (np.einsum("ec,ec->e", total, total) - np.einsum("efc,efc->e", unit, unit)) / 2
    return np.where(pairs > 0, dots / np.maximum(pairs, 1), 1.0)


def _directions(count: int) -> np.ndarray:
    """(count, 3) unit vectors spread over a half sphere (Fibonacci lattice)."""
    i = np.arange(count) + 0.5
    z = i / count  # (0, 1): the upper half; -u is covered by taking min and max along u
    phi = i * np.pi * (3.0 - np.sqrt(5.0))
    r = np.sqrt(1.0 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=-1)


def diameter_estimate(pos: np.ndarray, directions: int = DIAMETER_DIRECTIONS) -> np.ndarray:
    """(E,) largest distance among the agents extreme along ``directions`` directions [m].

    A lower bound of the diameter (the farthest pair) of each world of positions (E, M, 3), within
    a factor cos(covering angle of the directions), at O(M * directions).
    """
    e = pos.shape[0]
    proj = pos @ _directions(directions).T  # (E, M, D)
    ext = np.concatenate([proj.argmin(axis=1), proj.argmax(axis=1)], axis=1)  # (E, 2D) agent ids
    cand = pos[np.arange(e)[:, None], ext]  # (E, 2D, 3)
    return pair_distances(cand).max(axis=(1, 2))


def _graph_components(nb: Neighbours, link_m: float) -> np.ndarray:
    """(E,) components of the symmetric k-nearest graph with links shorter than ``link_m``."""
    e, f, k = nb.index.shape
    edge = (nb.valid & (nb.dist < link_m)).reshape(e * f * k)
    base = (np.arange(e) * f)[:, None, None]
    src = np.broadcast_to(np.arange(f)[None, :, None] + base, (e, f, k)).reshape(-1)[edge]
    dst = (nb.index + base).reshape(-1)[edge]
    label = np.arange(e * f)  # min-label propagation with pointer jumping
    while True:
        new = label.copy()
        np.minimum.at(new, src, label[dst])
        np.minimum.at(new, dst, label[src])
        while True:  # jump to the label's label until nothing changes
            jumped = new[new]
            if np.array_equal(jumped, new):
                break
            new = jumped
        if np.array_equal(new, label):
            break
        label = new
    roots = (label == np.arange(e * f)).reshape(e, f)
    return roots.sum(axis=1)


def _scaled(diff: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """|diff * scale| over the last axis: the collision-scaled length of (..., 3) differences."""
    d = diff * scale
    return np.sqrt(np.einsum("...c,...c->...", d, d))


def _pairs_exact(fol: np.ndarray, collision_m: float, separation_m: float,
                 excluded: np.ndarray | None = None, scale: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Pair metrics over every follower pair (E, F, 3); ``excluded`` (E, F) followers are left out
    of d_max, separated and union (an excluded follower is its own component, not counted)."""
    f = fol.shape[1]
    iu, ju = np.triu_indices(f, k=1)
    diff = fol[:, iu] - fol[:, ju]  # (E, P, 3)
    fd = np.sqrt(np.einsum("epc,epc->ep", diff, diff))  # (E, P) follower pair distances
    out_pair = np.zeros(fd.shape, dtype=bool) if excluded is None else excluded[:, iu] | excluded[:, ju]  # (E, P)
    spread = np.where(out_pair, 0.0, fd)  # (E, P) distances of kept pairs, 0 for the others
    n_out = np.zeros(fol.shape[0], dtype=np.int64) if excluded is None else excluded.sum(axis=-1)  # (E,)
    kept = f - n_out  # (E,) followers the spread metrics look at
    separated = (spread > separation_m).any(axis=-1)
    union = np.ones(fol.shape[0])
    if separated.any():  # a swarm with every pair within the separation distance is one component
        adj = np.zeros((int(separated.sum()), f, f), dtype=bool)
        adj[:, iu, ju] = (fd[separated] < separation_m) & ~out_pair[separated]  # excluded ones stay isolated
        adj |= adj.transpose(0, 2, 1)
        comps = _components(adj) - n_out[separated]
        union[separated] = (kept[separated] - comps) / np.maximum(kept[separated] - 1, 1)
    d_min = fd.min(axis=-1)
    if scale is None:  # the sphere: the scaled distance is d_min / collision_m (step_metrics divides)
        colliding, scaled = (fd < collision_m).sum(axis=-1), None
    else:
        sd = _scaled(diff, scale)
        colliding, scaled = (sd < 1.0).sum(axis=-1), sd.min(axis=-1)
    return {"d_min": d_min, "d_max": spread.max(axis=-1), "colliding_pairs": colliding,
            "separated": separated.astype(np.int64), "union": union, "scaled": scaled}


def _pairs_nearest(fol: np.ndarray, nb: Neighbours, collision_m: float, separation_m: float,
                   excluded: np.ndarray | None = None, scale: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Pair metrics from the k nearest lists (see the module docstring for what is estimated);
    ``excluded`` (E, F) followers are left out of d_max, separated and union. Under an ellipsoid
    (``scale``) the collisions are those among the k nearest (centre distance) of each follower."""
    e, f, k = nb.index.shape
    if scale is None:
        close = nb.valid & (nb.dist < collision_m)  # (E, F, k) directed colliding links
        scaled = None
    else:
        other = fol[np.arange(e)[:, None, None], nb.index]  # (E, F, k, 3)
        sd = np.where(nb.valid, _scaled(other - fol[:, :, None, :], scale), np.inf)
        close = sd < 1.0
        scaled = sd.min(axis=(1, 2))
    colliding = np.zeros(e, dtype=np.int64)
    if close.any():  # count each unordered pair once, whichever list holds it
        w, i, j = np.nonzero(close)
        other = nb.index[w, i, j]
        pairs = np.unique(np.stack([w, np.minimum(i, other), np.maximum(i, other)], axis=1), axis=0)
        colliding = np.bincount(pairs[:, 0], minlength=e)
    spread_pos, n_out = fol, np.zeros(e, dtype=np.int64)
    if excluded is not None:  # an excluded follower takes a kept one's place: it adds no distance
        n_out = excluded.sum(axis=-1)
        stand_in = fol[np.arange(e), np.argmin(excluded, axis=-1)]  # (E, 3) the first kept follower
        spread_pos = np.where(excluded[..., None], stand_in[:, None, :], fol)
        nb = Neighbours(index=nb.index, dist=nb.dist, valid=nb.valid & ~excluded[:, :, None]
                        & ~np.take_along_axis(excluded, nb.index.reshape(e, -1), axis=1).reshape(nb.index.shape))
    d_max = diameter_estimate(spread_pos)
    separated = d_max > separation_m
    union = np.ones(e)
    if separated.any():
        kept = f - n_out
        union = np.where(separated, (kept - (_graph_components(nb, separation_m) - n_out)) / np.maximum(kept - 1, 1), 1.0)
    return {"d_min": nb.dist[:, :, 0].min(axis=1), "d_max": d_max, "colliding_pairs": colliding,
            "separated": separated.astype(np.int64), "union": union, "scaled": scaled}


def step_metrics(pos: np.ndarray, vel: np.ndarray, collision_m: float, separation_m: float,
                 neighbours: Neighbours | None = None, excluded: np.ndarray | None = None,
                 ellipsoid: tuple[float, float] | None = None, floor_contact_m: float = 0.0) -> dict[str, np.ndarray]:
    """All per-step metrics of E worlds.

    With ``excluded`` (a failed follower, :mod:`i2sl.rollout.faults`), separation is defined over
    the other followers only: ``d_max``, ``separated``, ``union`` and the leader distances leave
    the excluded followers out (one left behind by design neither ends the flight nor counts as
    a separation, and the leader distances say whether the rest still follow), while ``d_min``
    and every collision count still include them (and the leader).

    Args:
        pos: (E, N, 3) positions [m], agent 0 the leader.
        vel: (E, N, 3) velocities [m/s].
        collision_m: collision distance [m].
        separation_m: separation distance [m].
        neighbours: the followers' k nearest neighbours (E, F, k) (e.g. the oracle's cut-off);
            with it, or past :data:`EXACT_MAX_FOLLOWERS` followers, pair metrics are not O(F^2).
        excluded: (E, F) bool followers left out of ``d_max``, ``separated`` and ``union``
            (at most F - 2 per world, so two remain); None: none.
        ellipsoid: (horizontal, vertical) radii [m] of the collision ellipsoid of a pair's centre
            distance; None: the sphere of ``collision_m``.
        floor_contact_m: a follower whose centre is this close to the floor (z = 0) touches it [m].
    """
    fol = pos[:, 1:]
    f = fol.shape[1]
    scale = None if ellipsoid is None else 1.0 / np.array([ellipsoid[0], ellipsoid[0], ellipsoid[1]])
    if neighbours is None and f <= EXACT_MAX_FOLLOWERS:
        out = _pairs_exact(fol, collision_m, separation_m, excluded, scale)
    else:
        nb = neighbours if neighbours is not None else nearest(fol, min(METRIC_NEIGHBOURS, f - 1))
        out = _pairs_nearest(fol, nb, collision_m, separation_m, excluded, scale)
    to_leader = fol - pos[:, :1]
    lead = np.sqrt(np.einsum("efc,efc->ef", to_leader, to_leader))  # (E, F)
    if scale is None:  # the sphere: centre distances over the collision distance
        contacts = (lead < collision_m).sum(axis=-1)  # (E,) followers on the leader
        d_min_scaled = np.minimum(out["d_min"], lead.min(axis=-1)) / collision_m
    else:
        lead_scaled = _scaled(to_leader, scale)  # (E, F)
        contacts = (lead_scaled < 1.0).sum(axis=-1)
        d_min_scaled = np.minimum(out["scaled"], lead_scaled.min(axis=-1))
    ex_contacts = np.zeros(pos.shape[0], dtype=np.int64)
    ex_dist = np.full(pos.shape[0], np.nan)
    if excluded is not None and excluded.any():  # agents on the (first) excluded follower of each world
        has = excluded.any(axis=-1)  # (E,)
        me = pos[np.arange(pos.shape[0]), excluded.argmax(axis=-1) + 1]  # (E, 3)
        d = np.sqrt(np.einsum("enc,enc->en", pos - me[:, None], pos - me[:, None]))  # (E, N), 0 at itself
        near = d < collision_m if scale is None else _scaled(pos - me[:, None], scale) < 1.0
        ex_contacts = np.where(has, near.sum(axis=-1) - 1, 0)
        d[np.arange(pos.shape[0]), excluded.argmax(axis=-1) + 1] = np.inf  # not itself
        ex_dist = np.where(has, d.min(axis=-1), np.nan)
    return {
        "d_min": out["d_min"],
        "d_max": out["d_max"],
        "colliding_pairs": out["colliding_pairs"] + contacts,
        "follower_colliding_pairs": out["colliding_pairs"],
        "leader_contacts": contacts,
        "separated": out["separated"],
        "leader_dist_mean": lead.mean(axis=-1) if excluded is None else
        np.where(excluded, 0.0, lead).sum(axis=-1) / np.maximum((~excluded).sum(axis=-1), 1),
        "leader_dist_max": lead.max(axis=-1) if excluded is None else np.where(excluded, -np.inf, lead).max(axis=-1),
        "order": _order(vel[:, 1:]),
        "union": out["union"],
        "excluded_contacts": ex_contacts,
        "excluded_dist_min": ex_dist,
        "d_min_scaled": d_min_scaled,
        "z_min": fol[..., 2].min(axis=-1),
        "floor_contacts": (fol[..., 2] <= floor_contact_m).sum(axis=-1),
    }


def flight_metrics(step: dict[str, np.ndarray], alive: np.ndarray, dt: float) -> dict[str, np.ndarray]:
    """Per-flight summaries of per-step metrics.

    Args:
        step: per-step metrics, each (T, E).
        alive: (T, E) bool, steps each flight actually flew.
        dt: control period [s].

    Returns:
        dict of (E,) arrays: ``collisions`` (onsets of a colliding-pair count increase, the leader
        included), ``follower_collisions`` (the same over follower pairs only, the paper's count),
        ``leader_contact_steps`` (steps with a follower within the collision distance of the leader),
        ``separations`` (onsets of separation), ``failed_collisions`` (onsets of contact with a
        failed follower, the leader included; 0 without a fault), ``failed_d_min`` (closest
        approach of any agent to the failed follower [m], inf without a fault), ``d_min``, ``d_max`` (extremes over the flight),
        ``d_min_scaled`` (the smallest collision-scaled distance, the leader included; < 1 collided),
        ``floor_contacts`` (onsets of a follower touching the floor), ``min_altitude_m`` (the lowest
        follower altitude over the flight [m]),
        ``mean_leader_distance_m``, ``max_leader_distance_m``, ``mean_order``, ``min_union``,
        ``duration_s``.
    """
    a = alive

    def onsets(count: np.ndarray) -> np.ndarray:  # (E,) increases of a per-step count over the flight
        c = np.where(a, count, 0)
        prev = np.vstack([np.zeros((1, c.shape[1]), c.dtype), c[:-1]])
        return np.maximum(c - prev, 0).sum(axis=0)

    steps = np.maximum(a.sum(axis=0), 1)

    def masked(x: np.ndarray, fill: float) -> np.ndarray:
        return np.where(a, x, fill)

    return {
        "collisions": onsets(step["colliding_pairs"]),
        "follower_collisions": onsets(step["follower_colliding_pairs"]),
        "leader_contact_steps": np.where(a, step["leader_contacts"] > 0, False).sum(axis=0),
        "separations": onsets(step["separated"]),
        "failed_collisions": (onsets(step["excluded_contacts"]) if "excluded_contacts" in step
                              else np.zeros(a.shape[1], dtype=np.int64)),
        "failed_d_min": (np.where(a & np.isfinite(step["excluded_dist_min"]), step["excluded_dist_min"], np.inf).min(axis=0)
                         if "excluded_dist_min" in step
                         else np.full(a.shape[1], np.inf)),
        "d_min": masked(step["d_min"], np.inf).min(axis=0),
        "d_max": masked(step["d_max"], -np.inf).max(axis=0),
        "mean_leader_distance_m": masked(step["leader_dist_mean"], 0.0).sum(axis=0) / steps,
        "max_leader_distance_m": masked(step["leader_dist_max"], -np.inf).max(axis=0),
        "mean_order": masked(step["order"], 0.0).sum(axis=0) / steps,
        "min_union": masked(step["union"], np.inf).min(axis=0),
        **({"d_min_scaled": masked(step["d_min_scaled"], np.inf).min(axis=0)} if "d_min_scaled" in step else {}),
        **({"floor_contacts": onsets(step["floor_contacts"]),
            "min_altitude_m": masked(step["z_min"], np.inf).min(axis=0)} if "z_min" in step else {}),
        "duration_s": a.sum(axis=0) * dt,
    }
