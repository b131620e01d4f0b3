"""Per-step metrics: the cheap forms equal the all-pairs definitions; big swarms stay within bounds."""

import numpy as np
import pytest

from i2sl.sim.metrics import _components, _directions, pair_distances, step_metrics
from i2sl.sim.neighbours import nearest


def _reference(pos, vel, collision_m, separation_m):
    """The definitions over all (E, N, N) pairs, as the module first wrote them."""
    d = pair_distances(pos)
    f = pos.shape[1] - 1
    fu = np.triu_indices(f, k=1)
    fd = d[:, 1:, 1:][:, fu[0], fu[1]]
    lead = d[:, 0, 1:]
    v = vel[:, 1:, :]
    speed = np.linalg.norm(v, axis=-1)
    unit = v / np.maximum(speed, 1e-9)[..., None]
    cos = np.einsum("eic,ejc->eij", unit, unit)[:, fu[0], fu[1]]
    moving = (speed[:, fu[0]] > 1e-3) & (speed[:, fu[1]] > 1e-3)
    order = np.where(moving.any(axis=-1), (cos * moving).sum(-1) / np.maximum(moving.sum(-1), 1), 1.0)
    comps = _components(d[:, 1:, 1:] < separation_m)
    return {"d_min": fd.min(-1), "d_max": fd.max(-1),
            "colliding_pairs": (fd < collision_m).sum(-1) + (lead < collision_m).sum(-1),
            "follower_colliding_pairs": (fd < collision_m).sum(-1),
            "leader_contacts": (lead < collision_m).sum(-1), "separated": (fd > separation_m).any(-1).astype(np.int64),
            "leader_dist_mean": lead.mean(-1), "leader_dist_max": lead.max(-1), "order": order,
            "union": (f - comps) / max(f - 1, 1)}


@pytest.mark.parametrize("spread", [3.0, 25.0])  # compact swarms and swarms that separate
def test_exact_metrics_equal_all_pairs_definitions(spread):
    rng = np.random.default_rng(1)
    pos = rng.normal(size=(40, 7, 3)) * spread
    vel = rng.normal(size=(40, 7, 3)) * (rng.random((40, 7, 1)) > 0.3)  # some hover
    pos[0, 2] = pos[0, 3] + 0.1  # a collision
    got, want = step_metrics(pos, vel, 0.5, 30.0), _reference(pos, vel, 0.5, 30.0)
    for key, ref in want.items():
        np.testing.assert_allclose(got[key], ref, rtol=0, atol=1e-12, err_msg=key)
    assert got["separated"].any() == (spread > 10)


def test_covering_angle_of_the_diameter_directions():
    d = _directions(64)
    d = np.vstack([d, -d])
    v = np.random.default_rng(0).normal(size=(200_000, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    assert (v @ d.T).max(axis=1).min() >= 0.969  # so the d_max estimate is >= 0.969 d_max


@pytest.mark.parametrize("followers", [100, 400])
def test_big_swarm_metrics_from_the_nearest_structure(followers):
    rng = np.random.default_rng(2)
    e = 3
    pos = rng.normal(size=(e, followers + 1, 3)) * [15, 15, 2]
    pos[:, 5] = pos[:, 6] + [0.2, 0, 0]  # one colliding pair per world
    pos[1, 1:followers // 2, 0] += 200.0  # world 1: two groups far apart
    vel = rng.normal(size=pos.shape)
    got, want = step_metrics(pos, vel, 0.5, 30.0), _reference(pos, vel, 0.5, 30.0)
    for key in ("d_min", "colliding_pairs", "follower_colliding_pairs", "leader_contacts", "leader_dist_mean", "leader_dist_max", "order"):
        np.testing.assert_allclose(got[key], want[key], rtol=1e-9, atol=1e-12, err_msg=key)
    assert (got["d_max"] <= want["d_max"] + 1e-9).all() and (got["d_max"] >= 0.969 * want["d_max"]).all()
    np.testing.assert_array_equal(got["separated"], want["separated"])
    assert got["union"][1] < 1.0  # the split world is not one swarm


def test_caller_neighbours_give_the_same_pair_metrics_on_a_small_swarm():
    rng = np.random.default_rng(4)
    pos = rng.normal(size=(20, 7, 3)) * 2
    vel = rng.normal(size=pos.shape)
    nb = nearest(pos[:, 1:], 5)  # every other follower
    got, want = step_metrics(pos, vel, 0.5, 30.0, neighbours=nb), step_metrics(pos, vel, 0.5, 30.0)
    for key in ("d_min", "colliding_pairs", "separated", "union", "order"):
        np.testing.assert_allclose(got[key], want[key], rtol=1e-12, err_msg=key)
