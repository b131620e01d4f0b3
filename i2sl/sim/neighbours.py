"""k nearest neighbours of every agent in E worlds on a spatial grid (numpy only, exact).

For swarms where all pairs (O(N^2)) are too many: the oracle, the sensor and the big-swarm
metrics look at the k nearest agents within a radius instead (``flocking.max_neighbours``).

Method (a cell list, as in molecular dynamics): agents are binned into cubic cells of side h,
sorted by cell key, and each agent's candidates are the agents of its 27 surrounding cells; every
agent closer than h is among them. An agent's answer is exact once its k-th candidate is closer
than h (or h covers the radius, or the whole world); the others are searched again with 2h. The
first h is the 90th percentile of the k-th neighbour distance of a few sampled agents, so most
agents finish in the first pass. Cost is about N log N (the sort) plus N times the candidates per
agent (a few k at the swarm's density), not N^2.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np

_SAMPLES = 16  # agents per world whose k-th neighbour distance sets the first cell size
_OFFSETS = np.stack(np.meshgrid([-1, 0, 1], [-1, 0, 1], [-1, 0, 1], indexing="ij"), -1).reshape(27, 3)


@dataclass(frozen=True, slots=True)
class Neighbours:
    """The k nearest other agents of every agent, nearest first.

    Attributes:
        index: (E, M, k) int64 agent index within the world; 0 where ``valid`` is False.
        dist: (E, M, k) distance [m]; inf where ``valid`` is False.
        valid: (E, M, k) bool; False past the last neighbour within the radius.
    """

    index: np.ndarray
    dist: np.ndarray
    valid: np.ndarray


def _first_cell_size(pos: np.ndarray, k: int) -> np.ndarray:
    """(E,) cell side [m]: 90th percentile of the k-th neighbour distance of sampled agents."""
    e, m, _ = pos.shape
    pick = np.unique(np.linspace(0, m - 1, min(_SAMPLES, m)).astype(np.int64))
    d2 = np.zeros((e, pick.size, m))
    for c in range(3):
        x = pos[:, :, c]
        d2 += np.square(x[:, pick, None] - x[:, None, :])  # (E, S, M)
    j = min(k, m - 1)  # index 0 is the sampled agent itself
    kth = np.sqrt(np.partition(d2, j, axis=-1)[..., j])
    h = np.quantile(kth, 0.9, axis=-1)
    return np.where(np.isfinite(h) & (h > 0), h, 1.0)


def _cell_keys(cells: np.ndarray, world: np.ndarray, dims: np.ndarray) -> np.ndarray:
    """int64 key of integer cell coordinates (P, 3) (>= 0) in world ``world`` (P,)."""
    return ((world * dims[0] + cells[:, 0]) * dims[1] + cells[:, 1]) * dims[2] + cells[:, 2]


def _search(flat: np.ndarray, coords: tuple[np.ndarray, ...], world: np.ndarray, query: np.ndarray,
            h: np.ndarray, k: int, radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One grid pass: the k nearest candidates of ``query`` among their 27 cells of side h.

    Args:
        flat: (P, 3) positions of all agents of all worlds [m].
        coords: x, y, z of ``flat``, each (P,) contiguous [m].
        world: (P,) world of each agent.
        query: (Q,) flat indices of the agents to answer.
        h: (E,) cell side per world [m].
        k: neighbours wanted.
        radius: neighbours must be closer than this [m].

    Returns:
        index (Q, k) flat neighbour index (-1 where none), dist (Q, k) [m] (inf where none), and
        (Q,) bool: the answer is exact (k-th neighbour closer than h, or h covers the radius).
    """
    cells = np.floor(flat / h[world][:, None]).astype(np.int64)  # (P, 3)
    e = h.shape[0]
    lo = cells.reshape(e, -1, 3).min(axis=1)  # (E, 3); agents are stored world by world
    cells -= lo[world] - 1  # >= 1, so the 27 neighbours of any cell are >= 0
    dims = cells.max(axis=0) + 2  # (3,) shared by every world
    if float(e) * float(np.prod(dims.astype(float))) > 2.0**62:  # keys would overflow: coarser cells
        return (np.full((query.size, k), -1, dtype=np.int64), np.full((query.size, k), np.inf),
                np.zeros(query.size, dtype=bool))
    keys = _cell_keys(cells, world, dims)
    order = np.argsort(keys, kind="stable")
    ukeys, starts, counts = np.unique(keys[order], return_index=True, return_counts=True)
    shift = (_OFFSETS[:, 0] * dims[1] + _OFFSETS[:, 1]) * dims[2] + _OFFSETS[:, 2]  # (27,)
    near = keys[query][:, None] + shift  # (Q, 27) keys of the surrounding cells
    slot = np.minimum(np.searchsorted(ukeys, near), ukeys.size - 1)
    hit = ukeys[slot] == near
    cnt = np.where(hit, counts[slot], 0).ravel()  # (Q * 27,)
    first = np.where(hit, starts[slot], 0).ravel()
    per_query = cnt.reshape(-1, 27).sum(axis=1)  # (Q,) candidates of each query
    total = int(per_query.sum())
    begin = np.cumsum(cnt) - cnt
    cand = order[np.repeat(first - begin, cnt) + np.arange(total)]  # (T,) flat agent index
    me = np.repeat(query, per_query)  # (T,) the query each candidate belongs to
    d2 = np.zeros(total)
    for axis in coords:  # squared distance, one coordinate array at a time
        diff = axis[cand]
        diff -= axis[me]
        diff *= diff
        d2 += diff
    d2[cand == me] = np.inf  # not itself
    if np.isfinite(radius):
        d2[~(d2 < radius * radius)] = np.inf
    width = max(int(per_query.max(initial=0)), k)
    row_start = np.arange(query.size) * width - (np.cumsum(per_query) - per_query)
    slot_flat = np.repeat(row_start, per_query) + np.arange(total)  # (T,) slot in the padded rows
    pad_d2 = np.full((query.size, width), np.inf)  # (Q, W) candidates padded with inf
    pad_i = np.full((query.size, width), -1, dtype=np.int64)
    pad_d2.ravel()[slot_flat] = d2
    pad_i.ravel()[slot_flat] = cand
    if width > k:  # the k smallest per row, then nearest first
        part = np.argpartition(pad_d2, k - 1, axis=1)[:, :k]
        pad_d2 = np.take_along_axis(pad_d2, part, axis=1)
        pad_i = np.take_along_axis(pad_i, part, axis=1)
    srt = np.argsort(pad_d2, axis=1, kind="stable")
    d2k = np.take_along_axis(pad_d2, srt, axis=1)
    index = np.where(np.isfinite(d2k), np.take_along_axis(pad_i, srt, axis=1), -1)
    dist = np.sqrt(d2k)
    hq = h[world[query]]
    exact = (dist[:, -1] <= hq) | (hq >= radius)
    return index, dist, exact


