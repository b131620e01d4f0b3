"""Velocity-step and turn responses of a physics engine, and their figures of merit (numpy only).

Every manoeuvre is one vehicle of one batch (the physics has no interaction between vehicles), so
an engine flies all of them in one run. The setpoint is held constant except at the manoeuvre's
start, so sampling at 100 Hz (control period 0.01 s) gives the same dynamics as the 10 Hz loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from i2sl.physics.interface import Physics

SAMPLE_HZ = 100  # response sampling rate [Hz] (the engines are stepped at this control rate)


@dataclass(frozen=True)
class Manoeuvre:
    """A setpoint change at t = 0 after a settled pre-phase.

    Attributes:
        name: label.
        before: (3,) setpoint during the pre-phase [m/s].
        after: (3,) setpoint from t = 0 [m/s].
        axis: the axis whose velocity the step metrics are read on (0 x, 1 y, 2 z).
    """

    name: str
    before: tuple[float, float, float]
    after: tuple[float, float, float]
    axis: int


MANOEUVRES = (
    Manoeuvre("x 0->1 m/s", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 0),
    Manoeuvre("x 0->2 m/s", (0.0, 0.0, 0.0), (2.0, 0.0, 0.0), 0),
    Manoeuvre("z 0->1 m/s", (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), 2),
    Manoeuvre("z 0->2 m/s", (0.0, 0.0, 0.0), (0.0, 0.0, 2.0), 2),
    Manoeuvre("turn 90° at 1 m/s", (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), 1),
)


def fly_manoeuvres(physics: Physics, manoeuvres: tuple[Manoeuvre, ...], *, pre_s: float, duration_s: float,
                   altitude_m: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Fly every manoeuvre as one vehicle of one world, sampled at :data:`SAMPLE_HZ`.

    Args:
        physics: the engine, built with control period 1 / SAMPLE_HZ and speed limits above the setpoints.
        manoeuvres: M manoeuvres.
        pre_s: pre-phase under ``before`` [s] (the turn needs its 1 m/s to settle).
        duration_s: time after the change [s].
        altitude_m: start altitude [m].
        rng: generator (the engines here draw nothing without wind).

    Returns:
        t (T,) [s] from the change, and velocities (T, M, 3) [m/s]; t[0] = 0 is the last sample
        before the new setpoint acts.
    """
    m = len(manoeuvres)
    pos = np.zeros((1, m, 3))
    pos[0, :, 1] = 20.0 * np.arange(m)
    pos[0, :, 2] = altitude_m
    before = np.array([mv.before for mv in manoeuvres])[None]  # (1, M, 3)
    after = np.array([mv.after for mv in manoeuvres])[None]
    state = physics.hover(pos)
    for _ in range(int(round(pre_s * SAMPLE_HZ))):
        state = physics.step(state, before, rng)
    vel = [state.vel[0]]
    for _ in range(int(round(duration_s * SAMPLE_HZ))):
        state = physics.step(state, after, rng)
        vel.append(state.vel[0])
    return np.arange(len(vel)) / SAMPLE_HZ, np.stack(vel)


def _crossing(t: np.ndarray, y: np.ndarray, level: float) -> float:
    """First time y reaches ``level`` (linear interpolation between samples), NaN if never."""
    idx = np.flatnonzero(y >= level)
    if idx.size == 0:
        return float("nan")
    k = idx[0]
    if k == 0:
        return float(t[0])
    return float(t[k - 1] + (level - y[k - 1]) / (y[k] - y[k - 1]) * (t[k] - t[k - 1]))


def step_metrics(t: np.ndarray, vel: np.ndarray, mv: Manoeuvre, band: float) -> dict[str, float]:
    """Rise time (10-90 %), overshoot, settling time (``band`` of the step) and RMS tracking error.

    Args:
        t: (T,) time from the change [s].
        vel: (T, 3) velocity of the vehicle that flew ``mv`` [m/s].
        mv: the manoeuvre.
        band: settling band as a fraction of the step (0.05 = 5 %).

    Returns:
        rise_s, overshoot_pct, settle_s (last exit from the band; NaN if still outside at the end),
        rms_ms (RMS over the window of |v_sp - v|, all three axes).
    """
    start, end = mv.before[mv.axis], mv.after[mv.axis]
    size = end - start
    y = (vel[:, mv.axis] - start) / size  # normalised 0 -> 1
    rise = _crossing(t, y, 0.9) - _crossing(t, y, 0.1)
    over = max(0.0, float(y.max()) - 1.0) * 100.0
    outside = np.flatnonzero(np.abs(y - 1.0) > band)
    settle = float("nan") if outside.size and outside[-1] == len(y) - 1 else (
        float(t[outside[-1] + 1]) if outside.size else 0.0)
    err = np.asarray(mv.after)[None] - vel  # (T, 3)
    rms = float(np.sqrt(np.mean(np.einsum("tc,tc->t", err, err))))
    return {"rise_s": float(rise), "overshoot_pct": over, "settle_s": settle, "rms_ms": rms}
