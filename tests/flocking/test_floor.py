"""The floor term (flocking.floor_m): a follower low over the floor is pushed up, nowhere else."""
import numpy as np
import pytest

from i2sl.errors import UserError
from i2sl.flocking.config import FlockingConfig
from i2sl.flocking.experts import expert_command
from i2sl.flocking.relative import floor_term


def _pos(heights: list[float]) -> np.ndarray:
    """One world: the leader at (0, 0, 1), followers 1 m apart on x at the given heights."""
    pos = np.zeros((1, len(heights) + 1, 3))
    pos[0, 0] = (0.0, 0.0, 1.0)
    for i, h in enumerate(heights, start=1):
        pos[0, i] = (float(i), 0.0, h)
    return pos


def test_floor_term_pushes_up_below_floor_m_only() -> None:
    cfg = FlockingConfig(floor_m=0.5, k_floor=0.45, vmax_ms=0.6)
    v = floor_term(cfg, np.array([[0.3, 0.5, 0.8, 0.0]]))
    assert v[0, 0] == pytest.approx([0.0, 0.0, 0.45 * (1 / 0.3 - 1 / 0.5)])
    assert v[0, 1:3].tolist() == [[0.0, 0.0, 0.0]] * 2  # at and above floor_m: nothing
    assert v[0, 3, 2] == pytest.approx(0.6)  # on the floor: the bound


def test_expert_adds_it_to_the_reynolds_label_and_the_command() -> None:
    base = FlockingConfig(expert="reynolds_safe", vmax_ms=0.6)
    floor = FlockingConfig(expert="reynolds_safe", vmax_ms=0.6, floor_m=0.5, k_floor=0.45)
    pos = _pos([0.2, 1.0])
    a, b = expert_command(base, pos), expert_command(floor, pos)
    np.testing.assert_array_equal(a.migration, b.migration)
    up = b.reynolds - a.reynolds
    assert up[0, 0, 2] > 0 and np.allclose(up[0, 0, :2], 0) and np.allclose(up[0, 1], 0)
    assert b.command[0, 0, 2] > a.command[0, 0, 2]


def test_off_by_default_and_refused_negative() -> None:
    pos = _pos([0.05, 0.1])
    cfg = FlockingConfig(expert="reynolds_safe")
    np.testing.assert_array_equal(expert_command(cfg, pos).command,
                                  expert_command(FlockingConfig(expert="reynolds_safe", k_floor=1.0), pos).command)
    with pytest.raises(UserError, match="flocking.floor_m"):
        FlockingConfig(floor_m=-0.1)
