"""Structured configs of flights: the leader's pilot and the experiment. Stdlib only."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from i2sl.errors import check


@dataclass(kw_only=True)
class LeaderConfig:
    """The remotely piloted leader (agent 0)."""

    pilot: str = "zigzag"  # the leader path, a name in i2sl.rollout.paths.LEADER_PATHS: "random", "zigzag", "square", "staircase", "waypoints"
    speed_ms: float = 1.0  # leader speed [m/s] (paper: 1.0 in zigzag/square, 0.7 while collecting)
    head_start_s: float = 5.0  # the leader moves this long before the followers [s] (paper §3.4)
    # Li et al.'s excitation before any formation (relative_control.c: 20 s of random flight): for
    # warmup_s after take-off every agent, the leader included, flies a random horizontal velocity of
    # at most warmup_speed_ms for warmup_period_s, then its reverse, and so on; then the head start
    # (0: no warm-up, every flight as before). Range-only estimators need relative motion to see a bearing.
    warmup_s: float = 0.0
    warmup_speed_ms: float = 0.1  # [m/s], not scaled by `scale` (set it for the platform)
    warmup_period_s: float = 1.0  # [s] each velocity, then its reverse
    head_start_direction: list[float] = field(default_factory=lambda: [0.0, -1.0, 0.0])  # zigzag/square head start; -y: away from the line spawn (docs/departures.md)
    leg_m: float = 6.0  # zigzag/square leg length [m] (original: about 6 m)
    repeats: int = 3  # how often the zigzag (3) or square (2) pattern is flown
    step_m: float = 3.0  # pilot="staircase": height of each step, climbed out and descended back [m]
    path: str | None = None  # pilot="waypoints": CSV with header x,y,z, relative to the leader's start [m]
    duration_s: float = 80.0  # pilot="random": how long the leader flies [s] (paper: 80)
    turn_every_s: float = 0.0  # pilot="random": mean time between random heading changes [s] (0 = one straight line, the paper)
    speed_min_ms: float = 0.0  # pilot="random": per-episode speed uniform in [speed_min_ms, speed_ms] (0 = always speed_ms)
    climb_share: float = 0.0  # pilot="random": share of legs that also climb or descend (0 = horizontal, the paper)
    climb_rate_ms: float = 0.0  # pilot="random": a climbing leg's vertical speed, uniform in [-climb_rate_ms, climb_rate_ms] [m/s]
    climb_band_m: float = 10.0  # pilot="random": the leader's altitude stays within this of its start [m]
    acceptance_m: float = 0.25  # a waypoint counts as reached within this distance [m]
    # the platform's size: the pilot's lengths and speeds (speed_ms, speed_min_ms, leg_m, step_m,
    # climb_rate_ms, acceptance_m) are multiplied by it, its times are not (platform=crazyflie: 0.3).
    # climb_band_m stays absolute (the flight altitude bounds it); waypoint files are in metres.
    scale: float = 1.0

    def scaled(self) -> LeaderConfig:
        """The leader the world flies: :attr:`scale` applied (the same config at scale 1)."""
        from dataclasses import replace

        s = self.scale
        return replace(self, speed_ms=self.speed_ms * s, speed_min_ms=self.speed_min_ms * s, leg_m=self.leg_m * s,
                       step_m=self.step_m * s, climb_rate_ms=self.climb_rate_ms * s,
                       acceptance_m=self.acceptance_m * s, scale=1.0)

    def __post_init__(self) -> None:
        check(self.scale > 0, "leader.scale", self.scale, "must be > 0")
        check(self.speed_ms > 0, "leader.speed_ms", self.speed_ms, "must be > 0")
        check(self.head_start_s >= 0, "leader.head_start_s", self.head_start_s, "must be >= 0")
        check(self.warmup_s >= 0, "leader.warmup_s", self.warmup_s, "must be >= 0 (0: no warm-up)")
        check(self.warmup_speed_ms >= 0, "leader.warmup_speed_ms", self.warmup_speed_ms, "must be >= 0")
        check(self.warmup_period_s > 0, "leader.warmup_period_s", self.warmup_period_s, "must be > 0")
        check(len(self.head_start_direction) == 3 and any(v != 0 for v in self.head_start_direction),
              "leader.head_start_direction", self.head_start_direction, "must be a non-zero 3-vector")
        check(self.leg_m > 0, "leader.leg_m", self.leg_m, "must be > 0")
        check(self.repeats >= 1, "leader.repeats", self.repeats, "must be >= 1")
        check(self.duration_s > 0, "leader.duration_s", self.duration_s, "must be > 0")
        check(self.acceptance_m > 0, "leader.acceptance_m", self.acceptance_m, "must be > 0")
        check(self.turn_every_s >= 0, "leader.turn_every_s", self.turn_every_s, "must be >= 0")
        check(0 <= self.speed_min_ms <= self.speed_ms, "leader.speed_min_ms", self.speed_min_ms,
              "must be in [0, leader.speed_ms]")
        check(self.step_m >= 0, "leader.step_m", self.step_m, "must be >= 0 (0: the flat square)")
        check(0 <= self.climb_share <= 1, "leader.climb_share", self.climb_share, "must be in [0, 1]")
        check(self.climb_band_m >= 0, "leader.climb_band_m", self.climb_band_m, "must be >= 0")
        slowest = self.speed_min_ms if self.speed_min_ms > 0 else self.speed_ms
        check(0 <= self.climb_rate_ms <= slowest, "leader.climb_rate_ms", self.climb_rate_ms,
              f"must be in [0, {slowest}] (the slowest leader speed: a leg's 3-D speed bounds its climb)")
        if self.climb_share > 0:
            check(self.climb_rate_ms > 0, "leader.climb_rate_ms", self.climb_rate_ms,
                  "must be > 0 when leader.climb_share > 0")
            check(self.climb_band_m > 0, "leader.climb_band_m", self.climb_band_m,
                  "must be > 0 when leader.climb_share > 0")


@dataclass(kw_only=True)
class ExperimentConfig:
    """A flight experiment: which pilot, how many seeded flights, when a flight ends."""

    name: str = "zigzag"  # experiment name (conf/experiment/<name>.yaml)
    flights: int = 1  # seeded flights, flown as parallel worlds
    tail_s: float = 10.0  # keep flying this long after the leader's path ends [s]
    max_duration_s: float = 600.0  # hard limit of a flight after take-off [s]
    stop_on_collision: bool = True  # a collision ends the flight (paper)
    stop_on_separation: bool = True  # a separation ends the flight (paper)
    record: bool = True  # write a Rerun recording (.rrd) of the flights
    figures: bool = True  # write trajectory.png and distances.png

    def __post_init__(self) -> None:
        check(self.flights >= 1, "experiment.flights", self.flights, "must be >= 1")
        check(self.tail_s >= 0, "experiment.tail_s", self.tail_s, "must be >= 0")
        check(self.max_duration_s > 0, "experiment.max_duration_s", self.max_duration_s, "must be > 0")


BETA_SCHEDULES = ("exponential", "linear", "constant")
MIX_MODES = ("coin", "blend", "episode", "window")


@dataclass(kw_only=True)
class BetaConfig:
    """The DAgger mixing weight beta_i of pi_i = beta_i pi* + (1 - beta_i) pi_hat_{i-1} (eq. 6)."""

    schedule: str = "exponential"  # "exponential" (exp(-decay (i-1))), "linear" (1 - step (i-1)), "constant"
    decay: float = 0.69314  # exponential decay lambda per iteration (paper: 0.69314, beta halves)
    step: float = 0.5  # linear schedule: decrease of beta per iteration
    value: float = 1.0  # constant schedule: beta of every iteration
    mode: str = "coin"  # "coin" (DAgger: per follower per step), "blend" (eq. 6 literally), "episode", "window"
    window_s: float = 6.0  # mode="window": length of the alternating expert/learner windows [s] (original code)

    def __post_init__(self) -> None:
        check(self.schedule in BETA_SCHEDULES, "beta.schedule", self.schedule, f"must be one of {BETA_SCHEDULES}")
        check(self.decay >= 0, "beta.decay", self.decay, "must be >= 0")
        check(0 <= self.step <= 1, "beta.step", self.step, "must be in [0, 1]")
        check(0 <= self.value <= 1, "beta.value", self.value, "must be in [0, 1]")
        check(self.mode in MIX_MODES, "beta.mode", self.mode, f"must be one of {MIX_MODES}")
        check(self.window_s > 0, "beta.window_s", self.window_s, "must be > 0")

    def beta(self, iteration: int) -> float:
        """beta of iteration ``iteration`` (1-based: iteration 1 is pure expert for the decaying schedules)."""
        if self.schedule == "exponential":
            return float(np.exp(-self.decay * (iteration - 1)))
        if self.schedule == "linear":
            return float(max(0.0, 1.0 - self.step * (iteration - 1)))
        return float(self.value)


@dataclass(kw_only=True)
class IterationConfig:
    """One I2SL iteration: how much data to collect and what to train from (conf/iteration/<i>.yaml)."""

    index: int = 1  # iteration number i (1 = pure expert)
    episodes: int = 64  # collection episodes of this iteration
    worlds: int = 64  # episodes flown in parallel
    init_from: str = "previous"  # training starts from "previous" (the model of i-1) or "scratch"

    def __post_init__(self) -> None:
        check(self.index >= 1, "iteration.index", self.index, "must be >= 1")
        check(self.episodes >= 1, "iteration.episodes", self.episodes, "must be >= 1")
        check(self.worlds >= 1, "iteration.worlds", self.worlds, "must be >= 1")
        check(self.init_from in ("previous", "scratch"), "iteration.init_from", self.init_from,
              "must be 'previous' or 'scratch'")


@dataclass(kw_only=True)
class CollectConfig:
    """Data collection (paper §3.2)."""

    dataset: str = "i2sl"  # dataset name under paths.datasets
    rrd_episodes: int = 2  # the first this many episodes of a collection are also written as .rrd
    chunk_steps: int = 100  # control steps gathered before a chunk of rows is written to parquet
    shards: int = 1  # independent seed shards (parquet parts) of one collection
    jobs: int = 1  # local parallel shard processes (joblib)
    followers: list[int] = field(default_factory=list)  # mixed sizes: shard s flies followers[s % len] followers (empty: swarm.followers)

    def __post_init__(self) -> None:
        check(self.rrd_episodes >= 0, "collect.rrd_episodes", self.rrd_episodes, "must be >= 0")
        check(self.chunk_steps >= 1, "collect.chunk_steps", self.chunk_steps, "must be >= 1")
        check(self.shards >= 1, "collect.shards", self.shards, "must be >= 1")
        check(self.jobs >= 1, "collect.jobs", self.jobs, "must be >= 1")
        for f in self.followers:
            check(f >= 2, "collect.followers", f, "every swarm size must be >= 2")

    def sizes(self, default: int) -> list[int]:
        """The swarm size of each shard's cycle: ``followers``, or ``[default]`` when it is empty."""
        return list(self.followers) or [default]

    def shard_followers(self, shard: int, default: int) -> int:
        """The swarm size shard ``shard`` flies (a batched world has one size)."""
        sizes = self.sizes(default)
        return sizes[shard % len(sizes)]
