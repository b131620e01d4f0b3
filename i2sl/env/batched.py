"""E worlds of the swarm as one environment: the flight loop of :func:`i2sl.rollout.flight.run_flights`, one
control step per :meth:`BatchedSwarmEnv.step` (see :mod:`i2sl.env` for the whole contract)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from gymnasium import spaces

from i2sl.config.compose import load_config
from i2sl.config.schema import I2SLConfig
from i2sl.contracts.controllers import TruthView
from i2sl.contracts.readings import ReadingWindow, channel_count
from i2sl.env.reward import RewardConfig, flocking_reward, reward_terms
from i2sl.errors import UserError
from i2sl.flocking.controllers import OracleController
from i2sl.rollout.pilot import Pilot, head_start_path, make_pilot, pilot_command
from i2sl.rollout.world import World, take_off
from i2sl.sim.metrics import step_metrics
from i2sl.sim.spawn import spawn
from i2sl.sim.state import SwarmState
from i2sl.workflow.build import world_from_config
from i2sl.workflow.seeding import derive_rng

RENDER_MODES = ("rerun",)


def episode_rng(seed: int, episode: int) -> np.random.Generator:
    """The generator of episode ``episode`` under root ``seed`` (spawn, take-off, pilot, noise, wind).

    Flying :func:`i2sl.rollout.experiment.fly_experiment` with this generator flies the same flights.
    """
    return derive_rng(seed, "env", episode)


def observation_bounds(slots: int, history: int, messages: bool = False,
                       ekf: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of one follower's window (slots, H, C) float32: RSS unbounded [dBm], azimuth
    [0, 2 pi], elevation [-pi/2, pi/2], valid [0, 1], and with ``messages`` (C = 12) the 8 message
    and own-state channels unbounded, with ``ekf`` (C = 15) the 3 relative-EKF channels too
    (i2sl.contracts.readings)."""
    state = channel_count(messages, ekf) - channel_count(False)
    low = np.array([-np.inf, 0.0, -np.pi / 2, 0.0] + [-np.inf] * state, dtype=np.float32)
    high = np.array([np.inf, 2 * np.pi, np.pi / 2, 1.0] + [np.inf] * state, dtype=np.float32)
    shape = (slots, history, channel_count(messages, ekf))
    return np.broadcast_to(low, shape).copy(), np.broadcast_to(high, shape).copy()


def window_observation(window: ReadingWindow) -> np.ndarray:
    """(E, F, 1 + K, H, C) float32: per follower slot 0 its leader readings, slots 1..K its neighbours
    in :meth:`ReadingWindow.neighbours` order (the layout the C export and the ONNX runner take)."""
    e, f = window.readings.shape[:2]
    obs = window.slots()  # (E F, 1 + K, H, C)
    return obs.reshape(e, f, *obs.shape[1:])


