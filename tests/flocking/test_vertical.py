"""The experts and the follower speed limit act in 3-D: a leader above pulls its followers up."""

from __future__ import annotations

import numpy as np
import pytest

from i2sl.config.compose import load_config
from i2sl.flocking.config import EXPERTS, FlockingConfig
from i2sl.flocking.experts import expert_command
from i2sl.sim.dynamics import sanitize_setpoint
from i2sl.sim.state import make_params


@pytest.mark.parametrize("expert", EXPERTS)
def test_a_leader_above_pulls_the_followers_up(expert: str) -> None:
    pos = np.array([[[0.0, 0.0, 60.0], [0.0, 0.0, 45.0], [2.0, 0.0, 45.0]]])  # leader 15 m above
    out = expert_command(FlockingConfig(expert=expert), pos, np.zeros_like(pos))
    assert (out.command[0, :, 2] > 0.5 * np.abs(out.command[0, :, :2]).max(axis=-1)).all()
    assert (out.migration[0, :, 2] > 0).all()  # the leader's term carries z
    below = pos.copy()
    below[0, 0, 2] = 30.0
    assert (expert_command(FlockingConfig(expert=expert), below, np.zeros_like(pos)).command[0, :, 2] < 0).all()


def test_follower_speed_limit_is_a_3d_norm() -> None:
    cfg, _ = load_config([])
    params = make_params(cfg.sim, cfg.swarm, leader_speed_ms=5.0)
    sp = np.zeros((1, cfg.swarm.agents, 3))
    sp[0, 1:] = [1.0, 0.0, 1.0]  # a climbing follower asking for 1.41 m/s
    out, _ = sanitize_setpoint(sp, params)
    np.testing.assert_allclose(np.linalg.norm(out[0, 1:], axis=-1), cfg.swarm.follower_max_speed_ms)
    np.testing.assert_allclose(out[0, 1:, 0], out[0, 1:, 2])  # direction kept
