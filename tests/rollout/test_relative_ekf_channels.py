"""``sensor.relative_ekf``: every reading carries its follower's relative-EKF estimate of that agent
(channels 12..14, :mod:`i2sl.contracts.readings`), the filter of ``controller=ekf`` run on the
readings' own channels 0..11; a log of 12 channels gives the same 15 on replay."""

from __future__ import annotations

import numpy as np
import pytest

from i2sl.config.compose import load_config
from i2sl.contracts.readings import (
    EKF,
    EKF_SIGMA,
    EKF_X,
    EKF_Y,
    OWN,
    RSS,
    ReadingWindow,
    channel_count,
    lost_mask,
)
from i2sl.control.ekf import EkfController
from i2sl.errors import UserError
from i2sl.estimation.relative_ekf import init_state, inputs_from_readings, step
from i2sl.rollout.perception import ekf_channels_over
from i2sl.sensors.wireless import invert_range_m
from i2sl.workflow.build import world_from_config

E, F, T = 2, 4, 60  # worlds, followers, steps
TWR = ["platform=crazyflie", "sensor=uwb_twr", "sensor.relative_ekf=false", "sensor.relative_filter=ekf",
       f"swarm.followers={F}"]  # Li et al.'s filter when sensor.relative_ekf=true is added


def trajectory(dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(T, E, N, 3) positions and velocities: a line that drifts apart and turns (ranges change)."""
    rng = np.random.default_rng(5)
    n = F + 1
    start = np.zeros((E, n, 3))
    start[..., 0] = np.arange(n) * 0.4
    start[..., 2] = 1.0
    vel = rng.normal(0.0, 0.15, (E, n, 3))
    vel[..., 2] = 0.0
    pos, vels = [], []
    p = start.copy()
    for k in range(T):
        v = vel * (1.0 if k < T // 2 else -1.0)  # the relative motion reverses halfway
        pos.append(p.copy())
        vels.append(v)
        p = p + v * dt
    return np.array(pos), np.array(vels)


def sensed(overrides: list[str]) -> tuple[np.ndarray, object]:
    """(T, E, F, N, C) readings of the trajectory through World.sense_step, and the world."""
    cfg = load_config([*TWR, *overrides])[0]
    world = world_from_config(cfg)
    pos, vel = trajectory(cfg.sim.control_dt)
    rng = np.random.default_rng(1)
    state, out = None, []
    for k in range(T):
        r, state = world.sense_step(pos[k], state, rng, vel[k])
        out.append(r)
    return np.array(out), world


@pytest.fixture(scope="module")
def flown() -> tuple[np.ndarray, np.ndarray, object]:
    wide, world = sensed(["sensor.relative_ekf=true"])
    plain, _ = sensed([])
    return wide, plain, world


def test_the_contract_has_15_channels_and_a_lost_reading_keeps_the_estimate() -> None:
    assert channel_count(True, True) == 15
    mask = lost_mask(15)
    assert mask[:OWN.start].all() and not mask[OWN.start:].any()  # own state and the estimate survive a loss
    with pytest.raises(ValueError):
        channel_count(False, True)


def test_the_first_12_channels_are_those_of_sensor_messages_alone(flown) -> None:  # noqa: ANN001
    wide, plain, _ = flown
    assert wide.shape[-1] == 15 and plain.shape[-1] == 12
    np.testing.assert_array_equal(wide[..., :12], plain)  # the filter draws nothing


def test_the_channels_are_the_filter_stepped_on_the_readings_own_channels(flown) -> None:  # noqa: ANN001
    wide, _, world = flown
    state = init_state(world.ekf_params, E, F + 1)
    for k in range(T):
        r = wide[k]
        state = step(world.ekf_params, state, inputs_from_readings(r[..., :12], invert_range_m(world.radio, r[..., RSS])),
                     world.sim.control_dt)
        np.testing.assert_array_equal(r[..., EKF_X], state.mean[:, 1:, :, 0].astype(np.float32))
        np.testing.assert_array_equal(r[..., EKF_Y], state.mean[:, 1:, :, 1].astype(np.float32))


def test_the_estimates_are_those_of_controller_ekf_on_the_same_readings(flown) -> None:  # noqa: ANN001
    """The same filter as ``controller=ekf``: it inverts the RSS in float64, the readings' channels in
    float32, so the two agree to rounding (a few 1e-5 m here), not bit for bit."""
    wide, _, world = flown
    cfg = load_config([*TWR, "controller=ekf"])[0]
    from i2sl.workflow.build import make_controller

    ctrl = make_controller(cfg, world)
    assert isinstance(ctrl, EkfController)
    ctrl.reset(E)
    for k in range(T):
        ctrl.observe(ReadingWindow(wide[k][:, :, None]))  # it reads channels 0..11 of the 15
        st = ctrl.state
        np.testing.assert_allclose(wide[k][..., EKF_X], st.mean[:, 1:, :, 0], atol=1e-3)
        np.testing.assert_allclose(wide[k][..., EKF_Y], st.mean[:, 1:, :, 1], atol=1e-3)
        sigma = np.sqrt(st.cov[:, 1:, :, 0, 0] + st.cov[:, 1:, :, 1, 1])
        np.testing.assert_allclose(wide[k][..., EKF_SIGMA], sigma, rtol=1e-3)
    truth = trajectory(cfg.sim.control_dt)[0][-1]  # the filters did converge on something: error below the prior
    err = np.linalg.norm(wide[-1][..., EKF][..., :2] - (truth[:, None, :, :2] - truth[:, 1:, None, :2]), axis=-1)
    assert np.median(err) < 1.0 < np.sqrt(2 * 10.0)


def test_a_12_channel_log_replays_into_the_same_15(flown) -> None:  # noqa: ANN001
    wide, _, world = flown
    for e in range(E):
        again = ekf_channels_over(wide[:, e, :, :, :12], world.radio, world.ekf_params, world.sim.control_dt)
        np.testing.assert_array_equal(again, wide[:, e])


@pytest.mark.parametrize("overrides", [["sensor=realistic", "sensor.relative_ekf=true"],
                                       ["platform=crazyflie", "sensor=uwb_twr", "sensor.messages=false",
                                        "sensor.relative_ekf=true"]])
def test_the_filter_without_messages_is_refused_in_one_line(overrides: list[str]) -> None:
    with pytest.raises(UserError) as info:
        load_config(overrides)
    assert "sensor.relative_ekf" in str(info.value) and "\n" not in str(info.value)


def test_the_gaussian_sum_fills_the_same_channels_and_replays_into_them(flown) -> None:  # noqa: ANN001
    """``sensor.relative_filter=gsf``: the same 12 channels, its own estimates in 12..14 (its convergence
    is tests/estimation/test_range_gsf.py's), and a 12-channel log replays into exactly them."""
    ekf, _, _ = flown
    gsf, world = sensed(["sensor.relative_ekf=true", "sensor.relative_filter=gsf"])
    np.testing.assert_array_equal(gsf[..., :12], ekf[..., :12])
    assert not np.array_equal(gsf[..., EKF], ekf[..., EKF])
    for e in range(E):
        again = ekf_channels_over(gsf[:, e, :, :, :12], world.radio, world.ekf_params, world.sim.control_dt, "gsf")
        np.testing.assert_array_equal(again, gsf[:, e])


def test_controller_gsf_is_the_expert_on_the_gaussian_sum_of_the_channels(flown) -> None:  # noqa: ANN001
    """``controller=gsf`` runs the filter ``sensor.relative_filter=gsf`` writes into channels 12..14."""
    gsf, world = sensed(["sensor.relative_ekf=true", "sensor.relative_filter=gsf"])
    cfg = load_config([*TWR, "controller=gsf"])[0]
    from i2sl.workflow.build import make_controller

    ctrl = make_controller(cfg, world)
    assert isinstance(ctrl, EkfController) and ctrl.name == "gsf"
    ctrl.reset(E)
    for k in range(T):
        ctrl.observe(ReadingWindow(gsf[k][:, :, None]))
        rel, _, _ = ctrl.estimates()
        np.testing.assert_allclose(gsf[k][..., EKF_X], rel[..., 0], atol=1e-3)
        np.testing.assert_allclose(gsf[k][..., EKF_Y], rel[..., 1], atol=1e-3)
