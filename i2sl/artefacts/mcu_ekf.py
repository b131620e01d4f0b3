"""Li et al.'s relative EKF (its C port, :mod:`i2sl.estimation.relative_ekf_c`) on the STM32F405 under QEMU.

The network rows' build and run (:mod:`i2sl.artefacts.mcu`) for the filter: the port
(``i2sl/estimation/c_src/relative_ekf.c``, with ``I2SL_EKF_MAX_PAIRS`` set to the pairs measured)
cross-compiled with the same flags, linked with the same startup code and linker script into

* ``minimal.elf``: the filter's state and one decision (``ekf_minimal.c``): flash and static RAM;
* ``harness.elf``: ``ekf_harness.c`` runs recorded input sequences, one filter per sequence from
  the prior, and per decision (one ``i2sl_ekf_step`` over the pairs and the read-out of every
  estimate) paints the stack and reads SysTick under ``-icount shift=0``, calibrated as for the
  network rows.

Only the estimator: the expert that would run on its estimates is not in the image.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from i2sl.artefacts import mcu
from i2sl.artefacts.mcu import McuBuild, McuRun
from i2sl.errors import UserError
from i2sl.estimation import relative_ekf_c
from i2sl.estimation.relative_ekf import RelativeEkfParams

TOL_HOST = 1e-5  # max |MCU - host C| of an estimate [m] (the same C and float32 on both: any difference is libm)


def build(pairs: int, out_dir: str | Path) -> McuBuild:
    """Cross-compile the port for ``pairs`` pairs and link both images into ``out_dir``.

    Raises:
        UserError: the toolchain is missing or a compile or link step fails.
    """
    mcu.require_toolchain()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    src, port = mcu.source_dir(), relative_ekf_c.source_dir()
    gcc = ["arm-none-eabi-gcc", *mcu.CPU_FLAGS, *mcu.SECTION_FLAGS, f"-DI2SL_EKF_MAX_PAIRS={pairs}"]
    inc = ["-I", str(port)]
    steps = [
        [*gcc, *relative_ekf_c.STRICT, "-c", str(port / "relative_ekf.c"), "-o", str(out / "relative_ekf.o")],
        *([*gcc, *mcu.SUPPORT_FLAGS, *inc, "-c", str(src / f"{n}.c"), "-o", str(out / f"{n}.o")]
          for n in ("startup", "ekf_harness", "ekf_minimal")),
        *(["arm-none-eabi-gcc", *mcu.CPU_FLAGS, *mcu.LINK_FLAGS, "-T", str(src / "stm32f405.ld"), str(out / "startup.o"),
           str(out / "relative_ekf.o"), str(out / f"ekf_{n}.o"), "-lm", "-o", str(out / f"{n}.elf")]
          for n in ("harness", "minimal")),
    ]
    for cmd in steps:
        mcu.run_tool(cmd, f"relative_ekf: {' '.join(cmd[:1] + cmd[-3:])}")
    return McuBuild(out / "harness.elf", out / "minimal.elf", mcu.sizes(out / "relative_ekf.o"), mcu.sizes(out / "minimal.elf"),
                    tuple(" ".join(c) for c in steps))


def run_qemu(image: str | Path, params: RelativeEkfParams, own: np.ndarray, links: np.ndarray, dt_s: float,
             work_dir: str | Path, *, timeout_s: float = 300.0) -> tuple[McuRun, np.ndarray, np.ndarray]:
    """Run the harness on B sequences: ``own`` (T, B, 4), ``links`` (T, B, P, 6) (the port's flat layout).

    Returns:
        (the run: ``commands`` empty, instructions and stack per decision in sequence-major order,
        B x T), the estimates (T, B, P, 3) float32 [m] and fresh (T, B, P) bool.

    Raises:
        UserError: as :func:`i2sl.artefacts.mcu.run_qemu`, or a step was refused.
    """
    t, b, p, _ = links.shape
    flat = np.concatenate([np.asarray(own, np.float32), np.asarray(links, np.float32).reshape(t, b, -1)], -1)
    body = np.ascontiguousarray(flat.transpose(1, 0, 2))  # (B, T, 4 + 6P) sequence-major
    head = np.array([b, t, p, 4 + 6 * p], np.int32).tobytes()
    payload = head + relative_ekf_c.params_record(params).tobytes() + np.float32(dt_s).tobytes() + body.tobytes()
    rec_words = 3 + 4 * p
    words, cmd = mcu.run_image(image, payload, b * t, rec_words, work_dir, timeout_s=timeout_s)
    empty, passes, once, twice = (int(v) for v in words[2:6])
    if twice <= once:
        raise UserError(f"{image}: SysTick did not advance under QEMU (calibration ticks {once}, {twice})")
    per_tick = 2 * passes / (twice - once)
    rec = words[mcu.HEADER_WORDS:].reshape(b * t, rec_words)
    refused = int((rec[:, 2] != 0).sum())
    if refused:
        raise UserError(f"{image}: i2sl_ekf_step refused {refused} of {b * t} steps on the MCU")
    stack = rec[:, 1].astype(np.int64)
    if (stack >= mcu.PAINT_BYTES).any():
        raise UserError(f"{image}: a decision used the whole painted stack ({mcu.PAINT_BYTES} bytes)")
    per_pair = rec[:, 3:].reshape(b, t, p, 4)
    rel = per_pair[..., :3].copy().view(np.float32).transpose(1, 0, 2, 3)  # (T, B, P, 3)
    fresh = per_pair[..., 3].transpose(1, 0, 2) == 1
    run = McuRun(commands=np.zeros((0, 3), np.float32), stack_bytes=stack,
                 instructions=(rec[:, 0].astype(np.int64) - empty) * per_tick, instructions_per_tick=per_tick,
                 command=cmd)
    return run, rel, fresh


def measure(params: RelativeEkfParams, own: np.ndarray, links: np.ndarray, dt_s: float, work_dir: str | Path, *,
            timeout_s: float = 300.0) -> dict:
    """The EKF's row: sizes, stack, instructions per decision, and its estimates against the host build of the
    same C and against the numpy filter (float64), on B sequences ``own`` (T, B, 4), ``links`` (T, B, P, 6).

    Raises:
        UserError: as :func:`build` and :func:`run_qemu`, or the MCU's estimates differ from the host
            build's by more than :data:`TOL_HOST`, or its freshness flags differ at all.
    """
    t, b, p, _ = links.shape
    work = Path(work_dir)
    img = build(p, work / "mcu")
    got, rel, fresh = run_qemu(img.harness, params, own, links, dt_s, work / "qemu", timeout_s=timeout_s)
    lib = relative_ekf_c.build_host(work / "host" / "librelative_ekf.so")
    host = relative_ekf_c.c_steps(lib, params, own, links, dt_s)
    ref, _ = relative_ekf_c.numpy_steps(params, own, links, dt_s)
    diff_host = float(np.abs(rel - host.rel_m).max())
    if not diff_host <= TOL_HOST or not np.array_equal(fresh, host.fresh):
        raise UserError(f"relative_ekf: the MCU's estimates differ from the host build of the same C by {diff_host:.2e} m "
                        f"(tolerance {TOL_HOST:g}) or in {int((fresh != host.fresh).sum())} freshness flags")
    ins, stack = got.instructions, got.stack_bytes
    peak = int(stack.max())
    used = ref.fresh  # where the numpy filter's estimate is fresh, i.e. could be handed to the expert
    received = links[..., 0] > 0.5
    every = received.all(-1).T.reshape(-1)  # (B T,) in the harness's sequence-major order: every exchange arrived
    return {
        "model": f"relative EKF ({p} pairs)", "pairs": p, "sequences": b, "steps": t, "windows": b * t,
        "neighbours": p, "dt_s": dt_s, "estimate_yaw": params.estimate_yaw,
        "received_fraction": float(received.mean()), "fresh_fraction": float(used.mean()),
        "controller_text_b": img.controller.text, "controller_data_b": img.controller.data,
        "controller_bss_b": img.controller.bss, "image_text_b": img.image.text, "image_data_b": img.image.data,
        "image_bss_b": img.image.bss, "flash_b": img.image.flash, "static_ram_b": img.image.static_ram,
        "peak_stack_b": peak, "ram_stack_b": img.image.static_ram + peak,
        "instructions_median": float(np.median(ins)), "instructions_max": float(ins.max()),
        "instructions_median_all_received": float(np.median(ins[every])) if every.any() else float("nan"),
        "instructions_median_some_lost": float(np.median(ins[~every])) if (~every).any() else float("nan"),
        "instructions_min": float(ins.min()), "instructions_per_tick": got.instructions_per_tick,
        "implied_us_median_168mhz": float(np.median(ins)) / mcu.CLOCK_HZ * 1e6,
        "implied_us_max_168mhz": float(ins.max()) / mcu.CLOCK_HZ * 1e6,
        "max_abs_diff_vs_host_c": diff_host, "bit_equal_to_host_c": bool(np.array_equal(rel, host.rel_m)),
        "max_abs_diff_vs_numpy": float(np.abs(rel - ref.rel_m).max()),
        "max_abs_diff_vs_numpy_fresh": float(np.abs(rel - ref.rel_m)[used].max()) if used.any() else 0.0,
        "fresh_equal_to_numpy": bool(np.array_equal(fresh, ref.fresh)),
        "meets_flash": img.image.flash <= mcu.FLASH_TARGET_B,
        "meets_ram_stack": img.image.static_ram + peak <= mcu.RAM_TARGET_B,
        "meets_instructions": float(ins.max()) <= mcu.INSTRUCTIONS_TARGET,
        "build_commands": list(img.commands), "qemu_command": got.command, "toolchain": mcu.versions(),
    }
