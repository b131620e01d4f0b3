"""Li et al.'s relative EKF: vectorised = loop, convergence, loss, determinism, consistency, options."""

from __future__ import annotations

import ast
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from i2sl.errors import ConfigError
from i2sl.estimation import flops, own_state, relative_ekf, synthetic
from i2sl.estimation.relative_ekf import EkfInputs, RelativeEkfParams, fixed_yaw_params

WHITE = own_state.OwnStateNoise(vel_sigma_scale=0.0, vel_white_sigma_mps=0.25, height_sigma_scale=0.0,
                                yaw_rate_sigma_radps=0.0)  # own-state errors exactly as the filter's Q assumes


def _inputs(rng: np.random.Generator, e: int, n: int, lost: float = 0.3) -> EkfInputs:
    rec = rng.random((e, n, n)) > lost
    rng_m = rng.uniform(0.5, 4.0, (e, n, n))
    rng_m = np.where(rng.random((e, n, n)) < 0.2, rng_m + 2.0, rng_m)  # jumps for the median filter
    return EkfInputs(own_vel_mps=rng.normal(0, 0.5, (e, n, 2)), own_yaw_rate_radps=rng.normal(0, 0.3, (e, n)),
                     own_height_m=rng.uniform(0.8, 1.5, (e, n)), received=rec,
                     range_m=np.where(rec, rng_m, np.nan),  # lost entries are nan: they must not leak
                     msg_vel_mps=rng.normal(0, 0.5, (e, n, n, 2)), msg_yaw_rate_radps=rng.normal(0, 0.3, (e, n, n)),
                     msg_height_m=rng.uniform(0.8, 1.5, (e, n, n)))


def _loop_step(p: RelativeEkfParams, st: dict, inp: EkfInputs, dt: float, e: int, i: int, j: int) -> None:
    """One pair, one step, in plain Python (scalar algorithm of i2sl.estimation.flops)."""
    rec = bool(inp.received[e, i, j]) and i != j
    if rec:
        st["msg"] = [float(inp.msg_vel_mps[e, i, j, 0]), float(inp.msg_vel_mps[e, i, j, 1]),
                     float(inp.msg_yaw_rate_radps[e, i, j]), float(inp.msg_height_m[e, i, j])]
        st["heard"] = True
    if st["heard"]:
        u = [float(inp.own_vel_mps[e, i, 0]), float(inp.own_vel_mps[e, i, 1]), float(inp.own_yaw_rate_radps[e, i]),
             *st["msg"][:3]]
        st["s"], st["P"] = flops.predict_pair(p, st["s"], st["P"], u, dt)
    st["updated"] = False
    if rec:
        z = float(inp.range_m[e, i, j])
        used = z
        if p.median_jump_m is not None and st["count"] >= 3:
            med = sorted(st["hist"])[1]
            if abs(z - med) > p.median_jump_m:
                used = med
        st["hist"][st["count"] % 3] = z
        st["count"] += 1
        s, cov, nis = flops.update_pair(p, st["s"], st["P"], used, float(inp.own_height_m[e, i]), st["msg"][3])
        if p.gate_nis is None or nis <= p.gate_nis:
            st["s"], st["P"], st["updated"] = s, cov, True


@pytest.mark.parametrize("params", [RelativeEkfParams(), RelativeEkfParams(gate_nis=4.0, range_bias_slope=0.048,
                                                                            range_bias_offset_m=0.65),
                                    fixed_yaw_params(median_jump_m=None)])
