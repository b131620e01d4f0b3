"""Two kinds of controller, and what each is allowed to see.

A controller is called once per control step for all followers of all worlds and returns their
velocity setpoints ``(E, F, 3)`` [m/s]. The oracle (and any position-based model) is a
:class:`TruthController` and receives the true state; a learned or sensor-only controller is a
:class:`ReadingsController` and receives only each follower's own readings and their history.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from i2sl.contracts.readings import ReadingWindow


@dataclass(frozen=True, slots=True)
class TruthView:
    """The true state of all worlds (only a position-based controller gets it).

    Attributes:
        pos: (E, N, 3) positions [m], agent 0 the leader.
        vel: (E, N, 3) velocities [m/s].
    """

    pos: np.ndarray
    vel: np.ndarray


class TruthController(ABC):
    """A controller that reads the true positions (the oracle)."""

    name: str = "truth"

    @abstractmethod
    def command(self, truth: TruthView) -> np.ndarray:
        """(E, F, 3) follower velocity setpoints [m/s] from the true state."""

    def reset(self, worlds: int) -> None:  # noqa: B027 - optional hook
        """Called when a new batch of worlds starts."""


class ReadingsController(ABC):
    """A controller that reads only each follower's own wireless readings."""

    name: str = "readings"
    history: int = 5  # how many recent readings it needs (H)

    @abstractmethod
    def command(self, window: ReadingWindow) -> np.ndarray:
        """(E, F, 3) follower velocity setpoints [m/s] from the reading window."""

    def observe(self, window: ReadingWindow) -> None:  # noqa: B027 - optional hook
        """Called instead of :meth:`command` at the steps where the followers hover (the leader's head
        start), so a controller with an estimator keeps it running; the default does nothing."""

    def reset(self, worlds: int) -> None:  # noqa: B027 - optional hook
        """Called when a new batch of worlds starts."""
