"""What a batch of flights leaves behind: the arrays every output (parquet, rrd, plots) reads."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class FlightLog:
    """T control steps of E parallel flights of N agents (agent 0 the leader).

    Attributes:
        t: (T,) time since the end of take-off [s].
        pos: (T, E, N, 3) positions [m] at the start of each control step.
        vel: (T, E, N, 3) velocities [m/s].
        cmd: (T, E, N, 3) velocity setpoints computed from ``pos`` at that step [m/s]
            (followers hold zero during the leader's head start).
        readings: (T, E, F, N, 4) float32 each follower's readings (see i2sl.contracts.readings).
        alive: (T, E) bool, the flight was still going at that step (steps after its end are padding).
        metrics: per-step swarm metrics, each (T, E): see i2sl.sim.metrics.STEP_METRICS.
        controller: name of the follower controller.
        seeds: (E,) the seed of each flight.
        takeoff_s: (E,) duration of the take-off phase before t = 0 [s].
        end_reason: (E,) str, "time", "collision" or "separation".
        rejected: (E,) non-finite follower setpoints the autopilot refused (None if not counted).
        failed_agent: (E,) agent id of the follower that failed (faults.*), -1 or None without a fault.
    """

    t: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    cmd: np.ndarray
    readings: np.ndarray
    alive: np.ndarray
    metrics: dict[str, np.ndarray]
    controller: str
    seeds: np.ndarray
    takeoff_s: np.ndarray
    end_reason: np.ndarray
    rejected: np.ndarray | None = None
    failed_agent: np.ndarray | None = None

    @property
    def flights(self) -> int:
        """E."""
        return self.pos.shape[1]

    @property
    def agents(self) -> int:
        """N."""
        return self.pos.shape[2]

    @classmethod
    def from_records(cls, records: list, *, controller: str, seeds: np.ndarray, takeoff_s: np.ndarray,
                     end_reason: np.ndarray, rejected: np.ndarray | None = None,
                     failed_agent: np.ndarray | None = None) -> FlightLog:
        """Stack per-step records (:class:`i2sl.rollout.flight.StepRecord`) into a log."""
        from i2sl.sim.metrics import STEP_METRICS

        return cls(
            t=np.array([r.t for r in records]),
            pos=np.stack([r.pos for r in records]),
            vel=np.stack([r.vel for r in records]),
            cmd=np.stack([r.cmd for r in records]),
            readings=np.stack([r.readings for r in records]),
            alive=np.stack([r.alive for r in records]),
            metrics={name: np.stack([r.metrics[name] for r in records]) for name in STEP_METRICS},
            controller=controller, seeds=seeds, takeoff_s=takeoff_s, end_reason=end_reason, rejected=rejected,
            failed_agent=failed_agent)

    def steps_of(self, flight: int) -> int:
        """Number of control steps flight ``flight`` actually flew."""
        return int(self.alive[:, flight].sum())

    def worlds(self, sl: slice, *, controller: str) -> FlightLog:
        """The flights ``sl`` of this log as a log of their own (steps after the last of them ends dropped)."""
        alive = self.alive[:, sl]
        steps = int(np.nonzero(alive.any(axis=1))[0].max()) + 1 if alive.any() else len(self.t)
        return FlightLog(t=self.t[:steps], pos=self.pos[:steps, sl], vel=self.vel[:steps, sl],
                         cmd=self.cmd[:steps, sl], readings=self.readings[:steps, sl], alive=alive[:steps],
                         metrics={k: v[:steps, sl] for k, v in self.metrics.items()}, controller=controller,
                         seeds=self.seeds[sl], takeoff_s=self.takeoff_s[sl], end_reason=self.end_reason[sl],
                         rejected=None if self.rejected is None else self.rejected[sl],
                         failed_agent=None if self.failed_agent is None else self.failed_agent[sl])
