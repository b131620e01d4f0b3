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


def test_floor_contacts_count_followers_at_the_floor_not_the_leader():
    pos = np.array([[[0.0, 0, 0.0], [1, 0, 0.01], [2, 0, 0.5], [3, 0, 0.0]]])  # leader and f3 on the floor
    m = step_metrics(pos, np.zeros_like(pos), 0.5, 30.0)
    assert m["floor_contacts"][0] == 1 and m["z_min"][0] == 0.0  # the default: where the floor stops it
    m = step_metrics(pos, np.zeros_like(pos), 0.5, 30.0, floor_contact_m=0.0145)
    assert m["floor_contacts"][0] == 2  # f1's centre at 1 cm, within half a Crazyflie's height
    low = np.array([[[0.0, 0, 1.0], [1, 0, 0.3], [2, 0, 0.0], [3, 0, 1.0]]])
    high = low.copy()
    high[0, 2, 2] = 0.4
    step = {k: np.stack([v1, v2, v3]) for k, v1, v2, v3 in
            [(k, *(step_metrics(p, np.zeros_like(p), 0.5, 30.0)[k] for p in (low, high, low)))
             for k in step_metrics(low, np.zeros_like(low), 0.5, 30.0)]}
    fm = flight_metrics(step, np.ones((3, 1), dtype=bool), 0.1)
    assert fm["floor_contacts"][0] == 2 and fm["min_altitude_m"][0] == 0.0  # two touch-downs


def test_a_floor_contact_is_a_bad_flight_and_misses_the_bar():
    import pandas as pd

    from i2sl.workflow.evaluation.worst import is_bad, meets_bar
    df = pd.DataFrame({"collisions": [0, 0], "separations": [0, 0], "floor_contacts": [0, 3]})
    assert is_bad(df).tolist() == [False, True]
    assert is_bad(df.drop(columns="floor_contacts")).tolist() == [False, False]  # a file from before
    s = pd.DataFrame({"collision_flights": [0, 0], "separation_flights": [0, 0], "floor_flights": [0, 1],
                      "d_min_vs_oracle": [0.0, 0.0], "d_max_vs_oracle": [0.0, 0.0]})
    assert meets_bar(s).tolist() == [True, False]


def test_the_floor_guard_lifts_a_low_follower_only() -> None:
    from i2sl.config.compose import load_config
    from i2sl.sim.dynamics import floor_guard, sanitize_setpoint
    from i2sl.sim.state import make_params

    cfg = load_config(["platform=crazyflie"])[0]
    p = make_params(cfg.sim, cfg.swarm, 0.3)
    assert p.floor_guard_m == 0.5
    f = cfg.swarm.agents - 1
    pos = np.ones((1, f + 1, 3))
    pos[0, 0, 2] = 0.1  # the leader low: not guarded
    pos[0, 1, 2] = 0.4  # a follower below the guard
    pos[0, 2, 2] = 0.0  # one on the floor
    sp, _ = sanitize_setpoint(np.full((1, f + 1, 3), [0.0, 0.0, -0.3]), p, pos)
    assert sp[0, 0, 2] == -0.3 and sp[0, 3, 2] == -0.3  # the leader and a follower at 1 m fly as asked
    assert abs(sp[0, 1, 2] - 0.45 * (1 / 0.4 - 1 / 0.5)) < 1e-12
    assert abs(sp[0, 2, 2] - 0.3) < 1e-12  # at most the follower's speed limit
    assert np.all(np.isinf(floor_guard(np.full((1, f), 0.2), make_params(load_config([])[0].sim, cfg.swarm, 0.3))))


def test_the_worst_flights_name_a_floor_contact() -> None:
    import pandas as pd

    from i2sl.workflow.evaluation.worst import worst_flights
    df = pd.DataFrame({"controller": ["learned"] * 3, "experiment": ["zigzag"] * 3, "spawn": ["line"] * 3,
                       "flight": [0, 1, 2], "seed": [0] * 3, "d_min": [0.3, 0.31, 0.29], "d_max": [3.0] * 3,
                       "collisions": [0, 0, 0], "separations": [0, 0, 0], "floor_contacts": [0, 2, 0],
                       "end_reason": ["time"] * 3})
    w = worst_flights(df, lowest=1)
    assert w.iloc[0].flight == 1 and w.iloc[0].why == "floor contact"  # the bad one first
