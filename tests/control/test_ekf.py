"""controller=ekf: Li et al.'s relative EKF on the 12-channel readings, feeding the expert."""

from __future__ import annotations

import numpy as np
import pytest

from i2sl.config.compose import load_config
from i2sl.contracts.readings import ReadingWindow
from i2sl.errors import UserError
from i2sl.rollout.flight import controller_policy, run_flights
from i2sl.sim.spawn import spawn
from i2sl.workflow.build import make_controller, world_from_config


def _setup(worlds: int, seed: int, *over: str):  # noqa: ANN202
    """(cfg, world, controller=ekf, rng, spawn positions) of a uwb_twr Crazyflie run."""
    cfg = load_config(["platform=crazyflie", "sensor=uwb_twr", "controller=ekf", *over])[0]
    world = world_from_config(cfg)
    rng = np.random.default_rng(seed)
    return cfg, world, make_controller(cfg, world), rng, spawn(worlds, cfg.swarm, cfg.sim.takeoff_altitude_m, rng)[0]


def test_the_filters_follow_the_truth_in_a_flight_and_run_through_the_head_start() -> None:
    cfg, world, ctrl, rng, start = _setup(2, 5, "swarm.followers=3", "swarm.spawn=random")
    errs, seen_at_release = [], []
    release = int(round(cfg.leader.scaled().head_start_s / cfg.sim.control_dt))

    def on_step(rec) -> None:  # noqa: ANN001
        if rec.k == release:
            seen_at_release.append(ctrl._seen)
        if ctrl.state is not None and rec.k > release + 100:
            rel, _, _ = ctrl.estimates()
            true = rec.pos[:, None, :, :] - rec.pos[:, 1:, None, :]
            errs.append(np.linalg.norm(rel[:, :, 0, :2] - true[:, :, 0, :2], axis=-1))  # the leader's estimate

    ctrl.reset(2)
    run_flights(world, controller_policy(ctrl), start, rng, history=5, max_duration_s=20.0, tail_s=2.0,
                stop_on_collision=False, stop_on_separation=False, on_step=on_step)
    assert seen_at_release == [release + 1]  # every step of the head start, then the first flown one
    assert errs and np.isfinite(np.stack(errs)).all()


def test_a_circling_leader_is_located_from_ranges_and_messages_alone() -> None:
    """Readings written by hand: the leader circles two hovering followers (every bearing seen),
    noise-free ranges in the uwb encoding, its velocity in its message: the filters find it."""
    cfg = load_config(["platform=crazyflie", "sensor=uwb_twr", "controller=ekf", "swarm.followers=2"])[0]
    world = world_from_config(cfg)
    ctrl = make_controller(cfg, world)
    radio, dt = world.radio, cfg.sim.control_dt
    fol = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 1.0]])
    ctrl.reset(1)
    for k in range(300):
        a = 0.3 * k * dt  # 0.3 rad/s around the first follower, radius 1.5 m
        lead = np.array([1.5 * np.cos(a), 1.5 * np.sin(a), 1.2])
        lead_v = 0.45 * np.array([-np.sin(a), np.cos(a)])
        r = np.zeros((1, 2, 1, 3, 12), np.float32)
        pos = np.vstack([lead, fol])
        for i in range(2):
            r[0, i, 0, :, 8:12] = [0.0, 0.0, 0.0, fol[i, 2]]  # own state: hovering
            for j in range(3):
                if j == i + 1:
                    continue
                d = np.linalg.norm(pos[j] - fol[i])
                r[0, i, 0, j, 0] = radio.p0_dbm - 10 * radio.n_los * np.log10(d)
                r[0, i, 0, j, 3] = 1.0
                r[0, i, 0, j, 4:8] = [*(lead_v if j == 0 else (0.0, 0.0)), 0.0, pos[j, 2]]
        ctrl.observe(ReadingWindow(readings=np.repeat(r, 5, axis=2)))
    rel, _, ok = ctrl.estimates()
    true = lead - fol  # (2, 3)
    assert ok[0, :, 0].all()
    assert np.abs(rel[0, :, 0, :2] - true[:, :2]).max() < 0.1
    assert np.allclose(rel[0, :, 0, 2], true[:, 2], atol=1e-5)  # height from the message minus its own


def test_readings_without_messages_are_refused() -> None:
    cfg = load_config(["platform=crazyflie", "sensor=uwb_twr", "controller=ekf", "swarm.followers=2"])[0]
    ctrl = make_controller(cfg, world_from_config(cfg))
    with pytest.raises(UserError, match="sensor.messages=true"):
        ctrl.command(ReadingWindow(readings=np.zeros((1, 2, 5, 3, 4), np.float32)))


def test_the_warm_up_flies_each_velocity_then_its_reverse_and_the_filters_see_it() -> None:
    from i2sl.rollout.flight import warmup_velocity

    rng = np.random.default_rng(0)
    v, seq = None, []
    for k in range(40):
        v = warmup_velocity(v, k, 1.0, 0.1, 0.1, 2, 3, rng)
        seq.append(v)
    seq = np.stack(seq)  # (K, E, N, 3)
    assert np.array_equal(seq[10], -seq[0]) and np.array_equal(seq[9], seq[0]) and not np.array_equal(seq[20], -seq[10])
    assert np.abs(seq.sum(axis=0)).max() < 1e-12  # each velocity, then its reverse: the warm-up returns home
    assert (np.linalg.norm(seq, axis=-1) <= 0.1 + 1e-12).all() and not seq[..., 2].any()

    cfg, world, ctrl, rng, start = _setup(1, 1, "swarm.followers=2", "leader.warmup_s=3")
    seen = []
    ctrl.reset(1)
    run_flights(world, controller_policy(ctrl), start, rng, history=5, max_duration_s=6.0, tail_s=1.0,
                stop_on_collision=False, stop_on_separation=False, on_step=lambda rec: seen.append(ctrl._seen))
    release = int(round((3.0 + cfg.leader.scaled().head_start_s) / cfg.sim.control_dt))
    assert seen[release - 1] == release  # warm-up and head start observed, no command asked yet
    assert len(seen) == int(round((6.0 + 3.0) / cfg.sim.control_dt))  # the warm-up adds to the flight's time


@pytest.mark.parametrize(("over", "flown"), [
    ([], ["learned", "oracle", "inverted", "il4mrc"]),  # the paper radio: as asked
    (["platform=crazyflie"], ["learned", "oracle", "inverted", "il4mrc"]),  # PDoA angles, no messages
    (["platform=crazyflie", "sensor=uwb_twr"], ["learned", "oracle", "ekf", "il4mrc"]),  # range only, messages
    (["platform=crazyflie", "sensor=uwb_twr", "sensor.messages=false", "sensor.relative_ekf=false"],
     ["learned", "oracle", "il4mrc"]),
])
def test_a_comparison_flies_the_baselines_its_radio_allows(over, flown) -> None:
    from i2sl.config.controllers import for_radio

    cfg = load_config(over)[0]
    assert for_radio(["learned", "oracle", "inverted", "il4mrc"], cfg.sensor) == flown
