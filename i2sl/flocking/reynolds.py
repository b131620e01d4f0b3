"""The paper's expert pi*: the leader-follower Reynolds model, eq. 1-5 (batched).

    N_i   = {j follower, j != i, |r_ij| < r_max}                               (eq. 1)
    v_sep = -k_sep / |N_i| sum_{j in N_i} r_ij / |r_ij|^2                       (eq. 2)
    v_coh =  k_coh / |N_i| sum_{j in N_i} r_ij                                  (eq. 3)
    v_mig =  k_mig (p_L - p_i) / |p_L - p_i|                                    (eq. 4)
    v_i   =  (v_sep + v_coh + v_mig) min(1, v_max / |v_sep + v_coh + v_mig|)   (eq. 5)

with r_ij = p_j - p_i. The leader is never a neighbour (eq. 1), so nothing keeps a follower off
it; and v_sep is divided by |N_i|, so repulsion fades as the swarm grows (see
:mod:`i2sl.flocking.reynolds_safe`). Every follower is a candidate neighbour of every other
(O(F^2) per world) unless ``FlockingConfig.max_neighbours`` = k > 0 is smaller than F - 1 (see
:func:`i2sl.flocking.relative.from_truth`). The default keeps the paper's model bit for bit.
"""

from __future__ import annotations

import numpy as np

from i2sl.flocking.config import FlockingConfig
from i2sl.flocking.relative import FlockingCommand, Surroundings, from_truth
from i2sl.geometry import clamp_norm

__all__ = ["FlockingCommand", "flocking_command", "migration_term", "reynolds_expert", "reynolds_terms"]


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


def reynolds_expert(cfg: FlockingConfig, s: Surroundings) -> FlockingCommand:
    """Eq. 1-5 on each follower's surroundings (positions only; velocities are not read)."""
    rey = reynolds_terms(cfg, s.rel, s.mask)  # (E, F, 3) eq. 2 + 3
    mig = migration_term(cfg, s.to_leader)  # (E, F, 3) eq. 4
    return FlockingCommand(migration=mig, reynolds=rey, command=clamp_norm(mig + rey, cfg.vmax_ms),  # eq. 5
                           reynolds_sum=np.zeros_like(rey))  # eq. 2 and 3 both divide by |N_i|


def flocking_command(cfg: FlockingConfig, pos: np.ndarray) -> FlockingCommand:
    """The paper's oracle for all followers of all worlds from true positions (leader is agent 0).

    A pure function of its arguments. To fly or label with the configured expert (which may need
    velocities) use :func:`i2sl.flocking.experts.expert_command`.

    Args:
        cfg: gains, bounds and the neighbour cut-off.
        pos: (E, N, 3) true positions [m].
    """
    return reynolds_expert(cfg, from_truth(cfg, pos))
