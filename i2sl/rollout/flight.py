"""The flight loop: take-off, head start, then followers under a policy until the flight ends."""

from __future__ import annotations

from collections.abc import Callable, Generator
from dataclasses import dataclass

import numpy as np

from i2sl.contracts.controllers import ReadingsController, TruthController, TruthView
from i2sl.contracts.readings import ReadingWindow, lose
from i2sl.errors import UserError
from i2sl.flocking.relative import FlockingCommand
from i2sl.rollout.config import LeaderConfig
from i2sl.rollout.dagger import EXPERT, HOLD, LEARNER
from i2sl.rollout.faults import Fault
from i2sl.rollout.pilot import make_pilot, pilot_command
from i2sl.rollout.world import World, take_off
from i2sl.sim.metrics import step_metrics

# A follower policy maps what the world offers to (setpoints (E, F, 3) [m/s], who flew (E, F) codes),
# optionally followed by the expert's full answer of this step when it computed one (the labeller
# then reuses it instead of asking the expert again).
Decision = tuple[np.ndarray, np.ndarray] | tuple[np.ndarray, np.ndarray, FlockingCommand | None]
FollowerPolicy = Callable[[TruthView, ReadingWindow, np.random.Generator], Decision]


def controller_policy(controller: TruthController | ReadingsController) -> FollowerPolicy:
    """Wrap a controller as a follower policy; a controller sees only what its type allows."""
    code = EXPERT if isinstance(controller, TruthController) else LEARNER

    labels = getattr(controller, "labels", None)  # the oracle's full answer (F1, F2, command)

    def policy(truth: TruthView, window: ReadingWindow, rng: np.random.Generator) -> Decision:
        lab = None
        if labels is not None:
            lab = labels(truth)
            cmd = lab.command
        elif isinstance(controller, TruthController):
            cmd = controller.command(truth)
        else:
            cmd = controller.command(window)
        return cmd, np.full(cmd.shape[:2], code, dtype=np.int8), lab

    policy.reads_readings = code == LEARNER  # type: ignore[attr-defined]
    if isinstance(controller, ReadingsController):
        policy.observe = controller.observe  # type: ignore[attr-defined]
    return policy


def _reads_readings(policy: FollowerPolicy) -> bool:
    """Whether a policy may look at the reading window (a readings controller or a DAgger learner)."""
    flag = getattr(policy, "reads_readings", None)
    return bool(flag) if flag is not None else getattr(policy, "learner", None) is not None


def silence(readings: np.ndarray, failed: np.ndarray, floor_dbm: float) -> np.ndarray:
    """Readings (E, F, N, C) with every follower's reading of a failed follower lost.

    ``failed`` (E, F) marks the failed followers (agent j + 1); a lost reading carries the
    sensitivity floor ``floor_dbm`` [dBm] as RSS, zero angles, valid 0 and no message; the
    receiver's own state stays (:func:`i2sl.contracts.readings.lose`).
    """
    gone = np.concatenate([np.zeros((failed.shape[0], 1), dtype=bool), failed], axis=1)  # (E, N) transmitters
    return lose(readings, np.broadcast_to(gone[:, None, :], readings.shape[:3]), floor_dbm)


def release_step(leader: LeaderConfig, dt: float) -> int:
    """The control step at which the followers are released: after Li et al.'s warm-up
    (``leader.warmup_s``, 0: none) and the leader's head start (``leader.head_start_s``)."""
    return int(round(leader.warmup_s / dt)) + int(round(leader.head_start_s / dt))


