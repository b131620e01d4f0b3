"""The relative EKF's C99 port (i2sl/estimation/c_src) against the numpy filter it ports.

Float32 tolerances, each against the float64 numpy filter:

- ONE step from the numpy state (cast to float32): a step is a few hundred float32 operations
  (unit roundoff 6e-8) whose worst conditioning is the first updates near the origin, where the
  gain P H^T / S multiplies the rounding of a nearly-zero H (measured there: 1.7e-5 m on means of
  6 m, 3e-5 relative on the covariance). ``STEP_RTOL = STEP_ATOL = 1e-4`` (a few times that) is
  still 1,800 times below the range σ (0.18 m): a missing term (K R K^T is R K^2 ≈ 0.03 K^2 m^2),
  a wrong branch of the median filter or a stale flag shows at the σ scale, far above it.
- A free run of 40 s (800 steps) from a converged state: rounding accumulates along the bearing,
  which the ranges correct only slowly (measured: 1.3e-4 m fixed yaw, 8e-4 m with the yaw state).
  ``RUN_ATOL`` is 1 % of the range σ, 1.8e-3 m.
- A free run from the PRIOR is not compared value by value: at the origin a range carries no
  bearing, and the side of the range circle the estimate leaves on is decided by the first steps'
  rounding (float32 and float64 differ there by up to metres; docs/ekf.md), as any two
  implementations' would be.
"""

from __future__ import annotations

import shutil
import subprocess
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from i2sl.errors import UserError
from i2sl.estimation import relative_ekf, relative_ekf_c, synthetic
from i2sl.estimation.relative_ekf import RelativeEkfParams, fixed_yaw_params

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs the system gcc to build the C port")

STEP_RTOL = STEP_ATOL = 1e-4  # [-], [m] and [m^2]: one step from the same state (module docstring)
RUN_ATOL = 0.01 * 0.18  # [m]: 40 s free run from a converged state, 1 % of the range σ
PARAMS = {"fixed_yaw": fixed_yaw_params(), "yaw": RelativeEkfParams(),
          "gate_bias": fixed_yaw_params(gate_nis=4.0, range_bias_slope=0.048, range_bias_offset_m=0.65)}
LOSSY = synthetic.SyntheticScenario(worlds=2, agents=4, duration_s=8.0, receive_prob=0.7, outlier_rate=0.05)


@pytest.fixture(scope="module")
def lib(tmp_path_factory) -> Path:
    return relative_ekf_c.build_host(tmp_path_factory.mktemp("ekf_c") / "librelative_ekf.so")