class BatchedSwarmEnv:
    """E parallel worlds of 1 leader + F followers; the followers act, the leader flies its pilot.

    ``reset() -> (obs (E, F, 1+K, H, C), info)`` (C = 4, or 12 with ``sensor.messages``); ``step(actions (E, F, 3)) -> (obs, rewards (E, F),
    terminated (E,), truncated (E,), info)``. ``terminated`` / ``truncated`` mark the worlds whose
    flight ended at this step; a world that ended earlier keeps being simulated (as run_flights does)
    with reward 0 and both flags False (``info["alive"]`` says which worlds still fly). Auto-reset
    (``autoreset=True``, the default): the step at which the last world ends starts a new batch of
    E flights (the next episode of the seed) and returns its first observations; the ended batch's
    observations are in ``info["final_obs"]`` and ``info["reset"]`` is True. Without auto-reset,
    call :meth:`reset`.
    """

    metadata = {"render_modes": list(RENDER_MODES), "name": "i2sl_swarm_batched"}

    def __init__(self, overrides: Sequence[str] = (), *, worlds: int = 1, cfg: I2SLConfig | None = None,
                 reward: RewardConfig | None = None, expert_reward: bool | float = False, autoreset: bool = True,
                 render_mode: str | None = None, render_path: str | Path = "runs/env/swarm_env.rrd") -> None:
        """Compose the config from i2sl ``overrides`` (or take ``cfg``) and build the world.

        Args:
            overrides: i2sl ``key=value`` overrides (``sensor=uwb``, ``swarm.followers=10``).
            worlds: E, worlds stepped at once.
            cfg: an already composed config (then ``overrides`` must be empty).
            reward: bands and weights of the reward (:mod:`i2sl.env.reward`).
            expert_reward: add ``-w |a - pi*|``: True for weight 1, a number for that weight.
            autoreset: start a new batch when every world has ended (see the class docstring).
            render_mode: None or "rerun" (:meth:`render` logs to a Rerun recording at ``render_path``).
            render_path: the ``.rrd`` file of ``render_mode="rerun"``.
        """
        if cfg is not None and overrides:
            raise UserError("pass either cfg or overrides, not both")
        self.cfg = cfg if cfg is not None else load_config(list(overrides))[0]
        if isinstance(worlds, bool) or not isinstance(worlds, int | np.integer) or worlds < 1:
            raise UserError(f"worlds={worlds!r}: must be an integer >= 1")
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise UserError(f"render_mode={render_mode!r}: must be None or one of {RENDER_MODES}")
        reward = reward or RewardConfig()
        if expert_reward is not False:
            w = 1.0 if expert_reward is True else float(expert_reward)
            reward = RewardConfig(**{**reward.__dict__, "w_expert": w})  # validated again
        self.reward_cfg = reward
        cfg = self.cfg
        if cfg.faults.active:
            raise UserError(f"faults.kind={cfg.faults.kind!r}: the environment flies without a failed follower; "
                            "set faults=none")
        self.world: World = world_from_config(cfg)
        w = self.world
        if w.neighbour_cap and not w.sensor.k_strongest:  # the same refusal as run_flights for a readings policy
            raise UserError(f"sensor.k_strongest={w.sensor.k_strongest}: under flocking.max_neighbours="
                            f"{w.flocking.max_neighbours} a follower observes its k strongest neighbours; "
                            "set sensor.k_strongest >= 1 (e.g. 8), or set flocking.max_neighbours=0")
        if w.leader.warmup_s > 0:
            raise UserError(f"leader.warmup_s={w.leader.warmup_s:g}: the environment has no warm-up phase; "
                            "set leader.warmup_s=0 (i2sl evaluate and collect fly it)")
        self.worlds = int(worlds)
        self.followers = cfg.swarm.followers
        self.history = cfg.model.history
        self.slots = 1 + (w.sensor.k_strongest or self.followers - 1)
        self.vmax_ms = float(cfg.flocking.vmax_ms)
        self.autoreset = autoreset
        self.render_mode = render_mode
        self.render_path = Path(render_path)
        self.dt = w.sim.control_dt
        self.release_k = int(round(w.leader.head_start_s / self.dt))
        self.max_k = int(round(cfg.experiment.max_duration_s / self.dt))
        self.tail_k = int(round(cfg.experiment.tail_s / self.dt))
        self.channels = channel_count(w.sensor.messages, w.sensor.relative_ekf)  # C per reading: 4, 12 or 15
        low, high = observation_bounds(self.slots, self.history, w.sensor.messages, w.sensor.relative_ekf)
        self.single_observation_space = spaces.Box(low, high, dtype=np.float32)
        self.single_action_space = spaces.Box(-self.vmax_ms, self.vmax_ms, shape=(3,), dtype=np.float32)
        self._oracle = OracleController(cfg.flocking) if reward.w_expert > 0 else None
        self._seed = cfg.seed
        self._episode = -1
        self._renderer = None
        self.window: ReadingWindow | None = None  # the followers' current reading window (what a controller reads)
        self.state: SwarmState | None = None

    # -- episode bookkeeping: the two halves of one iteration of run_flights' loop ------------------------------

    def _start(self) -> None:
        """Spawn, take off, fly the leader's head start with the followers hovering; judge the release state."""
        w, e = self.world, self.worlds
        self._rng = episode_rng(self._seed, self._episode)
        start, _ = spawn(e, w.swarm, w.sim.takeoff_altitude_m, self._rng, clear_path_m=head_start_path(w.leader))
        self.state, self.takeoff_s = take_off(w, start, self._rng)
        self._pilot: Pilot = make_pilot(w.leader, self.state.pos[:, 0, :], self._rng,
                                        followers=self.state.pos[:, 1:, :], gap_m=w.swarm.path_clearance_m)
        self._buffer = w.receiver(self.history)
        self._sensor_state = None
        self.k = 0
        self.alive = np.ones(e, dtype=bool)
        self.steps = np.zeros(e, dtype=np.int64)
        self.reason = np.full(e, "", dtype=object)
        self._done_since = np.full(e, -1, dtype=np.int64)
        hover = np.zeros((e, self.followers, 3))
        self._pending = (np.zeros(e, dtype=bool), np.zeros(e, dtype=bool))  # ends during the head start
        while True:
            terminated, truncated = self._judge()
            self._pending = (self._pending[0] | terminated, self._pending[1] | truncated)
            if self.k >= self.release_k or not self.alive.any():
                break
            self._advance(hover)

    def _judge(self) -> tuple[np.ndarray, np.ndarray]:
        """Sense, push, command the leader and judge the state of step k (run_flights' first half).

        Returns:
            terminated (E,) and truncated (E,): the worlds whose flight ended at this state.
        """
        w, st = self.world, self.state
        readings, self._sensor_state = w.sense_step(st.pos, self._sensor_state, self._rng, st.vel)  # (E, F, N, C)
        self.window = self._buffer.push(readings, w.link_ids(st.pos) if w.sensor.k_strongest else None)
        self._pilot, self._lead_cmd = pilot_command(self._pilot, st.pos[:, 0, :])
        m = step_metrics(st.pos, st.vel, w.sim.collision_distance_m, w.sim.separation_distance_m,
                         neighbours=w.neighbours(st.pos), ellipsoid=w.sim.ellipsoid,
                         floor_contact_m=w.sim.floor_contact_m)
        self.metrics = m
        exp = self.cfg.experiment
        self.steps += self.alive
        self._done_since = np.where((self._done_since < 0) & self._pilot.done, self.k, self._done_since)
        hit = m["colliding_pairs"] if w.sim.stop_at_leader_contact else m["follower_colliding_pairs"]
        self.collided = hit > 0
        collided = self.collided & exp.stop_on_collision
        separated = (m["separated"] > 0) & exp.stop_on_separation
        tail = (self._done_since >= 0) & (self.k - self._done_since >= self.tail_k)
        time_up = np.full(self.worlds, self.k >= self.max_k - 1)  # run_flights' last iteration is max_k - 1
        terminated = self.alive & (collided | separated)
        truncated = self.alive & ~terminated & (tail | time_up)
        self.reason = np.where(terminated, np.where(collided, "collision", "separation"),
                               np.where(truncated, "time", self.reason))
        self.alive = self.alive & ~(terminated | truncated)
        return terminated, truncated

    def _advance(self, fol_cmd: np.ndarray) -> None:
        """One world step from step k with the followers' setpoints (E, F, 3) [m/s] (run_flights' second half)."""
        st = self.state
        cmd = np.zeros(st.pos.shape)  # (E, N, 3)
        cmd[:, 0] = self._lead_cmd
        cmd[:, 1:] = fol_cmd
        self.state = self.world.physics.step(st, cmd, self._rng)
        self.k += 1

    # -- the environment API -----------------------------------------------------------------------------------

    def reset(self, seed: int | None = None) -> tuple[np.ndarray, dict]:
        """Start E flights and return their first observations (E, F, 1+K, H, C) and an info dict.

        ``seed`` (default: the config's ``seed``) is the root seed; each reset without a seed starts the
        seed's next episode, whose generator is :func:`episode_rng` (seed, episode).
        """
        if seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
                raise UserError(f"seed={seed!r}: must be an integer >= 0")
            self._seed, self._episode = int(seed), -1
        self._episode += 1
        self._start()
        return window_observation(self.window), self._info()

    def _info(self) -> dict:
        return {"episode": self._episode, "seed": self._seed, "k": self.k, "t": self.k * self.dt,
                "alive": self.alive.copy(), "reason": self.reason.astype(str), "metrics": self.metrics,
                "takeoff_s": self.takeoff_s}

    def check_actions(self, actions: np.ndarray) -> np.ndarray:
        """The actions as a (E, F, 3) float64 array, or a ValueError saying what is wrong."""
        a = np.asarray(actions)
        want = (self.worlds, self.followers, 3)
        if a.shape != want:
            raise ValueError(f"actions of shape {a.shape}: expected {want} (worlds, followers, xyz velocity [m/s])")
        if not np.issubdtype(a.dtype, np.number) or np.issubdtype(a.dtype, np.complexfloating):
            raise ValueError(f"actions of dtype {a.dtype}: expected real numbers [m/s]")
        a = a.astype(np.float64)
        if not np.isfinite(a).all():
            bad = np.argwhere(~np.isfinite(a).all(axis=-1))[0]
            raise ValueError(f"actions[{bad[0]}, {bad[1]}] = {a[bad[0], bad[1]].tolist()}: not finite")
        return a

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        """Apply the followers' setpoints (E, F, 3) [m/s] for one control period.

        The world clamps each setpoint's norm to the follower speed limit, as the autopilot does.
        """
        if self.state is None:
            raise UserError("step() before reset(): call reset() first")
        a = self.check_actions(actions)
        was_alive = self.alive.copy()
        expert = None
        if self._oracle is not None:
            expert = self._oracle.command(TruthView(pos=self.state.pos, vel=self.state.vel))  # (E, F, 3)
        if was_alive.any():
            self._advance(a)
            terminated, truncated = self._judge()
        else:  # every flight has ended: nothing moves any more
            terminated = truncated = np.zeros(self.worlds, dtype=bool)
        # a flight the head start already ended is reported at the first step (it gets no reward)
        pending, self._pending = self._pending, (np.zeros_like(terminated), np.zeros_like(truncated))
        terminated, truncated = terminated | pending[0], truncated | pending[1]
        terms = reward_terms(self.reward_cfg, self.state.pos, self.collided, self.world.leader.scale,
                             action=a, expert=expert)
        terms = {k: np.where(was_alive[:, None], v, 0.0) for k, v in terms.items()}
        rewards = np.where(was_alive[:, None], flocking_reward(self.reward_cfg, terms), 0.0)
        obs = window_observation(self.window)
        info = self._info()
        info["reward_terms"] = terms
        info["reset"] = False
        if self.autoreset and not self.alive.any() and (was_alive.any() or pending[0].any() or pending[1].any()):
            info["final_obs"], info["final_info"] = obs, dict(info)
            obs, first = self.reset()
            info.update(reset=True, episode=first["episode"], alive=first["alive"])
        return obs, rewards, terminated, truncated, info

    def render(self) -> None:
        """Log the current positions and setpoints of every world to the Rerun recording (``render_mode="rerun"``)."""
        if self.render_mode is None:
            return
        if self.state is None:
            raise UserError("render() before reset(): call reset() first")
        if self._renderer is None:
            from i2sl.env.render import RerunRenderer  # rerun only when rendering

            self._renderer = RerunRenderer(self.render_path, worlds=self.worlds)
        self._renderer.log(self._episode, self.k, self.state.pos, self.alive)

    def close(self) -> None:
        """Flush and close the Rerun recording, if one was opened."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
