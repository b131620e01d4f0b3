"""``make mcu``'s EKF row: Li et al.'s relative EKF (its C port) on the STM32F405 under QEMU, 6 pairs.

The network rows run recorded follower windows; the filter keeps a state from step to step, so
its row runs recorded input SEQUENCES: ``controller=ekf`` flies two 25 s zigzags under
``platform=crazyflie sensor=uwb_twr`` with 6 followers (so each follower tracks 6 pairs: the
leader and 5 followers), every control step is recorded (the leader's head start included, where
the filters run too), and each follower's newest readings become its filter's inputs as
:class:`i2sl.control.ekf.EkfController` makes them: the range decoded from the RSS channel, the
message and own-state channels as they are. Each of the 12 followers' sequences runs from the
prior on the MCU (:mod:`i2sl.artefacts.mcu_ekf`) with the filter parameters ``controller=ekf``
flies (``fixed_yaw_params`` with the profile's range σ and bias). Only the estimator is measured:
the expert on its estimates is not in the image.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from i2sl.artefacts import mcu_ekf
from i2sl.contracts.controllers import ReadingsController
from i2sl.contracts.readings import (
    MSG_HEIGHT,
    MSG_VX,
    MSG_VY,
    MSG_YAW_RATE,
    OWN_HEIGHT,
    OWN_VX,
    OWN_VY,
    OWN_YAW_RATE,
    RSS,
    VALID,
    ReadingWindow,
)
from i2sl.estimation.relative_ekf import RelativeEkfParams

RADIO = ("platform=crazyflie", "sensor=uwb_twr")
FOLLOWERS = 6  # 6 pairs per follower: the leader and 5 followers


class _Steps(ReadingsController):
    """Flies ``inner`` and keeps every window it was handed, decided on or only observed, in slot layout."""

    def __init__(self, inner: ReadingsController) -> None:
        self.inner, self.history, self.kept = inner, inner.history, []

    def reset(self, worlds: int) -> None:
        self.inner.reset(worlds)

    def observe(self, window: ReadingWindow) -> None:
        self.kept.append(window.slots())  # (E F, 1 + K, H, C)
        self.inner.observe(window)

    def command(self, window: ReadingWindow) -> np.ndarray:
        self.kept.append(window.slots())
        return self.inner.command(window)


def record_sequences(*, followers: int = FOLLOWERS, seed: int = 0,
                     duration_s: float = 25.0) -> tuple[np.ndarray, np.ndarray, RelativeEkfParams, float]:
    """Every follower's EKF inputs over two ``controller=ekf`` zigzags (collisions do not stop them).

    Returns:
        own (T, B, 4) and links (T, B, P, 6) float32 in :mod:`i2sl.estimation.relative_ekf_c`'s layout
        (B = 2 x followers sequences, P = followers pairs), the filter's params and its step [s].
    """
    from i2sl.config.compose import load_config
    from i2sl.rollout.experiment import fly_experiment
    from i2sl.sensors.wireless import invert_range_m
    from i2sl.workflow.build import make_controller, world_from_config
    from i2sl.workflow.seeding import derive_rng

    cfg = load_config(["experiment.flights=2", f"experiment.max_duration_s={duration_s:g}", *RADIO, "controller=ekf",
                       f"swarm.followers={followers}", "experiment.record=false", "experiment.figures=false",
                       "experiment.stop_on_collision=false", "experiment.stop_on_separation=false"])[0]
    world = world_from_config(cfg)
    ekf = make_controller(cfg, world)
    rec = _Steps(ekf)
    fly_experiment(world, rec, cfg.experiment, derive_rng(seed, "mcu-ekf-sequences"), 0)
    slots = np.stack(rec.kept)[:, :, :, -1]  # (T, B, S, C) the newest reading of each slot, S = 1 + K pairs
    own = slots[:, :, 0, [OWN_VX, OWN_VY, OWN_YAW_RATE, OWN_HEIGHT]]  # the same in every slot
    rng_m = invert_range_m(world.radio, slots[..., RSS].astype(np.float64))  # as EkfController decodes it
    links = np.stack([slots[..., VALID] > 0.5, rng_m, *(slots[..., c] for c in (MSG_VX, MSG_VY, MSG_YAW_RATE,
                                                                                 MSG_HEIGHT))], -1)
    return own.astype(np.float32), links.astype(np.float32), ekf.params, float(ekf.dt_s)


def ekf_row(work_dir: str | Path, *, timeout_s: float = 600.0) -> dict:
    """The EKF's MCU row (:func:`i2sl.artefacts.mcu_ekf.measure` on :func:`record_sequences`)."""
    own, links, params, dt = record_sequences()
    row = mcu_ekf.measure(params, own, links, dt, work_dir, timeout_s=timeout_s)
    row["radio"] = " ".join(RADIO)
    row["weights"] = (f"controller=ekf's filter: fixed yaw, range σ {params.range_sigma_m:.3g} m, "
                      f"bias {params.range_bias_offset_m:.3g} + {params.range_bias_slope:.3g} d m")
    return row