def test_vectorised_equals_plain_loop(params: RelativeEkfParams) -> None:
    rng = np.random.default_rng(3)
    e, n, dt = 2, 3, 0.05
    state = relative_ekf.init_state(params, e, n)
    loop = {(a, i, j): {"s": [0.0, 0.0, 0.0], "heard": False, "msg": [0.0] * 4, "hist": [0.0] * 3, "count": 0,
                        "P": [[params.init_pos_var_m2 if r == c and r < 2 else (params.init_yaw_var_rad2 if r == c else 0.0)
                               for c in range(3)] for r in range(3)]}
            for a in range(e) for i in range(n) for j in range(n)}
    for _ in range(12):
        inp = _inputs(rng, e, n)
        state = relative_ekf.step(params, state, inp, dt)
        for key, st in loop.items():
            _loop_step(params, st, inp, dt, *key)
    for (a, i, j), st in loop.items():
        np.testing.assert_allclose(state.mean[a, i, j], st["s"], rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(state.cov[a, i, j], st["P"], rtol=1e-10, atol=1e-12)
        assert bool(state.updated[a, i, j]) == st["updated"]
        assert int(state.range_count[a, i, j]) == st["count"]
    assert np.isfinite(state.mean).all() and np.isfinite(state.cov).all()


def test_permuting_the_agents_permutes_every_pair_and_covariances_stay_positive_definite() -> None:
    p = RelativeEkfParams(gate_nis=16.0)
    rng = np.random.default_rng(11)
    e, n, perm = 2, 4, np.array([2, 0, 3, 1])
    a, b = relative_ekf.init_state(p, e, n), relative_ekf.init_state(p, e, n)
    for _ in range(15):
        inp = _inputs(rng, e, n)
        a = relative_ekf.step(p, a, inp, 0.05)
        agent = {"own_vel_mps": 1, "own_yaw_rate_radps": 1, "own_height_m": 1}
        moved = {f: (getattr(inp, f)[:, perm] if f in agent else getattr(inp, f)[:, perm][:, :, perm])
                 for f in inp.__dataclass_fields__}
        b = relative_ekf.step(p, b, EkfInputs(**moved), 0.05)
    np.testing.assert_array_equal(b.mean, a.mean[:, perm][:, :, perm])
    np.testing.assert_array_equal(b.cov, a.cov[:, perm][:, :, perm])
    heard = a.cov[a.heard]  # (K, 3, 3)
    np.testing.assert_allclose(heard, np.swapaxes(heard, -1, -2), rtol=0, atol=1e-12)
    assert (np.linalg.eigvalsh(heard) > 0).all()


def test_closed_form_process_noise_equals_dense_b_q_bt() -> None:
    rng = np.random.default_rng(0)
    p = RelativeEkfParams(vel_sigma_mps=0.3, yaw_rate_sigma_radps=0.2)
    mean = rng.normal(0, 2, (1, 2, 2, 3))
    own_v, own_r = rng.normal(0, 1, (1, 2, 2)), rng.normal(0, 1, (1, 2))
    msg_v, msg_r = rng.normal(0, 1, (1, 2, 2, 2)), rng.normal(0, 1, (1, 2, 2))
    dt = 0.1
    _, bqb = relative_ekf.predict(p, mean, np.zeros((1, 2, 2, 3, 3)), own_v, own_r, msg_v, msg_r, dt)
    x, y, psi = mean[0, 0, 1]
    c, s = np.cos(psi), np.sin(psi)
    b = dt * np.array([[-1, 0, y, c, -s, 0], [0, -1, -x, s, c, 0], [0, 0, -1, 0, 0, 1]])  # relativeEKF.py jacoB
    q = np.diag([0.09, 0.09, 0.04, 0.09, 0.09, 0.04])
    np.testing.assert_allclose(bqb[0, 0, 1], b @ q @ b.T, atol=1e-15)


def _steady_error(run: synthetic.SyntheticRun) -> tuple[np.ndarray, np.ndarray]:
    err = synthetic.position_error_m(run)[:, :, 0, 1]  # (T, E) follower 0's estimate of drone 1
    t = err.shape[0]
    return err[t // 2:].mean(0), err[: t // 120].mean(0)  # per world: last half, first 1 % (about 1 s)


def test_converges_below_li_et_al_figure_with_fixed_yaw() -> None:
    """Li et al.: < 0.2 m relative-position error. Here: range σ 0.18 m at 20 Hz, 120 s, 16 worlds."""
    run = synthetic.simulate(fixed_yaw_params(), synthetic.SyntheticScenario(duration_s=120.0),
                             np.random.default_rng(1))
    steady, start = _steady_error(run)
    assert np.median(start) > 1.0  # it starts far off: the prior is the origin
    assert np.median(steady) < 0.2
    assert steady.max() < 0.35


def test_converges_when_it_estimates_the_relative_yaw_too() -> None:
    """The full three-state filter, with yaw free (truth: 0): looser, the yaw costs accuracy."""
    run = synthetic.simulate(RelativeEkfParams(), synthetic.SyntheticScenario(duration_s=120.0),
                             np.random.default_rng(1))
    steady, _ = _steady_error(run)
    assert np.median(steady) < 0.3
    assert np.abs(run.final.mean[:, 0, 1, 2]).max() < 0.5  # relative yaw found near its true 0


def test_lost_ranges_mean_no_update_and_a_growing_covariance() -> None:
    sc = synthetic.SyntheticScenario(duration_s=60.0, worlds=8)
    steps = round(sc.duration_s / sc.dt_s)
    rec = np.ones((steps, sc.worlds, 2, 2), bool)
    rec[600:620] = False  # 30-31 s: nothing arrives (1 s, the firmware's stale limit)
    run = synthetic.simulate(fixed_yaw_params(), sc, np.random.default_rng(4), received=rec)
    tr = np.trace(run.cov_pos_m2[:, :, 0, 1], axis1=-2, axis2=-1)  # (T, E)
    assert (np.diff(tr[600:620], axis=0) > 0).all()  # prediction only: the covariance grows every step
    assert np.isnan(run.nis[600:620]).all() and not run.received[600:620].any()
    err = synthetic.position_error_m(run)[:, :, 0, 1]
    assert np.median(err[560:600]) < 0.25 and np.median(err[1100:]) < 0.25  # converged before, again after
    assert np.median(err[615:620]) > 2 * np.median(err[560:600])  # dead reckoning on held messages drifts


def test_stale_after_max_age_and_never_heard_pairs_keep_their_prior() -> None:
    p = RelativeEkfParams()
    rng = np.random.default_rng(5)
    state = relative_ekf.init_state(p, 1, 3)
    inp = _inputs(rng, 1, 3, lost=0.0)
    rec = np.zeros((1, 3, 3), bool)
    rec[0, 0, 1] = True
    state = relative_ekf.step(p, state, replace(inp, received=rec), 0.1)
    assert relative_ekf.fresh(p, state)[0, 0, 1] and not relative_ekf.fresh(p, state)[0, 0, 2]
    none = replace(inp, received=np.zeros((1, 3, 3), bool))
    for _ in range(11):  # 1.1 s without an exchange
        state = relative_ekf.step(p, state, none, 0.1)
    assert not relative_ekf.fresh(p, state)[0, 0, 1]
    np.testing.assert_array_equal(state.mean[0, 0, 2], 0.0)  # never heard: the prior, untouched
    np.testing.assert_array_equal(state.cov[0, 0, 2], np.diag([p.init_pos_var_m2] * 2 + [p.init_yaw_var_rad2]))


def test_same_seed_same_run_other_seed_differs() -> None:
    sc = synthetic.SyntheticScenario(duration_s=5.0, worlds=4, receive_prob=0.7, outlier_rate=0.05)
    a, b, c = (synthetic.simulate(RelativeEkfParams(), sc, np.random.default_rng(s)) for s in (7, 7, 8))
    for f in ("truth_rel_m", "est_rel_m", "cov_pos_m2", "received"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    assert not np.array_equal(a.est_rel_m, c.est_rel_m)


def _consistency(params: RelativeEkfParams) -> tuple[float, float]:
    run = synthetic.simulate(params, synthetic.SyntheticScenario(worlds=32, noise=WHITE), np.random.default_rng(2))
    t = run.est_rel_m.shape[0]
    nees = synthetic.nees(run)[t // 2:][:, :, [0, 1], [1, 0]]  # both directions, last half
    return float(np.mean(nees <= 5.991)), float(np.median(nees))  # chi2(2) 95 % point; its median is 1.386


def test_nees_is_roughly_consistent_and_flags_an_overconfident_filter() -> None:
    inside, median = _consistency(fixed_yaw_params(vel_sigma_mps=0.25))
    assert 0.8 <= inside <= 0.99 and 0.9 <= median <= 2.2  # a few worlds lock onto the mirror first (see docs)
    inside, median = _consistency(fixed_yaw_params(vel_sigma_mps=0.025, range_sigma_m=0.018))
    assert inside < 0.5 and median > 10


def test_fixed_yaw_keeps_the_relative_yaw_exactly_zero() -> None:
    run = synthetic.simulate(fixed_yaw_params(), synthetic.SyntheticScenario(duration_s=5.0, worlds=2),
                             np.random.default_rng(0))
    assert (run.final.mean[..., 2] == 0).all() and (run.final.cov[..., 2, :] == 0).all()


def test_median_filter_replaces_a_jump_but_passes_the_first_ranges() -> None:
    p = RelativeEkfParams()
    hist, count = np.zeros((1, 1, 1, 3)), np.zeros((1, 1, 1), np.int64)
    one = np.ones((1, 1, 1), bool)
    used = []
    for z in (9.0, 2.0, 2.1, 2.05, 5.0, 2.02):
        d, hist, count = relative_ekf.prefilter_range(p, hist, count, np.full((1, 1, 1), z), one)
        used.append(float(d[0, 0, 0]))
    assert used[:4] == [9.0, 2.0, 2.1, 2.05]  # fewer than 3 before: through; 2.05 vs median(9, 2, 2.1) = 2.1: kept
    assert used[4] == pytest.approx(2.05)  # 5.0 vs median(2.05, 2.0, 2.1): replaced by the median
    assert used[5] == pytest.approx(2.02)  # the raw 5.0 entered the history: median(2.05, 5.0, 2.1) = 2.1, kept


def test_innovation_gate_rejects_an_outlier_only_when_on() -> None:
    for gate, expect in ((None, True), (9.0, False)):
        p = fixed_yaw_params(gate_nis=gate, median_jump_m=None)
        sc = synthetic.SyntheticScenario(duration_s=30.0, worlds=1)
        run = synthetic.simulate(p, sc, np.random.default_rng(0))
        st = run.final
        inp = EkfInputs(own_vel_mps=np.zeros((1, 2, 2)), own_yaw_rate_radps=np.zeros((1, 2)),
                        own_height_m=np.ones((1, 2)), received=np.ones((1, 2, 2), bool),
                        range_m=np.full((1, 2, 2), 25.0), msg_vel_mps=np.zeros((1, 2, 2, 2)),
                        msg_yaw_rate_radps=np.zeros((1, 2, 2)), msg_height_m=np.ones((1, 2, 2)))
        after = relative_ekf.step(p, st, inp, sc.dt_s)
        assert bool(after.updated[0, 0, 1]) is expect


@pytest.mark.parametrize("key, value", [("range_sigma_m", 0.0), ("vel_sigma_mps", -1.0), ("init_pos_var_m2", 0.0),
                                        ("gate_nis", 0.0), ("median_jump_m", -0.5), ("stale_after_s", 0.0),
                                        ("range_bias_slope", 1.0), ("init_yaw_var_rad2", float("nan"))])
def test_bad_params_name_the_key(key: str, value: float) -> None:
    with pytest.raises(ConfigError, match=f"ekf.{key}="):
        RelativeEkfParams(**{key: value})


@pytest.mark.parametrize("key, value", [("agents", 1), ("worlds", 0), ("dt_s", 0.0), ("receive_prob", 1.5),
                                        ("outlier_rate", -0.1), ("range_sigma_m", -1.0)])
def test_bad_synthetic_scenario_names_the_key(key: str, value: float) -> None:
    with pytest.raises(ConfigError, match=f"synthetic.{key}="):
        synthetic.SyntheticScenario(**{key: value})


def test_the_package_imports_only_numpy_contracts_errors_and_the_registry() -> None:
    import i2sl.estimation as pkg

    allowed = ("numpy", "i2sl.contracts", "i2sl.errors", "i2sl.estimation", "__future__", "math", "collections",
               "dataclasses", "types",
               "ctypes", "os", "shutil", "tempfile", "importlib.resources", "pathlib", "i2sl.atomic",  # the C port's build
               "i2sl.registry")  # the filters' registry (sensor.relative_filter)
    for path in Path(pkg.__file__).parent.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module] if isinstance(node, ast.ImportFrom) and node.module else [])
            for name in names:
                assert name.startswith(allowed), f"{path.name} imports {name}"
