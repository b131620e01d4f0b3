"""The random pilot's head start keeps clear of the hovering followers."""

import numpy as np

from i2sl.rollout.config import LeaderConfig
from i2sl.rollout.pilot import make_pilot
from i2sl.sim.spawn import segment_distance


def test_random_head_start_avoids_followers_and_is_deterministic() -> None:
    cfg = LeaderConfig(pilot="random", speed_ms=1.0, head_start_s=5.0, turn_every_s=10.0)
    e = 200
    rng = np.random.default_rng(0)
    start = np.zeros((e, 3))
    followers = np.zeros((e, 6, 3))
    followers[:, :, 1] = np.arange(1, 7)  # the line spawn: +y is blocked
    followers[:, 0, :2] = rng.normal(size=(e, 2)) * 2  # and one random follower per world
    p = make_pilot(cfg, start, np.random.default_rng(1), followers=followers, gap_m=1.0)
    first = p.waypoints[:, 0, :2]
    head = first / np.linalg.norm(first, axis=-1, keepdims=True) * 5.0
    d = segment_distance(followers[..., :2], head[:, None, :])  # (E, F)
    reachable = (np.linalg.norm(followers[..., :2], axis=-1) >= 1.0).all(axis=1)  # no follower on the start
    assert reachable.mean() > 0.8
    assert (d[reachable] >= 1.0).all()  # every such world has a clear head start
    free = make_pilot(cfg, start, np.random.default_rng(1))
    hd = free.waypoints[:, 0, :2] / np.linalg.norm(free.waypoints[:, 0, :2], axis=-1, keepdims=True) * 5.0
    assert (segment_distance(followers[..., :2], hd[:, None, :]) < 1.0).any()  # the rule binds
    again = make_pilot(cfg, start, np.random.default_rng(1), followers=followers, gap_m=1.0)
    np.testing.assert_array_equal(again.waypoints, p.waypoints)
    legs = np.diff(p.waypoints, axis=1)
    np.testing.assert_allclose(np.linalg.norm(legs, axis=-1), np.linalg.norm(np.diff(free.waypoints, axis=1), axis=-1))
