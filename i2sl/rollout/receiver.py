"""A receiver that keeps only its k strongest neighbours, with each one's own reading history.

A real radio decodes a limited number of transmitters; a follower here keeps the leader and the
k strongest other followers of the newest step (:func:`i2sl.contracts.readings.strongest`). The
selection is made again at every step, and the H-state window of every kept neighbour is that
agent's own history, looked up by its id (a receiver's neighbour table is keyed by the sender's
address), never the history of whatever sat in the same slot before. A kept agent that was not
received at an older step (lost, or not among the links sensed then) has a lost reading there,
exactly as a lost packet: RSS at the sensitivity, angles 0, valid 0.
"""

from __future__ import annotations

import numpy as np

from i2sl.contracts.readings import ReadingWindow, lost_reading, strongest


class StrongestReceiver:
    """The last H readings of every follower, reduced to the leader and its k strongest followers.

    Drop-in for :class:`i2sl.rollout.world.ReadingBuffer`: ``push`` returns a
    :class:`ReadingWindow` (E, F, H, 1 + k, 4) with ``ids`` (E, F, 1 + k). Before H steps have
    passed the oldest reading is repeated (edge padding), as the buffer does.
    """

    def __init__(self, history: int, k: int, floor_dbm: float) -> None:
        if k < 1:
            raise ValueError(f"k={k}: must be >= 1")
        self.history = history
        self.k = k
        self.floor_dbm = floor_dbm  # RSS written for lost readings [dBm]
        self._steps: list[tuple[np.ndarray, np.ndarray | None]] = []  # oldest first, at most H

    def push(self, readings: np.ndarray, ids: np.ndarray | None = None) -> ReadingWindow:
        """Append one step's readings and return the selected window.

        Args:
            readings: (E, F, L, 4) this step's readings; slot l holds agent l, or ``ids[e, i, l]``
                (slot 0 must be the leader in both layouts).
            ids: (E, F, L) int agent id per slot (-1: no transmitter); None: slot = agent id.

        Returns:
            (E, F, H, 1 + k, 4) float32 window, oldest first, with the slots' agent ids.
        """
        if not self._steps:
            self._steps = [(readings, ids)] * self.history
        else:
            self._steps = [*self._steps[1:], (readings, ids)]
        slot, ok = strongest(readings, self.k, ids)  # (E, F, k) on the newest step
        if ids is None:
            chosen = slot
        else:
            chosen = np.take_along_axis(ids, slot, axis=-1)
        chosen = np.where(ok, chosen, -1)  # (E, F, k) agent ids, -1 empty
        e, f, _ = chosen.shape
        out = np.empty((e, f, self.history, 1 + self.k, readings.shape[-1]), dtype=np.float32)
        for h, (r, rid) in enumerate(self._steps):
            out[:, :, h, 0] = r[:, :, 0]  # the leader
            out[:, :, h, 1:] = self._lookup(r, rid, chosen)
        all_ids = np.concatenate([np.zeros((e, f, 1), dtype=np.int64), chosen], axis=-1)
        return ReadingWindow(readings=out, ids=all_ids)

    def _lookup(self, readings: np.ndarray, ids: np.ndarray | None, chosen: np.ndarray) -> np.ndarray:
        """(E, F, k, 4) the readings of agents ``chosen`` (E, F, k) at one step; lost where absent."""
        if ids is None:  # agent-indexed: direct gather
            found = chosen >= 0
            at = np.where(found, chosen, 0)
        else:  # link layout: find each chosen id among that step's slots
            eq = ids[:, :, None, :] == chosen[..., None]  # (E, F, k, L)
            found = eq.any(axis=-1) & (chosen >= 0)
            at = eq.argmax(axis=-1)
        got = np.take_along_axis(readings, at[..., None], axis=2)  # (E, F, k, 4)
        lost = lost_reading(readings.shape[-1], self.floor_dbm)
        return np.where(found[..., None], got, lost)