def warmup_velocity(prev: np.ndarray | None, k: int, period_s: float, dt: float, speed_ms: float, worlds: int,
                    agents: int, rng: np.random.Generator) -> np.ndarray:
    """(E, N, 3) Li et al.'s excitation at warm-up step k: a new random horizontal velocity, uniform in
    the disc of radius ``speed_ms``, at the start of every other period, its reverse in between."""
    per = max(1, int(round(period_s / dt)))
    if prev is not None and k % per:
        return prev
    if prev is not None and (k // per) % 2:
        return -prev
    ang = rng.uniform(0.0, 2 * np.pi, (worlds, agents))
    rad = speed_ms * np.sqrt(rng.random((worlds, agents)))
    return np.stack([rad * np.cos(ang), rad * np.sin(ang), np.zeros_like(ang)], axis=-1)


@dataclass(frozen=True, slots=True)
class StepRecord:
    """What one control step of E worlds produced (handed to the sink, then dropped).

    Attributes:
        k: control step index; t = k / control_hz [s] since the end of take-off.
        t: time [s].
        pos: (E, N, 3) positions [m] the commands were computed from.
        vel: (E, N, 3) velocities [m/s].
        cmd: (E, N, 3) velocity setpoints [m/s] (leader from its pilot, followers from the policy).
        readings: (E, F, N, C) float32 readings at this step.
        executed_by: (E, F) int8 EXPERT / LEARNER / HOLD.
        alive: (E,) bool, the flight is still going at this step.
        metrics: per-step metrics, each (E,).
        labels: the expert's answer for ``pos`` / ``vel`` if the policy computed it this step
            (None during the head start, or when no expert flew).
    """

    k: int
    t: float
    pos: np.ndarray
    vel: np.ndarray
    cmd: np.ndarray
    readings: np.ndarray
    executed_by: np.ndarray
    alive: np.ndarray
    metrics: dict[str, np.ndarray]
    labels: FlockingCommand | None = None


@dataclass(frozen=True, slots=True)
class FlightEnd:
    """How each flight ended.

    Attributes:
        steps: (E,) control steps flown.
        reason: (E,) "time", "collision" or "separation".
        takeoff_s: (E,) take-off duration [s].
        rejected: (E,) non-finite setpoints refused by the autopilot.
    """

    steps: np.ndarray
    reason: np.ndarray
    takeoff_s: np.ndarray
    rejected: np.ndarray


def run_flights(world: World, policy: FollowerPolicy, start: np.ndarray, rng: np.random.Generator, *,
                history: int, max_duration_s: float, tail_s: float, stop_on_collision: bool = True,
                stop_on_separation: bool = True, on_step: Callable[[StepRecord], None] | None = None,
                on_progress: Callable[[int], None] | None = None, fault: Fault | None = None) -> FlightEnd:
    """Fly E worlds in lock-step until every flight has ended.

    A flight ends at a collision (the leader included unless ``sim.stop_at_leader_contact`` is
    off) or separation (if enabled), ``tail_s`` after its leader finished
    the path, or at ``max_duration_s``. Ended worlds keep being simulated (cheaper than
    compacting) but are marked not alive.

    With a ``fault`` (:mod:`i2sl.rollout.faults`), from ``fault.time_s`` on each flight's failed
    follower gets a zero velocity setpoint (it hovers where it is; ``executed_by`` says HOLD),
    its readings are lost to the others if its radio is off, and it is excluded from the
    separation metrics (so it neither ends the flight nor counts as a separation); its
    collisions still count. Before ``fault.time_s`` the flight is step for step the fault-free one.

    Args:
        world: the world.
        policy: the followers' policy.
        start: (E, N, 3) spawn positions [m] (z replaced by take-off).
        rng: generator for noise, wind and the random pilot.
        history: reading-window length H.
        max_duration_s: time limit after take-off [s].
        tail_s: flight time after the leader's path ends [s].
        stop_on_collision: a collision ends the flight.
        stop_on_separation: a separation ends the flight.
        on_step: sink called with each step's record.
        on_progress: called with the step index after each step.
        fault: the failed follower of each flight (None: no fault).
    """
    steps = flight_steps(world, start, rng, history=history, max_duration_s=max_duration_s, tail_s=tail_s,
                         stop_on_collision=stop_on_collision, stop_on_separation=stop_on_separation,
                         on_step=on_step, on_progress=on_progress, fault=fault, reads_readings=_reads_readings(policy),
                         observe=getattr(policy, "observe", None))
    try:
        request = next(steps)
        while True:
            request = steps.send(policy(*request, rng))
    except StopIteration as end:
        return end.value


# What the flight loop asks its policy at each released step: the true state and the reading window.
PolicyRequest = tuple[TruthView, ReadingWindow]


def flight_steps(world: World, start: np.ndarray, rng: np.random.Generator, *, history: int, max_duration_s: float,
                 tail_s: float, stop_on_collision: bool = True, stop_on_separation: bool = True,
                 on_step: Callable[[StepRecord], None] | None = None,
                 on_progress: Callable[[int], None] | None = None, fault: Fault | None = None,
                 reads_readings: bool = False,
                 observe: Callable[[ReadingWindow], None] | None = None) -> Generator[PolicyRequest, Decision, FlightEnd]:
    """:func:`run_flights` as a generator: it yields a :data:`PolicyRequest` wherever run_flights calls its
    policy, is sent the policy's :data:`Decision` back, and returns the :class:`FlightEnd`.

    The caller decides how the policy is asked, so several flights (each with its own world and
    generator, consumed exactly as in run_flights) can share one controller call per step
    (:func:`i2sl.rollout.experiment.fly_experiments`). ``reads_readings``: the policy may look at
    the reading window (see run_flights' refusal under a neighbour cap); ``observe``: the policy's
    hook for the steps where the followers do not decide (its ``observe``), called here.
    """
    if world.neighbour_cap and reads_readings and not world.sensor.k_strongest:
        raise UserError(f"sensor.k_strongest={world.sensor.k_strongest}: under flocking.max_neighbours="
                        f"{world.flocking.max_neighbours} a sensor-only controller reads its k strongest neighbours; "
                        "set sensor.k_strongest >= 1 (e.g. 8), fly the oracle, or set flocking.max_neighbours=0")
    state, takeoff_s = take_off(world, start, rng)
    e, n, _ = state.pos.shape
    pilot = make_pilot(world.leader, state.pos[:, 0, :], rng, followers=state.pos[:, 1:, :],
                       gap_m=world.swarm.path_clearance_m)
    buffer = world.receiver(history)  # every reading, or the leader and the k strongest (sensor.k_strongest)
    dt = world.sim.control_dt
    warm_k = int(round(world.leader.warmup_s / dt))  # Li et al.'s excitation first (0: none)
    release_k = release_step(world.leader, dt)
    max_k = int(round(max_duration_s / dt)) + warm_k
    excite = None  # (E, N, 3) the warm-up velocity of this period
    alive = np.ones(e, dtype=bool)
    steps = np.zeros(e, dtype=np.int64)
    reason = np.full(e, "time", dtype=object)
    done_since = np.full(e, -1, dtype=np.int64)
    tail_k = int(round(tail_s / dt))
    sensor_state = None  # per-link radio state of stateful profiles, threaded through the steps
    if fault is not None and world.neighbour_cap and not fault.radio_on:
        raise UserError("faults.radio_on=false needs the agent-indexed readings; set flocking.max_neighbours=0")
    for k in range(max_k):
        failed = fault.failed(k * dt, n - 1) if fault is not None else None  # (E, F) bool
        readings, sensor_state = world.sense_step(state.pos, sensor_state, rng, state.vel)  # (E, F, N, C), fresh each step
        if failed is not None and not fault.radio_on and failed.any():
            readings = silence(readings, failed, world.sensor.sensitivity_dbm)
        window = buffer.push(readings, world.link_ids(state.pos) if world.sensor.k_strongest else None)
        cmd = np.zeros((e, n, 3))
        if k < warm_k:  # every agent flies the excitation; the pilot has not started
            excite = warmup_velocity(excite, k, world.leader.warmup_period_s, dt, world.leader.warmup_speed_ms, e, n, rng)
            cmd[:] = excite
        else:
            pilot, lead_cmd = pilot_command(pilot, state.pos[:, 0, :])
            cmd[:, 0] = lead_cmd
        labels = None
        if k >= release_k:
            decision = yield TruthView(pos=state.pos, vel=state.vel), window
            fol, who = decision[0], decision[1]
            labels = decision[2] if len(decision) > 2 else None
            cmd[:, 1:] = fol
        else:  # the warm-up and the leader's head start: followers do not decide, they gather readings
            who = np.full((e, n - 1), HOLD, dtype=np.int8)
            if observe is not None:  # an estimator keeps running while its follower hovers
                observe(window)
        if failed is not None and failed.any():  # the failed follower hovers, whatever its controller says
            cmd[:, 1:][failed] = 0.0
            who = np.where(failed, HOLD, who).astype(np.int8)
        m = step_metrics(state.pos, state.vel, world.sim.collision_distance_m, world.sim.separation_distance_m,
                         neighbours=world.neighbours(state.pos),
                         excluded=failed if failed is not None and failed.any() else None,
                         ellipsoid=world.sim.ellipsoid, floor_contact_m=world.sim.floor_contact_m)
        if on_step is not None:
            on_step(StepRecord(k=k, t=k * dt, pos=state.pos, vel=state.vel, cmd=cmd,
                               readings=readings, executed_by=who, alive=alive.copy(), metrics=m,
                               labels=labels))
        steps += alive
        done_since = np.where((done_since < 0) & pilot.done, k, done_since)
        # a collision counts the leader (metrics); whether it ends the flight is the world's rule
        hit = m["colliding_pairs"] if world.sim.stop_at_leader_contact else m["follower_colliding_pairs"]
        collided = (hit > 0) & stop_on_collision
        separated = (m["separated"] > 0) & stop_on_separation
        reason = np.where(alive & collided, "collision", np.where(alive & separated, "separation", reason))
        alive &= ~(collided | separated) & ~((done_since >= 0) & (k - done_since >= tail_k))
        if on_progress is not None:
            on_progress(k)
        if not alive.any():
            break
        state = world.physics.step(state, cmd, rng)
    return FlightEnd(steps=steps, reason=reason.astype(str), takeoff_s=takeoff_s, rejected=state.rejected)
