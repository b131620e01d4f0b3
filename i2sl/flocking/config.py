"""Structured config of the Reynolds flocking oracle (paper eq. 1-5). Stdlib only."""

from __future__ import annotations

from dataclasses import dataclass

from i2sl.errors import check


@dataclass(kw_only=True)
class FlockingConfig:
    """Gains of the leader-follower Reynolds model (original code and Schilling et al.)."""

    k_sep: float = 7.0  # separation gain [m^2/s] (eq. 2)
    k_coh: float = 1.0  # cohesion gain [1/s] (eq. 3)
    k_mig: float = 1.0  # migration gain [m/s] (eq. 4)
    r_max_m: float = 100.0  # neighbourhood radius [m] (eq. 1; never binding in the paper)
    vmax_ms: float = 2.0  # norm bound of the command [m/s] (eq. 5)
    max_neighbours: int = 0  # eq. 1 keeps only the k nearest followers within r_max_m, sensed the same way (0: all, the paper)

    def __post_init__(self) -> None:
        for name in ("k_sep", "k_coh", "k_mig"):
            check(getattr(self, name) >= 0, f"flocking.{name}", getattr(self, name), "must be >= 0")
        check(self.r_max_m > 0, "flocking.r_max_m", self.r_max_m, "must be > 0")
        check(self.vmax_ms > 0, "flocking.vmax_ms", self.vmax_ms, "must be > 0")
        check(self.max_neighbours >= 0, "flocking.max_neighbours", self.max_neighbours, "must be >= 0 (0: all)")

    def neighbour_cap(self, followers: int) -> int:
        """k of the cut-off for a swarm of ``followers`` followers, 0 when every follower is kept."""
        return self.max_neighbours if 0 < self.max_neighbours < followers - 1 else 0
