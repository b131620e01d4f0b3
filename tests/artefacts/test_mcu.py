"""The C export on the STM32F405 under QEMU: same commands as the host build, counts that make sense, clear errors."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from i2sl.artefacts import mcu
from i2sl.artefacts.export_c import export_c
from i2sl.bench.mcu import record_windows, seeded_controller
from i2sl.errors import UserError

pytestmark = pytest.mark.skipif(
    any(shutil.which(t) is None for t in (*mcu.TOOLS, "gcc")),
    reason="needs arm-none-eabi-gcc, qemu-system-arm and gcc (`make mcu-toolchain` installs them)")


@pytest.fixture(scope="module")
def slots() -> np.ndarray:
    """(50, 6, 5, 4) follower windows recorded in two short zigzag flights (realistic radio)."""
    w = record_windows(50)
    assert w.shape == (50, 6, 5, 4) and (w[..., 3] < 0.5).any() and (w[..., 3] > 0.5).any()
    return w


@pytest.fixture(scope="module")
def tiny(slots, tmp_path_factory) -> Path:
    return seeded_controller("tiny", slots, tmp_path_factory.mktemp("tiny") / "tiny.npz")


def test_tiny_controller_on_qemu_matches_the_host_build(slots, tiny, tmp_path) -> None:
    row = mcu.measure(tiny, slots, tmp_path, radio="realistic")
    assert row["windows"] == 50 and row["neighbours"] == 5
    assert row["max_abs_diff_vs_host_c"] <= 1e-5 and row["max_abs_diff_vs_numpy"] <= 1e-5
    # -icount shift=0: 1 instruction per virtual ns, SysTick at the 168 MHz core clock
    assert row["instructions_per_tick"] == pytest.approx(1e9 / mcu.CLOCK_HZ, rel=1e-3)
    # at least one instruction per multiply-add of F1 and of F2 on each of 5 neighbours, and not 100x more
    macs = 25 * 16 + 16 * 16 + 16 * 3 + 5 * (25 * 16 + 16 * 16 + 16 * 3)
    assert macs < row["instructions_min"] <= row["instructions_median"] <= row["instructions_max"] < 100 * macs
    assert 0 < row["peak_stack_b"] < 4096 and row["controller_data_b"] == row["controller_bss_b"] == 0
    assert row["flash_b"] > row["controller_text_b"] > 4 * row["parameters"]  # the weights are in flash
    assert row["meets_flash"] and row["meets_ram_stack"] and row["meets_instructions"]


def test_commands_and_counts_per_window(slots, tiny, tmp_path) -> None:
    _, c = export_c(tiny, tmp_path / "c", radio="realistic")
    img = mcu.build(c, tmp_path / "mcu")
    got = mcu.run_qemu(img.harness, slots[:8], tmp_path / "q")
    assert got.commands.shape == (8, 3) and np.isfinite(got.commands).all()
    assert (np.linalg.norm(got.commands, axis=1) > 1e-3).any()  # not all zero
    again = mcu.run_qemu(img.harness, slots[:8], tmp_path / "q2")  # deterministic under -icount
    np.testing.assert_array_equal(again.commands, got.commands)
    np.testing.assert_array_equal(again.instructions, got.instructions)
    np.testing.assert_array_equal(again.stack_bytes, got.stack_bytes)


def test_failures_are_one_line_errors(slots, tiny, tmp_path, monkeypatch) -> None:
    h, c = export_c(tiny, tmp_path / "c", radio="realistic")
    img = mcu.build(c, tmp_path / "mcu")
    with pytest.raises(UserError, match="exited with code 1"):  # the harness refuses 6 neighbour slots
        mcu.run_qemu(img.harness, np.zeros((2, 7, 5, 4), np.float32), tmp_path / "q")
    with pytest.raises(UserError, match="timed out"):
        mcu.run_qemu(img.harness, slots, tmp_path / "q", timeout_s=1e-3)
    c.write_text(c.read_text().replace("return 0;\n}", "return 0\n}"))
    with pytest.raises(UserError, match=r"i2sl_controller.c: .*failed: .*error"):
        mcu.build(c, tmp_path / "bad")
    monkeypatch.setattr(mcu, "TOL", -1.0)  # any difference, even none, is over it
    with pytest.raises(UserError, match="differ from the host build"):
        mcu.measure(tiny, slots[:4], tmp_path / "m", radio="realistic")
    monkeypatch.setattr(mcu.shutil, "which", lambda _t: None)
    with pytest.raises(UserError, match="`make mcu` installs them"):
        mcu.build(c, tmp_path / "none")


@pytest.fixture(scope="module")
def slots12() -> np.ndarray:
    """(30, 6, 5, 12) windows under platform=crazyflie sensor=uwb_twr, with NaN / inf in a tenth of
    the readings (a link, message or own-state channel), stacked after the clean ones: (60, 6, 5, 12)."""
    w = record_windows(30, messages=True)
    assert w.shape == (30, 6, 5, 12) and (w[..., 3] < 0.5).any() and np.isfinite(w).all()
    rng = np.random.default_rng(4)
    bad_w = w.copy()
    bad = rng.random(w.shape[:-1]) < 0.1
    bad_w[bad, rng.integers(0, 12, bad.sum())] = rng.choice([np.nan, np.inf, -np.inf], bad.sum())
    return np.concatenate([w, bad_w])


def test_a_12_channel_controller_on_qemu_matches_the_host_build_and_numpy(slots12, tmp_path) -> None:
    from i2sl.artefacts.onboard import load_onboard_net

    npz = seeded_controller("tiny", slots12[:30], tmp_path / "tiny12.npz")
    assert load_onboard_net(npz).messages
    row = mcu.measure(npz, slots12, tmp_path / "m", radio="uwb_twr")
    assert row["windows"] == 60 and row["channels"] == 12
    assert row["max_abs_diff_vs_host_c"] <= 1e-5 and row["max_abs_diff_vs_numpy"] <= 1e-5
    h, c = export_c(npz, tmp_path / "c", radio="uwb_twr")
    assert "#define I2SL_CHANNELS 12" in h.read_text()
    img = mcu.build(c, tmp_path / "mcu")
    with pytest.raises(UserError, match="history or channel count is not the build's"):  # 4-channel windows
        mcu.run_qemu(img.harness, np.ascontiguousarray(slots12[:2, ..., :4]), tmp_path / "q")
    with pytest.raises(UserError, match="12 channels per reading"):
        mcu.measure(npz, np.ascontiguousarray(slots12[:2, ..., :4]), tmp_path / "m4", radio="uwb_twr")


def test_a_15_channel_controller_on_qemu_matches_the_host_build_and_numpy(tmp_path) -> None:
    """sensor=uwb_twr's own windows (the Gaussian sum in channels 12..14): the network reading them on the MCU."""
    from i2sl.artefacts.onboard import load_onboard_net

    w = record_windows(20, relative_filter="gsf")
    assert w.shape == (20, 6, 5, 15) and np.isfinite(w).all() and w[..., 14].min() > 0  # σ of every pair
    npz = seeded_controller("tiny", w, tmp_path / "tiny15.npz")
    assert load_onboard_net(npz).relative_filter == "gsf"
    row = mcu.measure(npz, w, tmp_path / "m", radio="uwb_twr")
    assert row["windows"] == 20 and row["channels"] == 15
    assert row["max_abs_diff_vs_host_c"] <= 1e-5 and row["max_abs_diff_vs_numpy"] <= 1e-5


