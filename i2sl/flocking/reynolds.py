"""The oracle pi*: the leader-follower Reynolds model of the paper, eq. 1-5 (batched)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from i2sl.flocking.config import FlockingConfig
from i2sl.geometry import clamp_norm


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


def flocking_command(cfg: FlockingConfig, pos: np.ndarray) -> FlockingCommand:
    """The oracle for all followers of all worlds (leader is agent 0, never a neighbour).

    Args:
        cfg: gains and bounds.
        pos: (E, N, 3) true positions [m].
    """
    fol = pos[:, 1:, :]  # (E, F, 3)
    rel = fol[:, None, :, :] - fol[:, :, None, :]  # (E, F, F, 3) [e, i, j] = p_j - p_i
    f = fol.shape[1]
    mask = np.broadcast_to(~np.eye(f, dtype=bool), rel.shape[:3])
    rey = reynolds_terms(cfg, rel, mask)
    mig = migration_term(cfg, pos[:, :1, :] - fol)
    return FlockingCommand(migration=mig, reynolds=rey, command=clamp_norm(mig + rey, cfg.vmax_ms))
