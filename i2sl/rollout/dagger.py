"""pi_i = beta pi* + (1 - beta) pi_hat_{i-1} (paper eq. 6) in four mixing modes.

Every visited state is labelled by the expert afterwards, whoever flew it (DAgger, Ross et al.
2011); this module only decides what is *executed*.
"""

from __future__ import annotations

import numpy as np

from i2sl.contracts.controllers import ReadingsController, TruthController, TruthView
from i2sl.contracts.readings import ReadingWindow
from i2sl.flocking.relative import FlockingCommand

EXPERT, LEARNER, HOLD, BLEND = 0, 1, 2, 3


class DaggerPolicy:
    """The executed follower policy of one collection batch.

    Modes:
        coin: per follower per step, the expert's action with probability beta, else the learner's.
        blend: the literal weighted sum beta a* + (1 - beta) a_hat.
        episode: one draw per episode (world) decides who flies the whole episode.
        window: the original code: the whole swarm alternates expert and learner windows of
            ``window_steps`` (random phase per world); beta is not used.
    """

    def __init__(self, expert: TruthController, learner: ReadingsController | None, beta: float, mode: str,
                 window_steps: int, worlds: int, followers: int, rng: np.random.Generator) -> None:
        if learner is None and beta < 1.0:
            raise ValueError("beta < 1 needs a learner")
        self.expert, self.learner, self.beta, self.mode = expert, learner, beta, mode
        self.window_steps = window_steps
        self.followers = followers
        self._episode_expert = rng.random(worlds) < beta  # (E,) mode="episode"
        self._phase = rng.integers(0, 2 * window_steps, size=worlds)  # (E,) mode="window"
        self._k = 0

    def __call__(self, truth: TruthView, window: ReadingWindow,
                 rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, FlockingCommand | None]:
        """(E, F, 3) executed setpoints [m/s], (E, F) int8 who flew them, and the expert's answer.

        The expert's answer (its F1 / F2 labels of this state) is handed on so the labeller does
        not ask the expert a second time; None for an expert without ``labels``.
        """
        expert_labels = getattr(self.expert, "labels", None)
        lab = expert_labels(truth) if expert_labels is not None else None
        a_star = lab.command if lab is not None else self.expert.command(truth)
        e, f, _ = a_star.shape
        self._k += 1
        if self.learner is None or (self.beta >= 1.0 and self.mode != "window"):
            return a_star, np.full((e, f), EXPERT, dtype=np.int8), lab
        a_hat = self.learner.command(window)
        if self.mode == "coin":
            use = rng.random((e, f)) < self.beta  # (E, F)
        elif self.mode == "episode":
            use = np.broadcast_to(self._episode_expert[:, None], (e, f))
        elif self.mode == "window":
            use = np.broadcast_to(((self._k + self._phase) // self.window_steps % 2 == 0)[:, None], (e, f))
        else:  # blend
            return self.beta * a_star + (1 - self.beta) * a_hat, np.full((e, f), BLEND, dtype=np.int8), lab
        return np.where(use[..., None], a_star, a_hat), np.where(use, EXPERT, LEARNER).astype(np.int8), lab
