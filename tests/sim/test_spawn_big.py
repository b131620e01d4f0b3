"""The random spawn grows its disc for big swarms and keeps the gap and the leader's path clear."""

from __future__ import annotations

import numpy as np

from i2sl.rollout.config import LeaderConfig
from i2sl.rollout.pilot import head_start_path
from i2sl.sim.config import SwarmConfig
from i2sl.sim.spawn import path_distance, spawn


def test_disc_is_unchanged_up_to_50_followers_and_grows_past() -> None:
    assert SwarmConfig(followers=6).spawn_radius_m == 8.0
    assert SwarmConfig(followers=50).spawn_radius_m == 8.0
    big = SwarmConfig(followers=1000)
    assert abs(np.pi * big.spawn_radius_m**2 - 1000 * big.random_area_m2) < 1e-6
    assert SwarmConfig(followers=1000, random_area_m2=0.0).spawn_radius_m == 8.0


def test_300_followers_keep_the_gap_and_the_path_clearance() -> None:
    swarm = SwarmConfig(followers=300, spawn="random")
    path = head_start_path(LeaderConfig(pilot="zigzag"))
    pos, line = spawn(2, swarm, 45.0, np.random.default_rng(0), clear_path_m=path)
    assert not line.any() and np.isfinite(pos).all()
    xy = pos[..., :2]
    d = np.linalg.norm(xy[:, :, None] - xy[:, None], axis=-1)
    d[:, np.arange(301), np.arange(301)] = np.inf
    assert d.min() >= swarm.random_min_gap_m
    assert path_distance(xy[:, 1:], np.asarray(path)[..., :2]).min() >= swarm.path_clearance_m
    assert np.linalg.norm(xy, axis=-1).max() <= swarm.spawn_radius_m
    again, _ = spawn(2, swarm, 45.0, np.random.default_rng(0), clear_path_m=path)
    np.testing.assert_array_equal(again, pos)