def test_compiles_strict_and_needs_only_sqrtf_cosf_sinf(tmp_path) -> None:
    obj = tmp_path / "relative_ekf.o"
    res = subprocess.run(["gcc", *relative_ekf_c.STRICT, "-c", str(relative_ekf_c.source_dir() / "relative_ekf.c"),
                          "-o", str(obj)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert {"-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror"} <= set(relative_ekf_c.STRICT)
    undefined = subprocess.run(["nm", "-u", str(obj)], capture_output=True, text=True, check=True).stdout.split()
    # no malloc, no other libm, no stdio; gcc may merge cosf and sinf of one angle into glibc's sincosf
    assert "sqrtf" in undefined and set(undefined[1::2]) <= {"cosf", "sinf", "sincosf", "sqrtf"}
    text = (relative_ekf_c.source_dir() / "relative_ekf.c").read_text()
    assert "malloc" not in text and "double" not in text


def _check_step(ekf: relative_ekf_c.CRelativeEkf, new: relative_ekf.RelativeEkfState, e: int, i: int) -> None:
    n = new.mean.shape[1]
    js = [j for j in range(n) if j != i]
    ps = ekf.pair_state
    for name in ("mean", "cov", "height_diff_m", "msg_vel_mps", "msg_height_m", "range_hist_m"):
        np.testing.assert_allclose(ps[name], getattr(new, name)[e, i, js], rtol=STEP_RTOL, atol=STEP_ATOL, err_msg=name)
    np.testing.assert_array_equal(ps["updated"] == 1, new.updated[e, i, js])  # the same updates, gates and skips
    np.testing.assert_array_equal(ps["heard"] == 1, new.heard[e, i, js])
    np.testing.assert_array_equal(np.isnan(ps["nis"]), np.isnan(new.nis[e, i, js]))
    np.testing.assert_allclose(ps["age_s"], new.age_s[e, i, js], rtol=1e-5)  # inf where never heard
    np.testing.assert_array_equal(ps["range_count"], np.minimum(new.range_count[e, i, js], 3))
    rel, fresh = ekf.estimates()
    np.testing.assert_array_equal(fresh, relative_ekf.fresh(ekf.params, new)[e, i, js])
    np.testing.assert_allclose(rel, relative_ekf.relative_position(new)[e, i, js], rtol=STEP_RTOL, atol=STEP_ATOL)


@pytest.mark.parametrize("name", sorted(PARAMS))
def test_each_step_of_a_lossy_synthetic_flight_matches_numpy(lib, name) -> None:
    """Every step of every observer, from the numpy filter's own state: 30 % of the exchanges lost (their
    ranges nan), 5 % outliers of +0.5..3 m through the median filter, the gate and the bias model."""
    params = PARAMS[name]
    run = synthetic.simulate(params, LOSSY, np.random.default_rng(1))
    n, st = LOSSY.agents, relative_ekf.init_state(params, LOSSY.worlds, LOSSY.agents)
    ekf = relative_ekf_c.CRelativeEkf(lib, params, n - 1)
    jumps = skipped = 0
    for inp in run.inputs:
        lost_nan = replace(inp, range_m=np.where(inp.received, inp.range_m, np.nan))
        new = relative_ekf.step(params, st, lost_nan, LOSSY.dt_s)
        for e in range(LOSSY.worlds):
            for i in range(n):
                ekf.load(st, e, i)
                own, links = relative_ekf_c.flat_inputs(lost_nan, i)
                ekf.step(own[e], links[e], LOSSY.dt_s)
                _check_step(ekf, new, e, i)
        med = np.median(st.range_hist_m, -1)
        jumps += int((inp.received & (st.range_count >= 3) & (np.abs(inp.range_m - med) > 0.5)).sum())
        skipped += int((inp.received & ~new.updated).sum())
        st = new
    assert jumps > 50  # the median filter replaced ranges, so its branch was compared
    assert (skipped > 0) == (params.gate_nis is not None)  # the gate refused updates, and only with a gate


@pytest.mark.parametrize("name", ["fixed_yaw", "yaw"])
def test_a_free_run_from_a_converged_state_tracks_numpy(lib, name) -> None:
    """20 s of the numpy filter, then the C port alone for 40 s (800 steps, losses and outliers) from its state."""
    params = PARAMS[name]
    sc = synthetic.SyntheticScenario(worlds=2, agents=4, duration_s=60.0, receive_prob=0.7, outlier_rate=0.05)
    run = synthetic.simulate(params, sc, np.random.default_rng(2))
    k0, n = 400, sc.agents
    st = relative_ekf.init_state(params, sc.worlds, n)
    for inp in run.inputs[:k0]:
        st = relative_ekf.step(params, st, inp, sc.dt_s)
    flat = [relative_ekf_c.flat_inputs(inp, 0) for inp in run.inputs[k0:]]
    worst = 0.0
    for e in range(sc.worlds):
        ekf = relative_ekf_c.CRelativeEkf(lib, params, n - 1)
        ekf.load(st, e, 0)
        for k, (own, links) in enumerate(flat):
            ekf.step(own[e], links[e], sc.dt_s)
            rel, _ = ekf.estimates()
            worst = max(worst, float(np.abs(rel[:, :2] - run.est_rel_m[k0 + k, e, 0, 1:]).max()))
    assert 0.0 < worst <= RUN_ATOL  # float32 is not float64 (> 0), and stays far below the range noise


def test_hand_made_steps_lost_outlier_stale_and_never_heard(lib) -> None:
    """3 pairs for 40 steps at 0.1 s: pair 0 ranged every step with a +3 m outlier at step 20 (the median
    filter takes it out), pair 1 lost from step 10 (held message, then stale after 1 s), pair 2 never heard."""
    params, dt, t_steps = fixed_yaw_params(), 0.1, 40
    own = np.tile(np.float32([0.2, -0.1, 0.0, 1.0]), (t_steps, 1, 1))  # (T, 1, 4)
    links = np.zeros((t_steps, 1, 3, 6), np.float32)
    k = np.arange(t_steps)
    links[:, 0, 0] = np.stack([np.ones(t_steps), 2.0 + 0.05 * k, 0.5 + 0 * k, 0.3 + 0 * k, 0 * k, 1.4 + 0 * k], -1)
    links[20, 0, 0, 1] += 3.0  # an outlier
    links[:, 0, 1] = np.stack([k < 10, 3.0 - 0.02 * k, -0.4 + 0 * k, 0.2 + 0 * k, 0 * k, 0.9 + 0 * k], -1)
    links[10:, 0, 1, 1:] = np.nan  # lost exchanges carry nothing usable
    links[:, 0, 2] = np.nan  # never received
    ekf, st = relative_ekf_c.CRelativeEkf(lib, params, 3), relative_ekf.init_state(params, 1, 4)
    for k in range(t_steps):  # each step from the numpy filter's state (observer 0 of 4 agents)
        new = relative_ekf.step(params, st, relative_ekf_c.observer_inputs(own[k], links[k]), dt)
        ekf.load(st, 0, 0)
        ekf.step(own[k, 0], links[k, 0], dt)
        _check_step(ekf, new, 0, 0)
        st = new
    got = relative_ekf_c.c_steps(lib, params, own, links, dt)  # the C port alone, from the prior
    assert got.fresh[:, 0, 0].all() and not got.fresh[:, 0, 2].any()
    assert got.fresh[18, 0, 1] and not got.fresh[20:, 0, 1].any()  # last exchange at step 9: stale once age > 1 s
    np.testing.assert_array_equal(got.cov_m2[-1, 0, 2], np.diag(np.float32([10.0, 10.0, 0.0])))  # still the prior
    no_median = fixed_yaw_params(median_jump_m=None)  # the outlier, unfiltered, moves the estimate
    raw = relative_ekf_c.c_steps(lib, no_median, own, links, dt)
    assert np.abs(raw.rel_m[20, 0, 0] - got.rel_m[20, 0, 0]).max() > 100 * STEP_ATOL


def test_bad_pair_counts_and_a_missing_compiler_are_one_line_errors(lib, tmp_path) -> None:
    with pytest.raises(UserError, match="1 .. 16 pairs, not 17"):
        relative_ekf_c.CRelativeEkf(lib, fixed_yaw_params(), 17)
    with pytest.raises(UserError, match="needs a C compiler"):
        relative_ekf_c.build_host(tmp_path / "x.so", cc="no-such-cc")
