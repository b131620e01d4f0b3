"""Seeded flights of an experiment, accumulated into a :class:`FlightLog`."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from i2sl.contracts.controllers import ReadingsController, TruthController, TruthView
from i2sl.contracts.readings import ReadingWindow
from i2sl.rollout.config import ExperimentConfig
from i2sl.rollout.faults import check_fault_time, make_fault
from i2sl.rollout.flight import StepRecord, controller_policy, flight_steps, run_flights
from i2sl.rollout.log import FlightLog
from i2sl.rollout.pilot import check_path_clearance, head_start_path
from i2sl.rollout.world import World
from i2sl.sim.spawn import spawn


class _Accumulator:
    """Sink that keeps every step (flights are short; collection streams instead)."""

    def __init__(self) -> None:
        self.records: list[StepRecord] = []

    def __call__(self, rec: StepRecord) -> None:
        self.records.append(rec)


def fly_experiment(world: World, controller: TruthController | ReadingsController, exp: ExperimentConfig,
                   rng: np.random.Generator, seed: int,
                   on_progress: Callable[[int], None] | None = None) -> FlightLog:
    """Fly ``exp.flights`` flights as parallel worlds and log them.

    Args:
        world: the world (its leader config selects the pilot).
        controller: the followers' controller.
        exp: experiment config (flights, tail, limits).
        rng: generator, derived from the run's root seed.
        seed: the root seed, recorded per flight as ``seed + index`` (also the seed of each
            flight's failed follower under ``world.faults``).
        on_progress: called with the step index.
    """
    return fly_experiments([(world, exp, rng)], controller, seed, on_progress=on_progress)[0]


def shares_calls(controller: TruthController | ReadingsController) -> bool:
    """Whether one instance of ``controller`` may fly several experiments' worlds in one call per step:
    it keeps no per-world state (its ``reset`` and ``observe`` are the interface's no-ops), so every row
    of its answer depends only on that row's input."""
    kind = type(controller)
    return (kind.reset in (TruthController.reset, ReadingsController.reset)
            and getattr(kind, "observe", ReadingsController.observe) is ReadingsController.observe)


def fly_experiments(cells: list[tuple[World, ExperimentConfig, np.random.Generator]],
                    controller: TruthController | ReadingsController, seed: int,
                    on_progress: Callable[[int], None] | None = None) -> list[FlightLog]:
    """:func:`fly_experiment` of each (world, experiment, generator) cell, all with one controller call per step.

    Each cell is set up and flown as :func:`fly_experiment` flies it, with its own world and
    generator (so the same draws in the same order); only the controller is asked once per step
    for the worlds of every cell still flying, their rows concatenated (one torch call instead of
    one per cell). With one cell this is fly_experiment; with several, ``controller`` must keep no
    per-world state (:func:`shares_calls`).

    Returns:
        one :class:`FlightLog` per cell, in order.
    """
    if len(cells) > 1 and not shares_calls(controller):
        raise ValueError(f"controller {controller.name!r} keeps per-world state: fly its cells one by one")
    controller.reset(sum(exp.flights for _, exp, _ in cells))
    policy = controller_policy(controller)
    history = getattr(controller, "history", 5)
    flights, sinks, ends, seeds_of, faults = [], [], [], [], []
    for world, exp, rng in cells:
        e = exp.flights
        world.faults.check_swarm(world.swarm.followers, exp.max_duration_s)
        check_fault_time(world.faults, world.leader, exp.tail_s, exp.name)
        check_path_clearance(world.leader, world.swarm)  # a fixed path must not fly into the line or grid
        seeds = seed + np.arange(e)
        fault = make_fault(world.faults, seeds, world.swarm.followers)
        start, _ = spawn(e, world.swarm, world.sim.takeoff_altitude_m, rng, clear_path_m=head_start_path(world.leader))
        sink = _Accumulator()
        flights.append(flight_steps(world, start, rng, history=history, max_duration_s=exp.max_duration_s,
                                    tail_s=exp.tail_s, stop_on_collision=exp.stop_on_collision,
                                    stop_on_separation=exp.stop_on_separation, on_step=sink,
                                    on_progress=on_progress, fault=fault, reads_readings=policy.reads_readings,
                                    observe=getattr(policy, "observe", None)))
        sinks.append(sink)
        seeds_of.append(seeds)
        faults.append(fault)
        ends.append(None)
    pending = {}
    for i, steps in enumerate(flights):
        _advance(i, steps, None, pending, ends)
    while pending:  # one step of every cell that asks: one controller call for all their worlds
        order = list(pending)
        truths, windows = [pending[i][0] for i in order], [pending[i][1] for i in order]
        split = np.cumsum([t.pos.shape[0] for t in truths])[:-1]
        ids = None if windows[0].ids is None else np.concatenate([w.ids for w in windows])
        cmd, who, labels = policy(TruthView(pos=np.concatenate([t.pos for t in truths]),
                                            vel=np.concatenate([t.vel for t in truths])),
                                  ReadingWindow(np.concatenate([w.readings for w in windows]), ids), cells[0][2])
        pending = {}
        for i, c, w, lab in zip(order, np.split(cmd, split), np.split(who, split), _split_labels(labels, split),
                                strict=True):
            _advance(i, flights[i], (c, w, lab), pending, ends)
    return [FlightLog.from_records(sink.records, controller=controller.name, seeds=seeds, takeoff_s=end.takeoff_s,
                                   end_reason=end.reason, rejected=end.rejected,
                                   failed_agent=None if fault is None else fault.agent)
            for sink, seeds, end, fault in zip(sinks, seeds_of, ends, faults, strict=True)]


def _advance(i: int, steps, decision, pending: dict, ends: list) -> None:  # noqa: ANN001
    """Run cell ``i``'s flight to its next policy request (into ``pending``) or its end (into ``ends``)."""
    try:
        pending[i] = next(steps) if decision is None else steps.send(decision)
    except StopIteration as end:
        ends[i] = end.value


def _split_labels(labels, split: np.ndarray) -> list:  # noqa: ANN001
    """The expert's answer of a concatenated step, split back per cell (None stays None)."""
    if labels is None:
        return [None] * (len(split) + 1)
    parts = {f.name: np.split(getattr(labels, f.name), split) for f in dataclasses.fields(labels)
             if getattr(labels, f.name) is not None}
    return [dataclasses.replace(labels, **{k: v[j] for k, v in parts.items()}) for j in range(len(split) + 1)]


def fly_experiment_stacked(world: World, controllers: list[TruthController | ReadingsController],
                           exp: ExperimentConfig, rng: np.random.Generator, seed: int,
                           on_progress: Callable[[int], None] | None = None) -> list[FlightLog]:
    """Fly ``exp.flights`` flights per controller, every controller's flights in one batch of worlds.

    The K controllers fly K copies of the same E spawns as K × E parallel worlds of one world
    batch (one physics batch: RotorPy's cost per step is mostly per call, not per vehicle), so
    each controller's flight i starts from the same spawn and follows the same leader path; sensor
    noise and gusts are drawn per world, so each controller sees its own draws of them.

    Returns:
        one :class:`FlightLog` per controller, in order, each with E flights.
    """
    e, k = exp.flights, len(controllers)
    world.faults.check_swarm(world.swarm.followers, exp.max_duration_s)
    check_fault_time(world.faults, world.leader, exp.tail_s, exp.name)
    check_path_clearance(world.leader, world.swarm)  # a fixed path must not fly into the line or grid
    seeds = np.tile(seed + np.arange(e), k)
    fault = make_fault(world.faults, seeds, world.swarm.followers)  # controller j's flight i fails as flight i
    start, _ = spawn(e, world.swarm, world.sim.takeoff_altitude_m, rng, clear_path_m=head_start_path(world.leader))
    for c in controllers:
        c.reset(e)
    policies = [controller_policy(c) for c in controllers]
    hist = [getattr(c, "history", 5) for c in controllers]
    history = max(hist)

    def policy(truth: TruthView, window: ReadingWindow, rng_: np.random.Generator) -> tuple:
        cmds, whos = [], []
        for j, (p, h) in enumerate(zip(policies, hist, strict=True)):
            sl = slice(j * e, (j + 1) * e)
            d = p(TruthView(pos=truth.pos[sl], vel=truth.vel[sl]), ReadingWindow(window.readings[sl, :, history - h:]),
                  rng_)
            cmds.append(d[0])
            whos.append(d[1])
        return np.concatenate(cmds), np.concatenate(whos), None

    policy.reads_readings = any(getattr(p, "reads_readings", False) for p in policies)  # type: ignore[attr-defined]
    sink = _Accumulator()
    end = run_flights(world, policy, np.concatenate([start] * k), rng, history=history,
                      max_duration_s=exp.max_duration_s, tail_s=exp.tail_s,
                      stop_on_collision=exp.stop_on_collision, stop_on_separation=exp.stop_on_separation,
                      on_step=sink, on_progress=on_progress, fault=fault)
    log = FlightLog.from_records(sink.records, controller="stack", seeds=seeds,
                                 takeoff_s=end.takeoff_s, end_reason=end.reason, rejected=end.rejected,
                                 failed_agent=None if fault is None else fault.agent)
    return [log.worlds(slice(j * e, (j + 1) * e), controller=c.name) for j, c in enumerate(controllers)]
