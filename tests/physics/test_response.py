"""Figures of merit of the response comparison, against closed forms of a first-order lag."""

from __future__ import annotations

import numpy as np
import pytest

from i2sl.physics.interface import ReducedPhysics
from i2sl.physics.response import MANOEUVRES, SAMPLE_HZ, Manoeuvre, fly_manoeuvres, step_metrics
from i2sl.sim.config import SimConfig, SwarmConfig, VehicleConfig
from i2sl.sim.state import make_params


def test_metrics_of_an_exact_first_order_lag() -> None:
    tau = 0.4
    t = np.arange(0, 6, 0.001)
    mv = Manoeuvre("x", (0.0, 0.0, 0.0), (2.0, 0.0, 0.0), 0)
    vel = np.zeros((t.size, 3))
    vel[:, 0] = 2.0 * (1 - np.exp(-t / tau))
    m = step_metrics(t, vel, mv, band=0.05)
    assert m["rise_s"] == pytest.approx(tau * np.log(9), abs=2e-3)  # 10-90 % of a first-order lag
    assert m["settle_s"] == pytest.approx(tau * np.log(20), abs=2e-3)  # inside 5 % from tau ln 20
    assert m["overshoot_pct"] == 0.0
    assert m["rms_ms"] == pytest.approx(np.sqrt(np.mean((2 * np.exp(-t / tau)) ** 2)), rel=1e-9)


def test_overshoot_and_never_settling() -> None:
    t = np.arange(0, 5, 0.01)
    mv = Manoeuvre("z", (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), 2)
    vel = np.zeros((t.size, 3))
    vel[:, 2] = 1 - np.exp(-t) * np.cos(4 * t)
    m = step_metrics(t, vel, mv, band=0.02)
    assert m["overshoot_pct"] == pytest.approx(100 * np.max(-np.exp(-t) * np.cos(4 * t)), rel=1e-6)
    vel[:, 2] = 0.5  # stuck at half: no rise to 90 %, never settles
    m = step_metrics(t, vel, mv, band=0.02)
    assert np.isnan(m["rise_s"]) and np.isnan(m["settle_s"])


def test_the_first_order_model_flies_its_closed_form() -> None:
    tau = 0.3
    sim = SimConfig(control_hz=SAMPLE_HZ, vehicle=VehicleConfig(model="first_order", tau_first_order_s=tau))
    ph = ReducedPhysics(make_params(sim, SwarmConfig(followers=len(MANOEUVRES) - 1), 10.0)).with_max_speed(
        np.full(len(MANOEUVRES), 10.0))
    t, vel = fly_manoeuvres(ph, MANOEUVRES, pre_s=3.0, duration_s=4.0, altitude_m=45.0, rng=np.random.default_rng(0))
    for i, mv in enumerate(MANOEUVRES):
        m = step_metrics(t, vel[:, i], mv, band=0.05)
        assert m["rise_s"] == pytest.approx(tau * np.log(9), abs=0.01), mv.name
        assert m["overshoot_pct"] < 1e-6
