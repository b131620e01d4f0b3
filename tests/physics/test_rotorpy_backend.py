"""The RotorPy backend: hover, step response, determinism, refusals, batching, world plumbing."""

from __future__ import annotations

import numpy as np
import pytest

from i2sl.physics.interface import ReducedPhysics
from i2sl.physics.rotorpy_backend import RigidState, RotorPyPhysics, rotorpy_physics
from i2sl.sim.config import RotorPyConfig, SimConfig, SwarmConfig
from i2sl.sim.dynamics import step
from i2sl.sim.state import hovering, make_params

HOVER_DRIFT_M = 0.01  # stated hover drift bound over 10 s [m]
CONTROL_HZ = 10


def _physics(**rotorpy: object) -> RotorPyPhysics:
    sim = SimConfig(engine="rotorpy", takeoff="instant", rotorpy=RotorPyConfig(**rotorpy))
    return rotorpy_physics(sim, make_params(sim, SwarmConfig(followers=3), 2.0))


def _start(e: int = 1, n: int = 4) -> np.ndarray:
    pos = np.zeros((e, n, 3))
    pos[..., 1] = np.arange(n) * 2.0
    pos[..., 2] = 45.0
    pos[:, :, 0] = np.arange(e)[:, None] * 10.0
    return pos


def _fly(ph: RotorPyPhysics, pos: np.ndarray, sp: np.ndarray, seconds: float, seed: int = 0):
    state = ph.hover(pos)
    rng = np.random.default_rng(seed)
    vel = []
    for _ in range(int(seconds * CONTROL_HZ)):
        state = ph.step(state, sp, rng)
        vel.append(state.vel)
    return state, np.stack(vel)  # (T, E, N, 3)


@pytest.fixture(scope="module")
def ten_seconds() -> tuple[np.ndarray, np.ndarray, RigidState]:
    """One 10 s flight of 2 worlds x 4 independent vehicles (the physics has no interaction).

    World 0: hover, +x step 1 m/s, +z step 1 m/s, NaN setpoint; world 1: inf setpoint, -y step
    1 m/s, hover, 5 m/s asked of a follower (limit 1 m/s). Returns the start (E, N, 3), the
    velocities (T, E, N, 3) and the final state.
    """
    pos = _start(e=2, n=4)
    sp = np.zeros_like(pos)
    sp[0, 1, 0] = 1.0
    sp[0, 2, 2] = 1.0
    sp[0, 3] = [np.nan, 0.0, 0.0]
    sp[1, 0] = [np.inf, -np.inf, 0.0]
    sp[1, 1, 1] = -1.0
    sp[1, 3, 0] = 5.0
    ph = _physics()
    state, vel = _fly(ph, pos, sp, 10.0)
    return pos, vel, state


def test_hover_stays_within_the_stated_drift_for_10_s(ten_seconds) -> None:
    pos, vel, state = ten_seconds
    for w, a in ((0, 0), (1, 2)):
        assert np.abs(state.pos[w, a] - pos[w, a]).max() < HOVER_DRIFT_M
        assert np.abs(vel[:, w, a]).max() < 0.01
    assert np.isfinite(state.quat).all() and np.allclose(np.linalg.norm(state.quat, axis=-1), 1.0)


@pytest.mark.parametrize(("world", "agent", "axis", "sign"), [(0, 1, 0, 1.0), (0, 2, 2, 1.0), (1, 1, 1, -1.0)])
def test_a_1_m_s_step_settles_to_1_within_5_percent(ten_seconds, world, agent, axis, sign) -> None:
    _, vel, _ = ten_seconds
    v = sign * vel[:, world, agent, axis]  # (T,)
    late = v[int(6 * CONTROL_HZ):]  # from 6 s on every sample is inside the band
    assert np.abs(late - 1.0).max() <= 0.05, late.min()
    assert v.max() < 1.25  # no wild overshoot
    other = [a for a in range(3) if a != axis]
    assert np.abs(vel[:, world, agent][:, other]).max() < 0.1


