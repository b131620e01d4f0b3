"""5-state input windows (paper eq. 10) and the 80/20 split by episode."""

from __future__ import annotations

import numpy as np
import pytest

from i2sl.policy.windows import sort_rows, split_by_episode, window_index

H = 5


def random_tracks(seed: int, iterations: int = 3, episodes: int = 6, agents: int = 4) -> dict[str, np.ndarray]:
    """Rows of many tracks of random length (1..12 steps, some shorter than H), shuffled.

    Episode ids repeat across iterations (as after aggregating E_1 and E_2) and agent ids repeat
    across episodes, so a window keyed on fewer than (iteration, episode, agent) would cross.
    """
    rng = np.random.default_rng(seed)
    cols: dict[str, list] = {"iteration": [], "episode": [], "agent": [], "step": []}
    for it in range(1, iterations + 1):
        for ep in range(episodes):
            for ag in range(1, agents + 1):
                n = int(rng.integers(1, 13))
                first = int(rng.integers(0, 3))  # tracks need not start at step 0
                cols["iteration"] += [it] * n
                cols["episode"] += [ep] * n
                cols["agent"] += [ag] * n
                cols["step"] += list(range(first, first + n))
    out = {k: np.asarray(v) for k, v in cols.items()}
    perm = rng.permutation(len(out["step"]))
    return {k: v[perm] for k, v in out.items()}


def sorted_tracks(seed: int) -> dict[str, np.ndarray]:
    t = random_tracks(seed)
    order = sort_rows(t["iteration"], t["episode"], t["agent"], t["step"])
    return {k: v[order] for k, v in t.items()}


def loop_windows(t: dict[str, np.ndarray], history: int) -> np.ndarray:
    """Plain-loop reference: per row, the previous history-1 rows of its track, edge-padded."""
    r = len(t["step"])
    out = np.zeros((r, history), dtype=np.int64)
    for i in range(r):
        key = (t["iteration"][i], t["episode"][i], t["agent"][i])
        same = [j for j in range(r) if (t["iteration"][j], t["episode"][j], t["agent"][j]) == key]
        first = min(same, key=lambda j: t["step"][j])
        for h in range(history):
            back = history - 1 - h
            want = t["step"][i] - back
            hit = [j for j in same if t["step"][j] == want]
            out[i, h] = hit[0] if hit else first
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_windows_never_cross_tracks(seed: int) -> None:
    t = sorted_tracks(seed)
    w = window_index(t["iteration"], t["episode"], t["agent"], t["step"], H)
    assert w.shape == (len(t["step"]), H) and w.dtype == np.int64
    np.testing.assert_array_equal(w[:, -1], np.arange(len(t["step"])))  # the newest state is the row itself
    for key in ("iteration", "episode", "agent"):  # same iteration, episode and agent in every column
        np.testing.assert_array_equal(t[key][w], np.broadcast_to(t[key][:, None], w.shape))
    steps = t["step"][w]  # (R, H)
    assert (np.diff(steps, axis=1) >= 0).all()  # time runs forward through the window


@pytest.mark.parametrize("seed", [0, 3])
def test_windows_are_edge_padded_like_the_reading_buffer(seed: int) -> None:
    t = sorted_tracks(seed)
    w = window_index(t["iteration"], t["episode"], t["agent"], t["step"], H)
    np.testing.assert_array_equal(w, loop_windows(t, H))
    # explicitly: before H steps have passed, the track's first state is repeated
    key = np.stack([t["iteration"], t["episode"], t["agent"]], 1)
    _, first_idx, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    first_step = t["step"][first_idx][inverse.reshape(-1)]
    want = np.maximum(t["step"][:, None] - np.arange(H - 1, -1, -1)[None, :], first_step[:, None])
    np.testing.assert_array_equal(t["step"][w], want)


@pytest.mark.parametrize("key", ["iteration", "episode", "agent"])
def test_each_key_separates_tracks(key: str) -> None:
    # two tracks that differ only in `key`, the second one's steps continuing the first's: only
    # the key can tell them apart, so a window keyed without it would reach into the first track
    cols = {k: np.zeros(10, dtype=np.int64) for k in ("iteration", "episode", "agent")}
    cols[key][4:] = 1
    step = np.arange(10)
    w = window_index(cols["iteration"], cols["episode"], cols["agent"], step, H)
    np.testing.assert_array_equal(w[4], [4, 4, 4, 4, 4])  # the second track's first row: padded
    np.testing.assert_array_equal(w[6], [4, 4, 4, 5, 6])
    np.testing.assert_array_equal(w[3], [0, 0, 1, 2, 3])


def test_window_of_history_one_is_the_row() -> None:
    t = sorted_tracks(4)
    w = window_index(t["iteration"], t["episode"], t["agent"], t["step"], 1)
    np.testing.assert_array_equal(w[:, 0], np.arange(len(t["step"])))


def test_gap_in_steps_is_refused() -> None:
    step = np.array([0, 1, 3, 4])
    zeros = np.zeros(4, dtype=int)
    with pytest.raises(ValueError, match="consecutive"):
        window_index(zeros, zeros, zeros + 1, step, H)


def test_sort_rows_groups_tracks_by_step() -> None:
    t = random_tracks(5)
    order = sort_rows(t["iteration"], t["episode"], t["agent"], t["step"])
    keys = np.stack([t[k][order] for k in ("iteration", "episode", "agent", "step")], 1)
    assert (np.diff(keys[:, 3])[(np.diff(keys[:, :3], axis=0) == 0).all(1)] == 1).all()
    assert [tuple(k) for k in keys.tolist()] == sorted(tuple(k) for k in keys.tolist())


# --- split by episode --------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_split_never_puts_an_episode_on_both_sides(seed: int) -> None:
    t = random_tracks(seed, iterations=3, episodes=10)
    val = split_by_episode(t["iteration"], t["episode"], 0.2, np.random.default_rng(seed))
    assert val.shape == t["step"].shape and val.dtype == bool
    key = t["iteration"] * 1000 + t["episode"]
    episodes = np.unique(key)
    sides = {k: set(val[key == k].tolist()) for k in episodes}
    assert all(len(s) == 1 for s in sides.values()), "an episode is split across train and validation"
    n_val = sum(s == {True} for s in sides.values())
    assert n_val == round(0.2 * len(episodes))  # 20 % of the episodes (30 here: 6)
    # the key is (iteration, episode): the same episode id of two iterations is split independently
    per_id = {e: {sides[it * 1000 + e].pop() for it in (1, 2, 3)} for e in range(10)}
    assert any(len(s) == 2 for s in per_id.values())


def test_split_is_seeded_and_keeps_both_sides_non_empty() -> None:
    t = random_tracks(9, iterations=1, episodes=5)
    a = split_by_episode(t["iteration"], t["episode"], 0.2, np.random.default_rng(1))
    b = split_by_episode(t["iteration"], t["episode"], 0.2, np.random.default_rng(1))
    np.testing.assert_array_equal(a, b)
    assert a.any() and not a.all()
    tiny = split_by_episode(np.ones(3, int), np.array([0, 1, 1]), 0.01, np.random.default_rng(0))
    assert tiny.sum() in (1, 2) and not tiny.all()  # at least one validation episode, never all
