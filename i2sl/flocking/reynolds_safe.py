"""Reynolds made safe for any swarm size: the leader repels, and repulsion is not diluted.

The paper's model (eq. 1-5, :mod:`i2sl.flocking.reynolds`) with two changes (issue 9):

    N_i      = {j follower, j != i, |r_ij| < r_max}                                  (eq. 1)
    v_sep    = -k_sep sum_{j in N_i, |r_ij| < r_sep} r_ij / |r_ij|^2     (eq. 2 without 1/|N_i|)
    v_coh    =  k_coh / |N_i| sum_{j in N_i} r_ij                                    (eq. 3)
    v_sep,L  = -k_sep_leader r_iL / |r_iL|^2          (the leader is a separation neighbour)
    v_mig    =  k_mig r_iL / |r_iL|                                                  (eq. 4)
    v_i      =  clamp_{v_max}(v_mig + v_sep,L + v_sep + v_coh)                       (eq. 5)

with r_ij = p_j - p_i and r_iL = p_L - p_i. The repulsion of the nearest neighbour no longer
fades as |N_i| grows (the paper's oracle collides at F = 10 and 20 from the line spawn); r_sep
keeps the sum local, so far followers do not add up into a push that spreads a big swarm. A
follower stops short of a hovering leader where k_sep_leader / r = k_mig, r = k_sep_leader / k_mig.

Labels: migration (F1) = v_mig + v_sep,L, everything the leader's reading decides; reynolds (F2)
= v_sep + v_coh.
"""

from __future__ import annotations

import numpy as np

from i2sl.flocking.config import FlockingConfig
from i2sl.flocking.relative import FlockingCommand, Surroundings, neighbour_mask
from i2sl.geometry import clamp_norm


def reynolds_safe_expert(cfg: FlockingConfig, s: Surroundings) -> FlockingCommand:
    """The safe Reynolds model on each follower's surroundings (positions only).

    Args:
        cfg: ``cfg.reynolds_safe`` gains, ``r_max_m`` and ``vmax_ms``.
        s: surroundings (E, F, K, ...) of every follower.
    """
    p = cfg.reynolds_safe
    nb, d2 = neighbour_mask(cfg, s)  # (E, F, K) eq. 1
    count = nb.sum(axis=-1, keepdims=True)  # (E, F, 1) |N_i|
    close = nb & (d2 < p.r_sep_m**2)  # (E, F, K) neighbours that repel
    inv = np.where(close, 1.0 / np.where(close, d2, 1.0), 0.0)  # (E, F, K) 1/|r_ij|^2
    sep = -p.k_sep * np.einsum("efk,efkc->efc", inv, s.rel)  # (E, F, 3) eq. 2 without 1/|N_i|
    coh = p.k_coh * np.einsum("efk,efkc->efc", nb / np.maximum(count, 1), s.rel)  # (E, F, 3) eq. 3
    dl2 = np.maximum(np.einsum("efc,efc->ef", s.to_leader, s.to_leader), 1e-18)[..., None]  # (E, F, 1) |r_iL|^2
    sep_l = -p.k_sep_leader * s.to_leader / dl2  # (E, F, 3) leader separation
    mig = p.k_mig * s.to_leader / np.sqrt(dl2)  # (E, F, 3) eq. 4
    f1, f2 = mig + sep_l, sep + coh
    return FlockingCommand(migration=f1, reynolds=f2, command=clamp_norm(f1 + f2, cfg.vmax_ms), reynolds_sum=sep)
