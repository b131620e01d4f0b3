"""The swarm as a multi-agent environment: PettingZoo's ``ParallelEnv`` (:class:`SwarmEnv`) and E worlds at once
(:class:`BatchedSwarmEnv`).

Agents
    The followers, ``follower_1`` .. ``follower_F`` (``swarm.followers``). The leader is not an agent:
    it flies its pilot (``leader.*``) as in every i2sl flight.

Observation
    Each follower's own reading window, exactly what a :class:`~i2sl.contracts.controllers.ReadingsController`
    receives, as one float32 Box (1 + K, H, C): slot 0 the leader's readings, slots 1..K the other
    followers' in :meth:`ReadingWindow.neighbours` order (ascending id, or the k strongest first under
    ``sensor.k_strongest``; K = F - 1 or k), H = ``model.history`` steps oldest first, C channels of
    :mod:`i2sl.contracts.readings`: 4 (RSS [dBm], azimuth [rad], elevation [rad], valid), or 12 with
    ``sensor.messages`` (``sensor=uwb_twr``: then each neighbour's message, vx, vy [m/s], yaw rate
    [rad/s] and height [m], 0 when the reading is lost, and the follower's own vx, vy, yaw rate and
    height, kept when it is lost; these 8 are unbounded in the Box). It is
    ``ReadingWindow.rows()`` with the leader put in front, the layout of the C export and the ONNX
    runner. ``env.window`` holds the :class:`ReadingWindow` itself, for a controller's ``command``.

Action
    Each follower's velocity setpoint, Box(-vmax, vmax, (3,)) [m/s] with vmax = ``flocking.vmax_ms``;
    the world then clamps the norm to ``swarm.follower_max_speed_ms``, as the autopilot does. Any real
    dtype is taken as float64 (no float32 rounding of a controller's command). A missing agent, a shape
    other than (3,) or a non-finite value is a ``ValueError``.

Step
    One control period (``sim.control_hz``), the same world step as
    :func:`i2sl.rollout.flight.run_flights`: the leader's pilot command and the followers' actions go to
    ``world.physics.step``, then the new state is sensed (``world.sense_step``, pushed through
    ``world.receiver(H)``) and judged by :func:`i2sl.sim.metrics.step_metrics`. One generator drives
    spawn, take-off, pilot, sensor noise and wind, in run_flights' order, so stepping the env with a
    controller's commands flies the flight ``fly_experiment`` flies with the same generator
    (:func:`~i2sl.env.batched.episode_rng`); ``tests/env`` checks it with the oracle, step for step.

Head start
    ``reset()`` takes off, then flies the leader's ``leader.head_start_s`` with every follower hovering
    (zero setpoints, as run_flights does) while the readings fill the window; its observation is the one
    of the first step at which the followers act. If the head start already ended the flight (a
    collision, or a time limit shorter than the head start), the first ``step`` moves nothing and
    reports the end.

Episode end
    Terminated at a collision (``sim.stop_at_leader_contact`` decides whether the leader counts) or a
    separation, when ``experiment.stop_on_collision`` / ``stop_on_separation`` ask for it; truncated at
    ``experiment.max_duration_s`` or ``experiment.tail_s`` after the leader finished its path. Every
    follower ends together. There is no failed follower (``faults=none``; others are refused).

Reward (per follower and step, :mod:`i2sl.env.reward`)
    ``-(w_spacing * spacing + w_leader * leader + w_collision * collision + w_expert * |a - pi*|)``:
    spacing is how far the nearest follower lies outside [1, 6] m, leader how far the leader lies
    beyond 12 m, collision 1 when the world counts a colliding pair (the world's metric, sphere or
    ellipsoid, shared by every follower of the world), and with ``expert_reward=True`` (weight 1) or a
    weight, the distance [m/s] to the oracle's command (:class:`~i2sl.flocking.controllers.OracleController`)
    on the state the action was chosen from. Lengths scale with ``leader.scale``. The terms are in
    each agent's info.

Overrides and seeding
    ``SwarmEnv(overrides=["sensor=uwb", "swarm.followers=10"])`` composes the i2sl config
    (:func:`i2sl.config.compose.load_config`: an unknown key or a bad value is a one-line
    ``ConfigError``) and builds its world (:func:`i2sl.workflow.build.world_from_config`).
    ``reset(seed=s)`` (default ``seed``) makes episode 0 of root seed s; a reset without a seed starts
    the next episode of that seed. Episode j draws from ``derive_rng(s, "env", j)``.

Batched
    :class:`BatchedSwarmEnv` steps E worlds at once: observations (E, F, 1 + K, H, C), actions
    (E, F, 3), rewards (E, F), terminated / truncated (E,) for the worlds that ended at that step. A
    world that ended keeps being simulated with reward 0 (``info["alive"]`` False), as run_flights
    keeps ended worlds; auto-reset (default on) starts a new batch of E flights at the step where the
    last one ends, returning its first observations (the old ones in ``info["final_obs"]``).

Rendering
    ``render_mode="rerun"``: each ``render()`` logs the agents' positions at the current step
    (``step`` and ``episode`` timelines) to the recording ``render_path`` (an .rrd file; rerun is
    imported only then); ``close()`` completes the file.
"""

from i2sl.env.batched import BatchedSwarmEnv, episode_rng, window_observation
from i2sl.env.parallel import SwarmEnv
from i2sl.env.reward import RewardConfig

__all__ = ["BatchedSwarmEnv", "RewardConfig", "SwarmEnv", "episode_rng", "window_observation"]
