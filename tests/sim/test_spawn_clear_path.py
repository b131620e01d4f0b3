"""Random spawns keep the leader's head-start path clear (a follower on it would be hit)."""

import numpy as np

from i2sl.sim.config import SwarmConfig
from i2sl.sim.spawn import path_distance, segment_distance, spawn


def test_no_follower_spawns_on_the_head_start_path() -> None:
    swarm = SwarmConfig(spawn="random")
    path = np.array([[0.0, -5.0, 0.0], [-5.0, -5.0, 0.0]])  # the zigzag's head start and first leg
    pos, _ = spawn(400, swarm, 45.0, np.random.default_rng(0), clear_path_m=path)
    d = path_distance(pos[:, 1:, :2], path[:, :2])  # (E, F)
    assert d.min() >= swarm.path_clearance_m
    free, _ = spawn(400, swarm, 45.0, np.random.default_rng(0))
    assert path_distance(free[:, 1:, :2], path[:, :2]).min() < swarm.path_clearance_m  # the rule binds


def test_path_distance_by_hand() -> None:
    path = np.array([[0.0, -5.0], [-5.0, -5.0]])
    pts = np.array([[1.0, -2.0], [-2.0, -6.0], [-7.0, -5.0], [-1.0, -1.0]])
    np.testing.assert_allclose(path_distance(pts, path), [1.0, 1.0, 2.0, 1.0])


def test_the_zigzag_clear_path_is_its_first_ten_seconds() -> None:
    from i2sl.rollout.config import LeaderConfig
    from i2sl.rollout.pilot import head_start_path

    p = head_start_path(LeaderConfig(pilot="zigzag", speed_ms=1.0, head_start_s=5.0))
    np.testing.assert_allclose(p, [[0.0, -5.0, 0.0], [-5.0, -5.0, 0.0]])  # 5 m of -y, then 5 m of the -x leg
    assert head_start_path(LeaderConfig(pilot="random")) is None


def test_segment_distance_by_hand() -> None:
    seg = np.array([0.0, -5.0])
    pts = np.array([[1.0, -2.0], [0.0, 1.0], [0.0, -7.0], [-3.0, -5.0]])
    np.testing.assert_allclose(segment_distance(pts, seg), [1.0, 1.0, 2.0, 3.0])
