"""The k-strongest reading selection (a receiver's limit) and the receiver's per-agent history."""

from __future__ import annotations

import numpy as np
import pytest

from i2sl.contracts.readings import AZ, EL, RSS, VALID, strongest
from i2sl.rollout.receiver import StrongestReceiver

FLOOR = -105.0


def _readings(rss: list[float], az: list[float] | None = None, valid: list[bool] | None = None) -> np.ndarray:
    """(1, 1, N, 4) readings of follower 0 (agent 1), agent j at slot j; slot 1 is itself (invalid)."""
    n = len(rss)
    r = np.zeros((1, 1, n, 4), dtype=np.float32)
    r[0, 0, :, RSS] = rss
    r[0, 0, :, AZ] = az if az is not None else np.linspace(0.1, 1.0, n)
    r[0, 0, :, VALID] = valid if valid is not None else [True] * n
    r[0, 0, 1, VALID] = 0.0
    return r


def test_selects_the_k_largest_rss_and_never_the_leader_self_or_a_lost_reading() -> None:
    # slots: 0 leader (strongest of all), 1 itself, 2..6 followers; slot 5 is lost
    r = _readings([-20.0, -10.0, -60.0, -40.0, -50.0, -30.0, -70.0],
                  valid=[True, True, True, True, True, False, True])
    slot, ok = strongest(r, 2)
    assert slot[0, 0].tolist() == [3, 4] and ok.all()  # -40 then -50 (-30 at slot 5 is lost)
    slot, ok = strongest(r, 6)  # more than there are: the rest are empty slots
    assert slot[0, 0, :4].tolist() == [3, 4, 2, 6] and ok[0, 0].tolist() == [True] * 4 + [False] * 2


def test_ties_are_broken_by_the_reading_not_by_the_agent() -> None:
    r = _readings([-20.0, -10.0, -50.0, -50.0, -50.0], az=[0.0, 0.0, 3.0, 1.0, 2.0])
    slot, _ = strongest(r, 2)
    assert slot[0, 0].tolist() == [3, 4]  # equal RSS: the smaller azimuth first, whatever the ids


def test_selection_is_invariant_to_agent_order() -> None:
    rng = np.random.default_rng(3)
    e, f, k = 4, 30, 8
    n = f + 1
    r = np.zeros((e, f, n, 4), dtype=np.float32)
    r[..., RSS] = np.round(rng.uniform(-100, -40, (e, f, n)))  # rounded: many ties
    r[..., AZ] = rng.uniform(0, 2 * np.pi, (e, f, n))
    r[..., EL] = rng.uniform(-0.5, 0.5, (e, f, n))
    r[..., VALID] = rng.random((e, f, n)) > 0.2
    r[:, np.arange(f), np.arange(1, n), VALID] = 0.0  # own entry
    slot, ok = strongest(r, k)
    chosen = np.take_along_axis(r, slot[..., None], axis=2)  # (E, F, k, 4)
    perm = np.concatenate([[0], 1 + rng.permutation(f)])  # new agent a is old agent perm[a]; leader stays
    inv = np.argsort(perm)
    r2 = r[:, perm[1:] - 1][:, :, perm]  # follower rows and agent columns relabelled
    slot2, ok2 = strongest(r2, k)
    chosen2 = np.take_along_axis(r2, slot2[..., None], axis=2)
    # follower i of the relabelled swarm is old follower perm[i + 1] - 1: same readings, same order
    np.testing.assert_array_equal(chosen2[:, inv[1:] - 1], chosen)
    np.testing.assert_array_equal(ok2[:, inv[1:] - 1], ok)
    # the link layout (shuffled slots with ids) selects the same readings too
    shuffle = np.concatenate([[0], 1 + rng.permutation(f)])
    ids = np.broadcast_to(shuffle, (e, f, n))
    slot3, ok3 = strongest(r[:, :, shuffle], k, ids)
    np.testing.assert_array_equal(np.take_along_axis(r[:, :, shuffle], slot3[..., None], axis=2), chosen)
    assert (ok3 == ok).all()


def test_k_below_one_is_refused() -> None:
    with pytest.raises(ValueError, match="k=0"):
        strongest(_readings([-20.0, -10.0, -30.0]), 0)
    with pytest.raises(ValueError, match="k=0"):
        StrongestReceiver(5, 0, FLOOR)


def test_receiver_keeps_each_selected_agent_its_own_history() -> None:
    h = 3
    rx = StrongestReceiver(h, 1, FLOOR)
    ids = np.array([[[0, 2, 3]]])  # link layout: leader, then agents 2 and 3 in that order
    first = np.zeros((1, 1, 3, 4), dtype=np.float32)
    first[..., VALID] = 1.0
    first[0, 0, :, RSS] = [-30.0, -50.0, -60.0]  # agent 2 strongest
    first[0, 0, :, AZ] = [0.0, 2.0, 3.0]
    w = rx.push(first, ids)
    assert w.readings.shape == (1, 1, h, 2, 4) and w.ids[0, 0].tolist() == [0, 2]
    assert (w.readings[0, 0, :, 1, AZ] == 2.0).all()  # edge padding of agent 2's reading
    second = first.copy()
    second[0, 0, :, RSS] = [-30.0, -40.0, -70.0]  # now agent 3, in slot 1 of the new step
    second[0, 0, :, AZ] = [0.0, 3.5, 2.5]
    ids2 = np.array([[[0, 3, 4]]])  # agent 3 moved to slot 1, agent 2 is no longer heard
    w = rx.push(second, ids2)
    assert w.ids[0, 0].tolist() == [0, 3]
    np.testing.assert_array_equal(w.readings[0, 0, :, 1, AZ], [3.0, 3.0, 3.5])  # agent 3's own past, then now
    np.testing.assert_array_equal(w.readings[0, 0, :, 1, RSS], [-60.0, -60.0, -40.0])
    np.testing.assert_array_equal(w.readings[0, 0, :, 0, RSS], [-30.0, -30.0, -30.0])  # the leader, slot 0
    third = second.copy()
    third[0, 0, :, RSS] = [-30.0, -90.0, -35.0]  # agent 4, never heard before
    w = rx.push(third, ids2)
    assert w.ids[0, 0].tolist() == [0, 4]
    col = w.readings[0, 0, :, 1]
    assert col[:, VALID].tolist() == [0.0, 1.0, 1.0] and col[0, RSS] == FLOOR  # not heard at the oldest step: lost