def test_non_finite_setpoints_are_refused_and_counted_as_in_the_reduced_model(ten_seconds) -> None:
    pos, vel, state = ten_seconds
    assert np.isfinite(state.pos).all() and np.isfinite(state.vel).all()
    assert np.abs(vel[:, 0, 3]).max() < 0.01 and np.abs(vel[:, 1, 0]).max() < 0.01  # refused: hover
    np.testing.assert_array_equal(state.rejected, [100, 100])  # one per world per control step
    sim = SimConfig()
    reduced = ReducedPhysics(make_params(sim, SwarmConfig(followers=3), 2.0))
    sp = np.zeros_like(pos)
    sp[0, 3] = [np.nan, 0.0, 0.0]
    sp[1, 0] = [np.inf, -np.inf, 0.0]
    r = reduced.hover(pos)
    rng = np.random.default_rng(0)
    for _ in range(100):
        r = reduced.step(r, sp, rng)
    np.testing.assert_array_equal(state.rejected, r.rejected)


def test_speed_limits_of_the_roles_hold(ten_seconds) -> None:
    _, vel, _ = ten_seconds
    assert abs(vel[-1, 1, 3, 0] - 1.0) < 0.05  # a follower asked for 5 m/s flies its 1 m/s limit


def test_deterministic_per_seed_with_motor_noise_0_and_gusts_seeded() -> None:
    pos = _start(e=2)
    sp = np.zeros_like(pos)
    sp[..., 0] = 1.0
    a, _ = _fly(_physics(), pos, sp, 0.5, seed=1)
    b, _ = _fly(_physics(), pos, sp, 0.5, seed=2)
    np.testing.assert_array_equal(a.pos, b.pos)  # no noise anywhere: the seed does not matter
    gusty = dict(gust=True, gust_mean_ms=[1.0, 0.0, 0.0], gust_sigma_ms=0.5)
    g1, _ = _fly(_physics(**gusty), pos, sp, 0.5, seed=3)
    g2, _ = _fly(_physics(**gusty), pos, sp, 0.5, seed=3)
    g3, _ = _fly(_physics(**gusty), pos, sp, 0.5, seed=4)
    np.testing.assert_array_equal(g1.pos, g2.pos)
    np.testing.assert_array_equal(g1.wind, g2.wind)
    assert not np.array_equal(g1.wind, g3.wind)
    assert not np.array_equal(g1.wind[0], g1.wind[1])  # one gust per world


def test_step_is_pure() -> None:
    ph = _physics(gust=True, gust_sigma_ms=0.5)
    pos = _start()
    state = ph.hover(pos)
    state = ph.step(state, np.ones_like(pos), np.random.default_rng(0))
    before = {k: getattr(state, k).copy() for k in ("pos", "vel", "quat", "omega", "rotor", "vel_int", "gust", "wind")}
    one = ph.step(state, np.ones_like(pos), np.random.default_rng(5))
    two = ph.step(state, np.ones_like(pos), np.random.default_rng(5))
    for k, v in before.items():
        np.testing.assert_array_equal(getattr(state, k), v)
    np.testing.assert_array_equal(one.pos, two.pos)


def test_batched_worlds_equal_worlds_flown_alone() -> None:
    ph = _physics()
    pos = _start(e=3)
    rng = np.random.default_rng(0)
    sp = rng.uniform(-2, 2, pos.shape)
    both, _ = _fly(ph, pos, sp, 0.5)
    for w in range(3):
        alone, _ = _fly(ph, pos[w:w + 1], sp[w:w + 1], 0.5)
        np.testing.assert_allclose(alone.pos[0], both.pos[w], rtol=0, atol=1e-9)


def test_reduced_physics_is_the_reduced_step() -> None:
    sim = SimConfig()
    params = make_params(sim, SwarmConfig(followers=3), 1.0)
    ph = ReducedPhysics(params)
    pos = _start()
    sp = np.ones_like(pos)
    a = ph.step(ph.hover(pos), sp, np.random.default_rng(0))
    b = step(params, hovering(pos, params), sp, np.random.default_rng(0))
    np.testing.assert_array_equal(a.pos, b.pos)
