"""5-state input windows (paper eq. 10) over sample rows, and the split by episode (numpy only)."""

from __future__ import annotations

import numpy as np


def sort_rows(iteration: np.ndarray, episode: np.ndarray, agent: np.ndarray, step: np.ndarray) -> np.ndarray:
    """Row order grouping each (iteration, episode, agent) track by ascending step."""
    return np.lexsort((step, agent, episode, iteration))


def window_index(iteration: np.ndarray, episode: np.ndarray, agent: np.ndarray, step: np.ndarray,
                 history: int) -> np.ndarray:
    """Row indices of the window (s_{t-H+1}, ..., s_t) of every row, rows already sorted by track and step.

    A window never crosses into another track (iteration, episode, agent): before H steps the
    track's first row is repeated, exactly as the controller pads its reading buffer in flight.

    Returns:
        (R, H) int64, column H-1 is the row itself.
    """
    r = len(step)
    track = np.empty(r, dtype=bool)
    track[0] = True
    track[1:] = (iteration[1:] != iteration[:-1]) | (episode[1:] != episode[:-1]) | (agent[1:] != agent[:-1])
    if r > 1 and np.any((np.diff(step) != 1) & ~track[1:]):
        raise ValueError("sample rows of a track must have consecutive steps")
    start = np.maximum.accumulate(np.where(track, np.arange(r), 0))  # (R,) first row of each row's track
    offs = np.arange(history - 1, -1, -1)  # H-1, ..., 0
    return np.maximum(np.arange(r)[:, None] - offs[None, :], start[:, None])


def split_by_episode(iteration: np.ndarray, episode: np.ndarray, val_fraction: float,
                     rng: np.random.Generator) -> np.ndarray:
    """(R,) bool, True for rows of validation episodes; an episode is never on both sides."""
    keys = iteration.astype(np.int64) * 1_000_000_007 + episode.astype(np.int64)
    uniq, inverse = np.unique(keys, return_inverse=True)
    n_val = max(1, int(round(val_fraction * len(uniq)))) if len(uniq) > 1 else 0
    val_keys = np.zeros(len(uniq), dtype=bool)
    val_keys[rng.permutation(len(uniq))[:n_val]] = True
    return val_keys[inverse]
