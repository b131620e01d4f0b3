"""The relative filters a follower may run on its readings (``sensor.relative_filter``), by name.

Each fills the relative-filter channels 12..14 of a reading (``sensor.relative_ekf``,
:mod:`i2sl.contracts.readings`) from the same inputs (:class:`~i2sl.estimation.relative_ekf.EkfInputs`)
and the same noise model (:class:`~i2sl.estimation.relative_ekf.RelativeEkfParams`):

- ``ekf``: Li et al. 2020's EKF (:mod:`i2sl.estimation.relative_ekf`), one linearised filter per
  pair from the origin; the default, and the filter of ``controller=ekf``;
- ``gsf``: a Gaussian sum of :data:`~i2sl.estimation.range_gsf.COMPONENTS` of those EKFs on the
  first range circle (:mod:`i2sl.estimation.range_gsf`), which finds the bearing far sooner.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from i2sl.estimation import range_gsf, relative_ekf
from i2sl.registry import Registry


@dataclass(frozen=True, slots=True)
class RelativeFilter:
    """One filter: its state at a flight's start, one step, and its (x, y, σ) of every pair."""

    init: Callable[[relative_ekf.RelativeEkfParams, int, int], object]  # (params, worlds E, agents N) -> state
    step: Callable[[relative_ekf.RelativeEkfParams, object, relative_ekf.EkfInputs, float], object]
    estimate: Callable[[object], tuple[np.ndarray, np.ndarray]]  # state -> (xy (E, N, N, 2) [m], σ (E, N, N) [m])


def _ekf_estimate(state: relative_ekf.RelativeEkfState) -> tuple[np.ndarray, np.ndarray]:
    """Li et al.'s mean (x, y) and sqrt(P_xx + P_yy)."""
    return state.mean[..., :2], np.sqrt(np.maximum(state.cov[..., 0, 0] + state.cov[..., 1, 1], 0.0))


RELATIVE_FILTERS: Registry[RelativeFilter] = Registry(
    "sensor.relative_filter", "a relative filter", lambda f: isinstance(f, RelativeFilter), {
        "ekf": RelativeFilter(init=relative_ekf.init_state, step=relative_ekf.step, estimate=_ekf_estimate),
        "gsf": RelativeFilter(init=range_gsf.init_state, step=range_gsf.step, estimate=range_gsf.estimate),
    })