def test_the_relative_ekf_on_qemu_matches_its_host_build_and_the_numpy_filter(tmp_path) -> None:
    """Li et al.'s EKF (its C port, 6 pairs) on a synthetic flight with losses and outliers, 2 observers x 4 s."""
    from i2sl.artefacts import mcu_ekf
    from i2sl.bench.mcu import table
    from i2sl.estimation import flops, relative_ekf_c, synthetic
    from i2sl.estimation.relative_ekf import fixed_yaw_params

    params = fixed_yaw_params()
    sc = synthetic.SyntheticScenario(worlds=1, agents=7, duration_s=4.0, dt_s=0.1, receive_prob=0.8, outlier_rate=0.05)
    run = synthetic.simulate(params, sc, np.random.default_rng(3))
    flat = [[relative_ekf_c.flat_inputs(inp, i) for i in (1, 4)] for inp in run.inputs]  # two followers
    own = np.stack([np.concatenate([o for o, _ in step]) for step in flat])  # (T, 2, 4)
    links = np.stack([np.concatenate([lk for _, lk in step]) for step in flat])  # (T, 2, 6, 6)
    row = mcu_ekf.measure(params, own, links, sc.dt_s, tmp_path, timeout_s=120)
    assert row["pairs"] == 6 and row["windows"] == 2 * 40 and row["fresh_equal_to_numpy"]
    assert row["max_abs_diff_vs_host_c"] <= mcu_ekf.TOL_HOST
    ref, _ = relative_ekf_c.numpy_steps(params, own, links, sc.dt_s)  # the row's reference is the filter that flew
    want = np.stack([run.est_rel_m[:, 0, obs, [j for j in range(7) if j != obs]] for obs in (1, 4)], 1)
    assert np.abs(ref.rel_m[..., :2] - want).max() < 1e-3  # only the inputs' float32 casts differ
    assert row["max_abs_diff_vs_numpy"] < 0.05  # from the prior, over a short flight (measured 3e-3 m)
    assert row["instructions_per_tick"] == pytest.approx(1e9 / mcu.CLOCK_HZ, rel=1e-3)
    predict_only, all_ranged = 6 * flops.PREDICT_FLOPS, flops.flops_per_decision(6).flops  # 852 and 2,016 FLOPs
    assert predict_only < row["instructions_min"] < row["instructions_median_some_lost"]
    assert all_ranged < row["instructions_median_all_received"] <= row["instructions_max"] < 20 * all_ranged
    assert 0 < row["peak_stack_b"] < 1024 and row["controller_data_b"] == row["controller_bss_b"] == 0
    assert row["static_ram_b"] > 6 * relative_ekf_c.PAIR_DTYPE.itemsize  # the 6 pairs' state is static
    assert "EKF only, the expert not included" in table([row])
    with pytest.raises(UserError, match="exited with code 1"):  # the harness is built for 6 pairs, not 7
        mcu_ekf.run_qemu(tmp_path / "mcu" / "harness.elf", params, np.zeros((2, 1, 4), np.float32),
                         np.zeros((2, 1, 7, 6), np.float32), 0.1, tmp_path / "q")
