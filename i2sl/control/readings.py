"""The layout of one follower's wireless readings and their recent history.

A reading of agent j by follower i holds 4 channels, in this order: RSS [dBm], azimuth [rad,
0..2pi, world frame], elevation [rad], valid (1.0 received, 0.0 lost below the sensitivity).
Lost readings carry the sensitivity floor as RSS and 0 angles, so every value is finite.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

RSS, AZ, EL, VALID = 0, 1, 2, 3
CHANNELS = ("rss_dbm", "azimuth_rad", "elevation_rad", "valid")


@dataclass(frozen=True, slots=True)
class ReadingWindow:
    """What a sensor-only controller may see: each follower's own last H readings.

    Attributes:
        readings: (E, F, H, N, 4) float32; [e, i, h, j] is follower i's reading of agent j,
            h = H-1 the newest. j = 0 is the leader; j = i + 1 (the follower itself) is invalid.
            Before H steps have passed the oldest reading is repeated (edge padding).
    """

    readings: np.ndarray

    @property
    def followers(self) -> int:
        """Followers per world (F)."""
        return self.readings.shape[1]

    def leader(self) -> np.ndarray:
        """(E, F, H, 4) each follower's readings of the leader."""
        return self.readings[:, :, :, 0, :]

    def neighbours(self) -> np.ndarray:
        """(E, F, H, F-1, 4) each follower's readings of the other followers, ascending id."""
        f = self.followers
        idx = neighbour_index(f)  # (F, F-1) agent ids
        e, _, h, _, c = self.readings.shape
        gather = np.broadcast_to(idx[None, :, None, :, None], (e, f, h, f - 1, c))
        return np.take_along_axis(self.readings, gather, axis=3)


def neighbour_index(followers: int) -> np.ndarray:
    """(F, F-1) agent ids of the other followers of each follower, in ascending id order."""
    ids = np.arange(1, followers + 1)
    full = np.broadcast_to(ids, (followers, followers))
    keep = ~np.eye(followers, dtype=bool)
    return full[keep].reshape(followers, followers - 1)
