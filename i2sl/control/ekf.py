"""Li et al. 2020's method as a baseline: range-based relative localisation, then the same expert.

Each follower runs one EKF per other agent (:mod:`i2sl.estimation.relative_ekf`: Li et al.'s
filter, as their simulation and firmware implement it) on its readings alone: the range of each
exchange, its own velocity, yaw rate and height, and the neighbour's sent velocity, yaw rate and
height (the 12-channel readings of ``sensor.messages``, :mod:`i2sl.contracts.readings`). The
estimated relative positions, with the relative velocities from the messages, feed
``flocking.expert``, exactly as the inverted baseline feeds it inverted readings.

Choices (each named in ``docs/platform.md``):
- the filters run at every control step, the leader's head start included (:meth:`observe`): a
  drone's estimator never stops;
- yaw is fixed in i2sl, so the filters pin the relative yaw at 0 (:func:`fixed_yaw_params`);
- the range noise and bias are the profile's (the filter knows its radio, as the inverted
  baseline does); the velocity and yaw-rate input noise are Li et al.'s simulation values;
- a neighbour joins the expert once its estimate is fresh (an exchange within ``stale_after_s``)
  and its horizontal position σ is below ``converged_sigma_m``: before that its estimate sits at
  the prior (every pair starts at 0, where a range carries no bearing). A leader estimate that is
  not usable keeps the last migration term (as the inverted baseline does for a lost leader).
"""

from __future__ import annotations

import numpy as np

from i2sl.contracts.controllers import ReadingsController
from i2sl.contracts.readings import (
    OWN_VX,
    OWN_VY,
    RSS,
    ReadingWindow,
    channel_count,
    neighbour_index,
    refuse_channels,
)
from i2sl.errors import UserError
from i2sl.estimation.filters import RELATIVE_FILTERS
from i2sl.estimation.relative_ekf import RelativeEkfParams, inputs_from_readings
from i2sl.flocking.config import FlockingConfig
from i2sl.flocking.experts import expert_of_surroundings
from i2sl.flocking.relative import Surroundings
from i2sl.geometry import clamp_norm
from i2sl.sensors.wireless import RadioModel, invert_range_m


class EkfController(ReadingsController):
    """Per follower and agent, Li et al.'s relative EKF (or another registered relative filter,
    ``controller=gsf``: the Gaussian sum); the estimates feed the configured expert."""

    name = "ekf"
    messages = True  # reads the 12-channel readings (i2sl.workflow.deployment.replay.reads_messages)

    def __init__(self, cfg: FlockingConfig, radio: RadioModel, params: RelativeEkfParams, history: int = 5,
                 dt_s: float = 0.1, converged_sigma_m: float = 0.5, relative_filter: str = "ekf") -> None:
        """Args: cfg: the expert; radio: the known radio model (its range encoding); params: the filters;
        history: H of the window it is handed; dt_s: control period [s]; converged_sigma_m: the largest
        horizontal position σ [m] at which a pair's estimate is used; relative_filter: the filter's name
        in :data:`i2sl.estimation.filters.RELATIVE_FILTERS`."""
        self.filter = RELATIVE_FILTERS.lookup(relative_filter)
        self.name = relative_filter
        self.cfg = cfg
        self.radio = radio
        self.params = params
        self.history = history
        self.dt_s = dt_s
        self.converged_sigma_m = converged_sigma_m
        self.state: object | None = None
        self._age_s = np.zeros((0, 0, 0))  # (E, F, N) time since each pair's last exchange [s] (inf: never)
        self._last_mig: np.ndarray | None = None
        self._seen = 0  # control steps fed to the filters
        self._own_vel = np.zeros((0, 0, 2))  # each follower's own velocity of the last step [m/s]

    def reset(self, worlds: int) -> None:
        self.state = None
        self._last_mig = None
        self._seen = 0

    def observe(self, window: ReadingWindow) -> None:
        """Feed the newest reading of ``window`` to the filters (called every step, head start included)."""
        r = window.readings
        if r.shape[-1] < channel_count(True):
            raise UserError(refuse_channels(f"controller={self.name}", True))
        if window.ids is not None:
            raise UserError(f"controller={self.name} keeps one filter per agent: fly it with sensor.k_strongest=0")
        newest = np.asarray(r[:, :, -1, :, :channel_count(True)], dtype=np.float64)  # (E, F, N, 12)
        if self.state is None:
            self.state = self.filter.init(self.params, newest.shape[0], newest.shape[2])
            self._age_s = np.full(newest.shape[:3], np.inf)
        self._own_vel = newest[:, :, 0, [OWN_VX, OWN_VY]]  # (E, F, 2) [m/s]: the same in every slot
        inputs = inputs_from_readings(newest, invert_range_m(self.radio, newest[..., RSS]))  # lost ones: ignored
        self.state = self.filter.step(self.params, self.state, inputs, self.dt_s)
        got = inputs.received[:, 1:] & ~np.eye(*self._age_s.shape[1:], 1, dtype=bool)  # never a follower's own slot
        self._age_s = np.where(got, 0.0, self._age_s + self.dt_s)  # the filter's age_s
        self._seen += 1

    def command(self, window: ReadingWindow) -> np.ndarray:
        """(E, F, 3) bounded command [m/s] from each follower's own filters."""
        mig, rey = self.heads(window)
        return clamp_norm(mig + rey, self.cfg.vmax_ms)

    def estimates(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(E, F, N, 3) estimated p_j - p_i [m], (E, F, N, 3) v_j - v_i [m/s] from the messages, (E, F, N) usable."""
        st = self.state
        assert st is not None
        xy, sigma = self.filter.estimate(st)  # (E, N, N, 2), (E, N, N)
        rel = np.concatenate([xy, st.height_diff_m[..., None]], -1)[:, 1:]  # (E, F, N, 3) [x, y, h_j - h_i]
        ok = (self._age_s <= self.params.stale_after_s) & (sigma[:, 1:] <= self.converged_sigma_m)  # fresh, converged
        vel = np.zeros_like(rel)
        vel[..., :2] = st.msg_vel_mps[:, 1:] - self._own_vel[:, :, None, :]
        return rel, vel, ok

    def heads(self, window: ReadingWindow) -> tuple[np.ndarray, np.ndarray]:
        """The expert's migration (F1) and Reynolds (F2) terms (E, F, 3) each [m/s] on the filters' estimates."""
        self.observe(window)
        rel, vel, ok = self.estimates()
        f = rel.shape[1]
        idx = neighbour_index(f)  # (F, F-1) agent ids of the other followers
        take = np.arange(f)[:, None]
        out = expert_of_surroundings(self.cfg, Surroundings(rel=rel[:, take, idx], mask=ok[:, take, idx],
                                                            rel_vel=vel[:, take, idx], to_leader=rel[:, :, 0],
                                                            leader_vel=vel[:, :, 0]))
        held = self._last_mig if self._last_mig is not None else 0.0  # no usable leader yet: no migration
        mig = self._last_mig = np.where(ok[:, :, 0, None], out.migration, held)
        return mig, out.reynolds

