"""The oracle pi*: the leader-follower Reynolds model of the paper, eq. 1-5 (batched).

Every follower is a candidate neighbour of every other (eq. 1, the paper, O(F^2) per world)
unless ``FlockingConfig.max_neighbours`` = k > 0 is smaller than F - 1: then only its k nearest
followers within ``r_max_m`` count (a topological neighbourhood, found on a spatial grid by
:func:`i2sl.sim.neighbours.nearest`, O(F k) per world), which is what lets worlds of hundreds or
thousands of agents run. The default (0) keeps the paper's model bit for bit.
"""

from __future__ import annotations

import dataclasses
import threading
from dataclasses import dataclass

import numpy as np

from i2sl.flocking.config import FlockingConfig
from i2sl.geometry import clamp_norm
from i2sl.sim.neighbours import nearest


@dataclass(frozen=True, slots=True)
class FlockingCommand:
    """The oracle's output for every follower.

    Attributes:
        migration: (E, F, 3) v_mig [m/s] (eq. 4), the F1 label.
        reynolds: (E, F, 3) v_sep + v_coh [m/s] (eq. 2 + 3), the F2 label, unbounded.
        command: (E, F, 3) min-norm-bounded sum (eq. 5) [m/s], what the oracle flies.
    """

    migration: np.ndarray
    reynolds: np.ndarray
    command: np.ndarray


def reynolds_terms(cfg: FlockingConfig, rel: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """v_sep + v_coh of eq. 2-3 from relative positions of candidate neighbours.

    Args:
        cfg: gains.
        rel: (E, F, K, 3) r_ij = p_j - p_i of K candidate neighbours [m].
        mask: (E, F, K) bool, True where j is a follower other than i (eq. 1 before the radius).

    Returns:
        (E, F, 3) Reynolds velocity [m/s]; zero for a follower without neighbours.
    """
    d2 = np.einsum("efkc,efkc->efk", rel, rel)  # (E, F, K) |r_ij|^2
    nb = mask & (d2 < cfg.r_max_m**2) & (d2 > 0.0)  # eq. 1 (coincident agents have no direction)
    count = nb.sum(axis=-1, keepdims=True)  # (E, F, 1) |N_i|
    w = nb / np.maximum(count, 1)  # (E, F, K) 1/|N_i| on neighbours
    inv = np.where(nb, 1.0 / np.where(nb, d2, 1.0), 0.0)  # (E, F, K) 1/|r_ij|^2
    sep = -cfg.k_sep * np.einsum("efk,efkc->efc", w * inv, rel)  # eq. 2
    coh = cfg.k_coh * np.einsum("efk,efkc->efc", w, rel)  # eq. 3
    return sep + coh


def migration_term(cfg: FlockingConfig, to_leader: np.ndarray) -> np.ndarray:
    """v_mig of eq. 4: unit vector to the live leader position times k_mig.

    Args:
        cfg: gains.
        to_leader: (E, F, 3) p_leader - p_i [m].
    """
    n = np.linalg.norm(to_leader, axis=-1, keepdims=True)
    return cfg.k_mig * to_leader / np.maximum(n, 1e-9)


_last = threading.local()  # the previous call of this thread: (config values, positions copy, answer)


def flocking_command(cfg: FlockingConfig, pos: np.ndarray) -> FlockingCommand:
    """The oracle for all followers of all worlds (leader is agent 0, never a neighbour).

    While collecting, the executed expert and the labeller ask for the oracle of the same
    positions at every step; the answer to the previous call of the thread is reused when the
    config and the positions are equal (compared by value, so the function stays pure). The
    returned arrays are read-only.

    Args:
        cfg: gains, bounds and the neighbour cut-off.
        pos: (E, N, 3) true positions [m].
    """
    key = dataclasses.astuple(cfg)
    prev = getattr(_last, "value", None)
    if prev is not None and prev[0] == key and prev[1].shape == pos.shape and np.array_equal(prev[1], pos):
        return prev[2]
    out = _flocking_command(cfg, pos)
    for a in (out.migration, out.reynolds, out.command):
        a.setflags(write=False)
    _last.value = (key, np.array(pos, dtype=float), out)
    return out


def _flocking_command(cfg: FlockingConfig, pos: np.ndarray) -> FlockingCommand:
    fol = pos[:, 1:, :]  # (E, F, 3)
    f = fol.shape[1]
    k = cfg.neighbour_cap(f)
    if k:  # the k nearest followers within r_max_m
        nb = nearest(fol, k, cfg.r_max_m)
        rel = fol[np.arange(fol.shape[0])[:, None, None], nb.index] - fol[:, :, None, :]  # (E, F, k, 3)
        mask = nb.valid
    else:  # every other follower (eq. 1 as in the paper)
        rel = fol[:, None, :, :] - fol[:, :, None, :]  # (E, F, F, 3) [e, i, j] = p_j - p_i
        mask = np.broadcast_to(~np.eye(f, dtype=bool), rel.shape[:3])
    rey = reynolds_terms(cfg, rel, mask)
    mig = migration_term(cfg, pos[:, :1, :] - fol)
    return FlockingCommand(migration=mig, reynolds=rey, command=clamp_norm(mig + rey, cfg.vmax_ms))
