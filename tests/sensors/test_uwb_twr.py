"""The range-only radio with messages (sensor=uwb_twr) and the 12-channel reading contract."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from i2sl.cli.main import app
from i2sl.config.compose import load_config
from i2sl.contracts.readings import (
    AZ,
    EL,
    MESSAGE,
    OWN,
    OWN_HEIGHT,
    RSS,
    VALID,
    channel_count,
    lose,
    lost_mask,
)
from i2sl.data.schema import channels_of, samples_batch
from i2sl.errors import UserError
from i2sl.workflow.build import world_from_config


def _world(*over: str):  # noqa: ANN202
    cfg = load_config(["platform=crazyflie", "sensor=uwb_twr", "sensor.relative_ekf=false", *over])[0]  # 12 channels
    return cfg, world_from_config(cfg)


def _steps(world, steps: int = 30, worlds: int = 3, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # noqa: ANN001
    rng = np.random.default_rng(seed)
    n = world.swarm.followers + 1
    pos = rng.uniform(-1.0, 1.0, (worlds, n, 3))
    pos[..., 2] += 1.5
    vel = rng.uniform(-0.3, 0.3, (worlds, n, 3))
    out, state = [], None
    for _ in range(steps):
        r, state = world.sense_step(pos, state, rng, vel)
        out.append(r)
    return np.stack(out), pos, vel


def test_the_profile_ranges_only_carries_messages_and_shares_one_channel() -> None:
    cfg, _ = _world()
    s = cfg.sensor
    assert (s.family, s.uwb.angles, s.messages, s.uwb.channel) == ("uwb", False, True, "tdma")
    assert s.uwb.range_sigma_m == pytest.approx(0.1573)  # the MILUV fit (conf/sensor/miluv.yaml), not the platform's


def test_readings_have_twelve_channels_no_angles_and_messages_ride_on_the_range() -> None:
    _, world = _world()
    r, pos, vel = _steps(world)
    assert r.shape[-1] == channel_count(True) == 12
    got = r[..., VALID] > 0.5
    assert got.mean() > 0.5  # TDMA at 11.9 Hz per pair on a 10 Hz loop: most steps carry a range
    assert not r[..., AZ].any() and not r[..., EL].any()
    assert not r[..., MESSAGE][~got].any()  # a lost exchange brings no message
    own = r[..., OWN]  # (T, E, F, N, 4): the same in every slot of a follower
    assert np.array_equal(own, np.broadcast_to(own[:, :, :, :1], own.shape))
    # what follower i sends is the estimate it holds of itself: j's message equals j's own state
    t, e, f, n, _ = r.shape
    for i in range(f):
        for j in range(1, n):
            if j == i + 1:
                continue
            m = got[:, :, i, j]
            assert np.array_equal(r[:, :, i, j, MESSAGE][m], r[:, :, j - 1, 0, OWN][m])
    assert np.allclose(r[..., OWN_HEIGHT].mean(), pos[..., 2].mean(), atol=0.05)


def test_without_messages_the_readings_and_their_draws_are_unchanged() -> None:
    _, w_twr = _world("sensor.messages=false")
    _, w_msg = _world()
    a, _, _ = _steps(w_twr, steps=5)
    b, _, _ = _steps(w_msg, steps=1)
    assert a.shape[-1] == 4
    assert np.array_equal(a[0], b[0, ..., :4])  # the radio's draws come first, the messages after


def test_a_lost_reading_keeps_the_own_state() -> None:
    r = np.arange(2 * 12, dtype=np.float32).reshape(2, 12)
    out = lose(r, np.array([True, False]), -105.0)
    assert out[0, RSS] == -105.0 and not out[0, 1:8].any()
    assert np.array_equal(out[0, OWN], r[0, OWN]) and np.array_equal(out[1], r[1])
    assert lost_mask(4).all() and not lost_mask(12)[8:].any()


def test_the_samples_table_widens_to_twelve_channels() -> None:
    rows, f = 6, 3
    b = samples_batch(f, iteration=1, episode=0, step=np.arange(rows), t=0.0, agent=1,
                      leader_obs=np.zeros((rows, 12), np.float32), neighbor_obs=np.zeros((rows, (f - 1) * 12), np.float32),
                      label_migration=np.zeros((rows, 3)), label_reynolds=np.zeros((rows, 3)),
                      label_reynolds_sum=np.zeros((rows, 3)), label_command=np.zeros((rows, 3)),
                      action=np.zeros((rows, 3)), executed_by="expert", beta=1.0)
    assert channels_of(b.schema) == 12


@pytest.mark.parametrize(("args", "text"), [
    (["sensor=realistic", "sensor.messages=true"], "sensor.messages=True: sensor.family=wifi has no ranging exchange"),
    (["platform=crazyflie", "sensor=uwb_twr", "swarm.followers=30"], "cannot serve 30 followers"),
    (["platform=crazyflie", "sensor=uwb_twr", "controller=inverted"], "controller=inverted turns angles"),
    (["platform=crazyflie", "sensor=uwb_cf", "controller=ekf"], "controller=ekf needs each neighbour's message"),
])
def test_bad_radio_settings_get_one_line_and_exit_2(tmp_path, args, text) -> None:
    res = CliRunner().invoke(app, ["zigzag", *args, f"out={tmp_path / 'z'}"])
    assert res.exit_code == 2, res.output
    assert text in res.output and len(res.output.strip().splitlines()) == 1
    assert not (tmp_path / "z").exists()


def test_the_profile_runs_the_gaussian_sum_by_default_and_turns_it_off_in_one_override() -> None:
    """sensor=uwb_twr: 15 channels, the relative filter's estimates from the Gaussian sum (issue 26's
    radio as a follower uses it); sensor.relative_ekf=false gives the 12 of the radio and the messages."""
    cfg = load_config(["platform=crazyflie", "sensor=uwb_twr"])[0]
    assert cfg.sensor.relative_ekf and cfg.sensor.relative_filter == "gsf"
    world = world_from_config(cfg)
    assert _steps(world, steps=2)[0].shape[-1] == 15
    _, plain = _world()
    assert _steps(plain, steps=2)[0].shape[-1] == 12
    with pytest.raises(UserError, match="or set sensor.relative_ekf=false"):
        load_config(["platform=crazyflie", "sensor=uwb_twr", "sensor.messages=false"])
