"""Swarm metrics: one definition each."""

import numpy as np

from i2sl.sim.metrics import flight_metrics, step_metrics


def test_dmin_dmax_exclude_leader_and_collisions_count_the_leader():
    pos = np.array([[[0.0, 0, 0], [0.2, 0, 0], [3, 0, 0], [3.3, 0, 0]]])  # leader touches f1
    m = step_metrics(pos, np.zeros_like(pos), 0.5, 30.0)
    assert m["d_min"][0] == np.float64(0.3).round(12) or abs(m["d_min"][0] - 0.3) < 1e-12
    assert abs(m["d_max"][0] - 3.1) < 1e-12
    assert m["colliding_pairs"][0] == 2  # leader-f1 and f2-f3
    assert m["follower_colliding_pairs"][0] == 1  # f2-f3 only (the paper's count)
    assert m["leader_contacts"][0] == 1


def test_a_follower_on_the_leader_alone_is_a_collision_and_ends_nothing_among_followers():
    pos = np.array([[[0.0, 0, 0], [0.3, 0, 0], [3, 0, 0], [6, 0, 0]]])
    m = step_metrics(pos, np.zeros_like(pos), 0.5, 30.0)
    assert m["colliding_pairs"][0] == 1 and m["follower_colliding_pairs"][0] == 0


def test_union_counts_components():
    pos = np.array([[[0.0, 0, 0], [0, 0, 0], [10, 0, 0], [100, 0, 0], [105, 0, 0]]])
    m = step_metrics(pos, np.zeros_like(pos), 0.5, 30.0)
    # followers: {f1, f2} and {f3, f4}: 2 components of 4 -> (4 - 2) / 3
    assert abs(m["union"][0] - 2 / 3) < 1e-12
    assert m["separated"][0] == 1


def test_order_is_one_when_aligned():
    pos = np.random.default_rng(0).normal(size=(1, 4, 3)) * 5
    vel = np.tile([1.0, 0.5, 0.0], (1, 4, 1))
    assert abs(step_metrics(pos, vel, 0.5, 30.0)["order"][0] - 1.0) < 1e-12


def test_flight_metrics_count_onsets_and_respect_alive():
    cp = np.array([[0], [1], [1], [0], [2], [5]])
    step = {k: np.zeros((6, 1)) for k in ("d_min", "d_max", "leader_contacts", "leader_dist_mean",
                                          "leader_dist_max", "order", "union")}
    step["colliding_pairs"] = cp
    step["follower_colliding_pairs"] = np.minimum(cp, 1)
    step["separated"] = np.zeros((6, 1), dtype=int)
    alive = np.array([[True]] * 5 + [[False]])
    fm = flight_metrics(step, alive, 0.1)
    assert fm["collisions"][0] == 1 + 2  # onset at k=1 (+1) and k=4 (+2); k=5 is not flown
    assert fm["follower_collisions"][0] == 2  # onsets at k=1 and k=4
    assert abs(fm["duration_s"][0] - 0.5) < 1e-12
