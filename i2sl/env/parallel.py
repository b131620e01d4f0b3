"""``SwarmEnv``: one world of the swarm as a PettingZoo ``ParallelEnv`` (the followers are the agents)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from i2sl.config.schema import I2SLConfig
from i2sl.contracts.readings import ReadingWindow
from i2sl.env.batched import RENDER_MODES, BatchedSwarmEnv
from i2sl.env.reward import RewardConfig
from i2sl.errors import UserError


class SwarmEnv(ParallelEnv):
    """One flight of 1 leader + F followers; agents ``follower_1`` .. ``follower_F``.

    Observation of ``follower_i``: its reading window (1 + K, H, C) float32, slot 0 the leader (C = 4,
    or 12 with ``sensor.messages``: :mod:`i2sl.env`);
    action: its velocity setpoint Box(-vmax, vmax, (3,)) [m/s], ``vmax = flocking.vmax_ms``. Every
    agent ends at the same step (a collision or separation terminates, the time limit or the end of
    the leader's path plus ``experiment.tail_s`` truncates), and then ``agents`` is empty. See
    :mod:`i2sl.env` for the reward, the head start and seeding.
    """

    metadata = {"render_modes": list(RENDER_MODES), "name": "i2sl_swarm_v0", "is_parallelizable": True}

    def __init__(self, overrides: Sequence[str] = (), *, cfg: I2SLConfig | None = None,
                 reward: RewardConfig | None = None, expert_reward: bool | float = False,
                 render_mode: str | None = None, render_path: str | Path = "runs/env/swarm_env.rrd") -> None:
        """Compose the config from i2sl ``overrides`` (or take ``cfg``) and build the world
        (arguments as :class:`~i2sl.env.batched.BatchedSwarmEnv`, with one world and no auto-reset)."""
        self.batch = BatchedSwarmEnv(overrides, worlds=1, cfg=cfg, reward=reward, expert_reward=expert_reward,
                                     autoreset=False, render_mode=render_mode, render_path=render_path)
        self.cfg = self.batch.cfg
        self.world = self.batch.world
        self.render_mode = render_mode
        self.possible_agents = [f"follower_{i + 1}" for i in range(self.batch.followers)]
        self.agents: list[str] = []
        b = self.batch.single_observation_space
        self._observation_spaces = {a: spaces.Box(b.low, b.high, dtype=np.float32) for a in self.possible_agents}
        self._action_spaces = {a: spaces.Box(-self.batch.vmax_ms, self.batch.vmax_ms, shape=(3,), dtype=np.float32)
                               for a in self.possible_agents}

    def observation_space(self, agent: str) -> spaces.Box:
        """The agent's window (1 + K, H, C) float32 (the same object on every call, as PettingZoo asks)."""
        return self._observation_spaces[self.possible_agents[self._index(agent)]]

    def action_space(self, agent: str) -> spaces.Box:
        """The agent's velocity setpoint Box(-vmax, vmax, (3,)) [m/s] (the same object on every call)."""
        return self._action_spaces[self.possible_agents[self._index(agent)]]

    def _index(self, agent: str) -> int:
        try:
            return self.possible_agents.index(agent)
        except ValueError:
            raise ValueError(f"agent {agent!r}: not one of {self.possible_agents[0]} .. "
                             f"{self.possible_agents[-1]}") from None

    @property
    def window(self) -> ReadingWindow | None:
        """The followers' current reading window (1 world): what a ReadingsController's ``command`` takes."""
        return self.batch.window

    def state(self) -> np.ndarray:
        """(N, 3) true positions [m] of the world (leader first): for logging, never an observation."""
        if self.batch.state is None:
            raise UserError("state() before reset(): call reset() first")
        return self.batch.state.pos[0].copy()

    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        """Take off, fly the leader's head start (followers hover) and return each agent's first window.

        ``options`` is accepted and ignored (PettingZoo's signature).
        """
        del options
        obs, info = self.batch.reset(seed)
        self.agents = list(self.possible_agents)
        return self._split(obs), self._infos(info)

    def _split(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        return {a: obs[0, i] for i, a in enumerate(self.possible_agents)}

    def _infos(self, info: dict, terms: dict | None = None) -> dict[str, dict]:
        out = {}
        for i, a in enumerate(self.possible_agents):
            d = {"k": info["k"], "t": info["t"], "reason": str(info["reason"][0])}
            if terms is not None:
                d.update({name: float(v[0, i]) for name, v in terms.items()})
            out[a] = d
        return out

    def step(self, actions: dict[str, np.ndarray]) -> tuple[dict, dict, dict, dict, dict]:
        """Apply every live agent's setpoint (3,) [m/s]; a missing, misshapen or non-finite one is a ValueError."""
        if not self.agents:
            raise UserError("step() on an ended episode: call reset() first")
        if not isinstance(actions, dict):
            raise ValueError(f"actions of type {type(actions).__name__}: expected a dict agent -> (3,) setpoint")
        unknown = sorted(set(actions) - set(self.agents))
        missing = [a for a in self.agents if a not in actions]
        if unknown or missing:
            raise ValueError(f"actions: {'unknown agents ' + str(unknown) if unknown else ''}"
                             f"{'; ' if unknown and missing else ''}{'missing agents ' + str(missing) if missing else ''}")
        a = np.zeros((1, len(self.possible_agents), 3))
        for i, agent in enumerate(self.possible_agents):
            v = np.asarray(actions[agent])
            if v.shape != (3,):
                raise ValueError(f"action of {agent} of shape {v.shape}: expected (3,) (xyz velocity [m/s])")
            if not np.issubdtype(v.dtype, np.number) or np.issubdtype(v.dtype, np.complexfloating):
                raise ValueError(f"action of {agent} of dtype {v.dtype}: expected real numbers [m/s]")
            if not np.isfinite(v).all():
                raise ValueError(f"action of {agent} = {v.tolist()}: not finite")
            a[0, i] = v
        obs, rew, terminated, truncated, info = self.batch.step(a)
        infos = self._infos(info, info["reward_terms"])
        agents = self.agents
        term = dict.fromkeys(agents, bool(terminated[0]))
        trunc = dict.fromkeys(agents, bool(truncated[0]))
        rewards = {a_: float(rew[0, self.possible_agents.index(a_)]) for a_ in agents}
        if terminated[0] or truncated[0]:
            self.agents = []
        return self._split(obs), rewards, term, trunc, infos

    def render(self) -> None:
        """Log the current step to the Rerun recording (``render_mode="rerun"``); nothing otherwise."""
        self.batch.render()

    def close(self) -> None:
        """Flush and close the Rerun recording, if one was opened."""
        self.batch.close()
