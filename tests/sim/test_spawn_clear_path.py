"""Random spawns keep the leader's head-start path clear (a follower on it would be hit)."""

import numpy as np

from i2sl.sim.config import SwarmConfig
from i2sl.sim.spawn import segment_distance, spawn


def test_no_follower_spawns_on_the_head_start_path() -> None:
    swarm = SwarmConfig(spawn="random")
    path = np.array([0.0, -5.0, 0.0])
    pos, _ = spawn(400, swarm, 45.0, np.random.default_rng(0), clear_path_m=path)
    d = segment_distance(pos[:, 1:, :2], path[:2])  # (E, F)
    assert d.min() >= swarm.random_min_gap_m
    free, _ = spawn(400, swarm, 45.0, np.random.default_rng(0))
    assert segment_distance(free[:, 1:, :2], path[:2]).min() < swarm.random_min_gap_m  # the rule binds


def testsegment_distance_by_hand() -> None:
    seg = np.array([0.0, -5.0])
    pts = np.array([[1.0, -2.0], [0.0, 1.0], [0.0, -7.0], [-3.0, -5.0]])
    np.testing.assert_allclose(segment_distance(pts, seg), [1.0, 1.0, 2.0, 3.0])
