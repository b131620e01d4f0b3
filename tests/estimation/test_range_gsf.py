"""The Gaussian-sum range-only filter (sensor.relative_filter=gsf) against Li et al.'s EKF."""

from __future__ import annotations

import numpy as np
import pytest

from i2sl.config.compose import load_config
from i2sl.errors import UserError
from i2sl.estimation import range_gsf, relative_ekf, synthetic
from i2sl.estimation.filters import RELATIVE_FILTERS

PARAMS = relative_ekf.fixed_yaw_params(range_sigma_m=0.157)


def _slow_run() -> synthetic.SyntheticRun:
    """Three drones 2.5 m apart jostling at <= 0.15 m/s per axis, ranged every step for 20 s."""
    sc = synthetic.SyntheticScenario(worlds=32, agents=3, duration_s=20.0, dt_s=0.1, vmax_mps=0.15, hold_s=2.0,
                                     spacing_m=2.5, range_sigma_m=0.157)
    return synthetic.simulate(PARAMS, sc, np.random.default_rng(0))


def _gsf_estimates(run: synthetic.SyntheticRun) -> tuple[np.ndarray, np.ndarray]:
    state = range_gsf.init_state(PARAMS, *run.truth_rel_m.shape[1:3])
    xy, sig = [], []
    for inputs in run.inputs:
        state = range_gsf.step(PARAMS, state, inputs, 0.1)
        a, b = range_gsf.estimate(state)
        xy.append(a)
        sig.append(b)
    return np.stack(xy), np.stack(sig)


def test_it_finds_the_bearing_where_one_ekf_from_the_origin_does_not() -> None:
    run = _slow_run()
    xy, _ = _gsf_estimates(run)
    off = ~np.eye(3, dtype=bool)
    err_ekf = np.linalg.norm(run.est_rel_m[-1] - run.truth_rel_m[-1], axis=-1)[:, off]
    err_gsf = np.linalg.norm(xy[-1] - run.truth_rel_m[-1], axis=-1)[:, off]
    assert np.median(err_gsf) < 1.0
    assert np.median(err_gsf) < 0.5 * np.median(err_ekf)


def test_its_sigma_is_large_while_ambiguous_and_shrinks_with_the_error() -> None:
    run = _slow_run()
    xy, sig = _gsf_estimates(run)
    off = ~np.eye(3, dtype=bool)
    err = np.linalg.norm(xy - run.truth_rel_m, axis=-1)[:, :, off]  # (T, E, pairs)
    s = sig[:, :, off]
    assert np.median(s[1]) > 2.0  # just placed on the circle: the bearing unknown
    assert np.median(s[-1]) < 0.5 * np.median(s[1])
    assert np.corrcoef(s[-1].ravel(), err[-1].ravel())[0, 1] > 0.3  # it knows when it is wrong


def test_a_pair_never_heard_reports_the_prior_and_a_first_range_places_it_on_the_circle() -> None:
    state = range_gsf.init_state(PARAMS, 1, 2)
    xy, sig = range_gsf.estimate(state)
    assert np.all(xy == 0) and np.allclose(sig, np.sqrt(2 * PARAMS.init_pos_var_m2))
    rec = np.array([[[False, True], [False, False]]])
    inputs = relative_ekf.EkfInputs(own_vel_mps=np.zeros((1, 2, 2)), own_yaw_rate_radps=np.zeros((1, 2)),
                                    own_height_m=np.ones((1, 2)), received=rec, range_m=np.full((1, 2, 2), 2.0),
                                    msg_vel_mps=np.zeros((1, 2, 2, 2)), msg_yaw_rate_radps=np.zeros((1, 2, 2)),
                                    msg_height_m=np.ones((1, 2, 2)))
    state = range_gsf.step(PARAMS, state, inputs, 0.1)
    radii = np.linalg.norm(state.mean[0, 0, 1], axis=-1)
    assert np.allclose(radii, 2.0)
    xy, sig = range_gsf.estimate(state)
    assert np.linalg.norm(xy[0, 0, 1]) < 1e-9  # the components are symmetric: the mean is the centre
    assert 1.9 < sig[0, 0, 1] < 2.5  # and σ is the circle's radius (plus its width)
    assert not state.started[0, 1, 0]  # the other direction was not received


def test_the_registry_holds_both_filters_and_the_config_refuses_another(tmp_path) -> None:  # noqa: ANN001
    assert RELATIVE_FILTERS.names() == ("ekf", "gsf")
    cfg, _ = load_config(["sensor=uwb_twr", "sensor.relative_ekf=true", "sensor.relative_filter=gsf"])
    assert cfg.sensor.relative_filter == "gsf"
    with pytest.raises(UserError, match="sensor.relative_filter.*must be one of"):
        load_config(["sensor=uwb_twr", "sensor.relative_ekf=true", "sensor.relative_filter=particles"])