_last = threading.local()  # the previous call of this thread: (k, radius, positions copy, answer)


def nearest(pos: np.ndarray, k: int, radius: float = np.inf) -> Neighbours:
    """The k nearest other agents within ``radius`` of every agent of every world (exact).

    The sensor, the oracle and the metrics of one control step all ask for the same positions;
    the answer to the previous call of the thread is reused when the positions are equal (a value
    comparison, so the function stays pure). The returned arrays are read-only.

    Args:
        pos: (E, M, 3) positions [m].
        k: neighbours per agent (>= 1).
        radius: only agents closer than this count [m].

    Returns:
        :class:`Neighbours` (E, M, k), nearest first (deterministic for equal inputs).
    """
    prev = getattr(_last, "value", None)
    if prev is not None and prev[0] == k and prev[1] == radius and prev[2].shape == pos.shape \
            and np.array_equal(prev[2], pos):
        return prev[3]
    out = _nearest(pos, k, radius)
    _last.value = (k, radius, np.array(pos, dtype=float), out)
    return out


def _nearest(pos: np.ndarray, k: int, radius: float) -> Neighbours:
    e, m, _ = pos.shape
    if k < 1:
        raise ValueError(f"k={k}: must be >= 1")
    if not np.isfinite(pos).all():
        raise ValueError("nearest: positions must be finite")
    flat = np.ascontiguousarray(pos, dtype=float).reshape(e * m, 3)
    world = np.repeat(np.arange(e), m)
    coords = tuple(np.ascontiguousarray(flat[:, c]) for c in range(3))
    index = np.full((e * m, k), -1, dtype=np.int64)
    dist = np.full((e * m, k), np.inf)
    if m > 1:
        extent = np.ptp(pos, axis=1).max(axis=-1)  # (E,) a cell this large holds the whole world
        h = np.minimum(_first_cell_size(pos, k), np.maximum(extent, 1e-9) * 1.001)
        todo = np.arange(e * m)
        while todo.size:
            idx, d, exact = _search(flat, coords, world, todo, h, k, radius)
            exact |= h[world[todo]] >= extent[world[todo]]  # 27 cells of this size cover the world
            index[todo[exact]], dist[todo[exact]] = idx[exact], d[exact]
            todo = todo[~exact]
            h = np.where(np.isin(np.arange(e), world[todo]), h * 2.0, h)
    valid = index >= 0
    local = np.where(valid, index - world[:, None] * m, 0)
    out = Neighbours(index=local.reshape(e, m, k), dist=dist.reshape(e, m, k), valid=valid.reshape(e, m, k))
    for a in (out.index, out.dist, out.valid):
        a.setflags(write=False)
    return out
