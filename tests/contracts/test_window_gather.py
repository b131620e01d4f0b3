"""ReadingWindow's agent-indexed neighbours equal a plain loop over followers (vectorised = loop)."""

from __future__ import annotations

import numpy as np
import pytest

from i2sl.contracts.readings import ReadingWindow


def _loop(readings: np.ndarray) -> np.ndarray:
    """(E, F, H, F-1, C): follower i's readings of agents 1..F except itself (agent i + 1), ascending."""
    e, f, h, n, c = readings.shape
    out = np.empty((e, f, h, f - 1, c), readings.dtype)
    for i in range(f):
        others = [j for j in range(1, f + 1) if j != i + 1]
        out[:, i] = readings[:, i][:, :, others, :]
    return out


@pytest.mark.parametrize(("f", "h", "c", "dtype"), [(2, 1, 4, np.float32), (6, 5, 4, np.float32),
                                                    (5, 3, 12, np.float64)])
def test_neighbours_and_rows_equal_the_loop(f: int, h: int, c: int, dtype: type) -> None:
    readings = np.random.default_rng(f).standard_normal((3, f, h, f + 1, c)).astype(dtype)
    readings[0, 0, 0, 2, 0] = np.nan
    w = ReadingWindow(readings)
    want = _loop(readings)
    np.testing.assert_array_equal(w.neighbours(), want)
    lead, nb = w.rows()
    assert nb.dtype == np.float32 and nb.flags.c_contiguous
    np.testing.assert_array_equal(nb, np.moveaxis(want, 2, 3).astype(np.float32).reshape(3 * f, f - 1, h, c))
    np.testing.assert_array_equal(lead, readings[:, :, :, 0, :].astype(np.float32).reshape(3 * f, h, c))


def test_a_strided_window_gathers_the_same() -> None:
    base = np.random.default_rng(0).standard_normal((2, 4, 6, 5, 4)).astype(np.float32)
    strided = base[:, :, 1:]  # (2, 4, 5, 5, 4), not contiguous
    np.testing.assert_array_equal(ReadingWindow(strided).neighbours(), _loop(strided))
