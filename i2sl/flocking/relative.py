"""What an expert sees of one follower's surroundings, and what it answers (shared by all experts).

An expert is a function ``(cfg, Surroundings) -> FlockingCommand`` of *relative* quantities
only: offsets and relative velocities of the candidate neighbours and of the leader, seen from
each follower. The oracle builds them from the true state (:func:`from_truth`); the sensor-inverted
baseline (:mod:`i2sl.control.inverted`) estimates them from each follower's own readings, so one
implementation of each expert serves both.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from i2sl.flocking.config import FlockingConfig
from i2sl.sim.neighbours import nearest


@dataclass(frozen=True, slots=True)
class FlockingCommand:
    """An expert's output for every follower.

    Attributes:
        migration: (E, F, 3) the leader-related term [m/s] (Reynolds: v_mig, eq. 4), the F1 label.
        reynolds: (E, F, 3) the neighbour-related terms [m/s] (Reynolds: v_sep + v_coh, eq. 2 + 3),
            the F2 label, unbounded.
        command: (E, F, 3) their min-norm-bounded sum (eq. 5) [m/s], what the expert flies.
        reynolds_sum: (E, F, 3) the part of ``reynolds`` that is a plain sum over neighbours (not
            divided by |N_i|) [m/s]; the rest, ``reynolds - reynolds_sum``, is a mean over them.
            The F2 label of ``model.pooling=split``, which pools each part as its expert does.
    """

    migration: np.ndarray
    reynolds: np.ndarray
    command: np.ndarray
    reynolds_sum: np.ndarray


@dataclass(frozen=True, slots=True)
class Surroundings:
    """Each follower's view of the others, relative to itself.

    Attributes:
        rel: (E, F, K, 3) r_ij = p_j - p_i of K candidate neighbours (followers) [m].
        mask: (E, F, K) bool, True where j is a follower other than i (before any radius).
        rel_vel: (E, F, K, 3) v_j - v_i [m/s] (zeros where unknown).
        to_leader: (E, F, 3) p_L - p_i [m].
        leader_vel: (E, F, 3) v_L - v_i [m/s].
    """

    rel: np.ndarray
    mask: np.ndarray
    rel_vel: np.ndarray
    to_leader: np.ndarray
    leader_vel: np.ndarray


def from_truth(cfg: FlockingConfig, pos: np.ndarray, vel: np.ndarray | None = None) -> Surroundings:
    """The surroundings of every follower from the true state (leader is agent 0).

    Every other follower is a candidate (eq. 1, O(F^2)) unless ``cfg.max_neighbours`` = k > 0 is
    smaller than F - 1: then only the k nearest followers within ``r_max_m`` (O(F k)).

    Args:
        cfg: the neighbour cut-off.
        pos: (E, N, 3) true positions [m].
        vel: (E, N, 3) true velocities [m/s]; None for zeros (position-only experts).
    """
    vel = np.zeros_like(pos) if vel is None else vel
    fol, fvel = pos[:, 1:, :], vel[:, 1:, :]  # (E, F, 3)
    f = fol.shape[1]
    k = cfg.neighbour_cap(f)
    if k:  # the k nearest followers within r_max_m
        nb = nearest(fol, k, cfg.r_max_m)
        w = np.arange(fol.shape[0])[:, None, None]
        rel = fol[w, nb.index] - fol[:, :, None, :]  # (E, F, k, 3)
        rel_vel = fvel[w, nb.index] - fvel[:, :, None, :]  # (E, F, k, 3)
        mask = nb.valid
    else:  # every other follower (eq. 1 as in the paper)
        rel = fol[:, None, :, :] - fol[:, :, None, :]  # (E, F, F, 3) [e, i, j] = p_j - p_i
        rel_vel = fvel[:, None, :, :] - fvel[:, :, None, :]  # (E, F, F, 3) v_j - v_i
        mask = np.broadcast_to(~np.eye(f, dtype=bool), rel.shape[:3])
    return Surroundings(rel=rel, mask=mask, rel_vel=rel_vel, to_leader=pos[:, :1, :] - fol,
                        leader_vel=vel[:, :1, :] - fvel)


def neighbour_mask(cfg: FlockingConfig, s: Surroundings) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 1: the neighbours within ``r_max_m`` (coincident agents have no direction).

    Returns:
        (E, F, K) bool neighbours and (E, F, K) |r_ij|^2 [m^2].
    """
    d2 = np.einsum("efkc,efkc->efk", s.rel, s.rel)  # (E, F, K) |r_ij|^2
    return s.mask & (d2 < cfg.r_max_m**2) & (d2 > 0.0), d2
