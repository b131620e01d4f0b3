"""The C export built for a Crazyflie's microcontroller and run under QEMU (issue 18, item 3).

A build target of the C format (:mod:`i2sl.artefacts.export_c`), not a format of its own: the
exported ``i2sl_controller.c`` is cross-compiled for the STM32F405 (Cortex-M4F, hard-float
single precision) with ``arm-none-eabi-gcc`` and newlib's libm, linked twice with the startup
code and linker script in ``mcu_src/``:

* ``minimal.elf``: the reset path, the controller and a ``main`` that calls ``i2sl_decide`` once
  (sections garbage-collected): the flash and static RAM a flight controller's firmware would add.
* ``harness.elf``: the same controller behind a harness that QEMU's ``netduinoplus2`` board (an
  STM32F405) runs with ARM semihosting: it reads recorded windows (4 channels per reading, or 12
  for a model with ``sensor.messages``: ``I2SL_CHANNELS``) from ``in.bin``, and for each
  paints the stack, reads SysTick, decides, reads SysTick again and finds the deepest stack word
  written; commands, ticks and stack depth go to ``out.bin``.

QEMU runs with ``-icount shift=0,align=off``: virtual time advances exactly 1 ns per guest
instruction, so SysTick counts instructions, not cycles (QEMU is not cycle-accurate; on the real
core FP loads, divides and branches take more than one cycle). The ratio of instructions to
ticks is not assumed from QEMU's clock wiring: the harness times a loop of a known instruction
count (``subs``/``bne``) at two lengths in the same run, and the difference calibrates it.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path

import numpy as np

from i2sl.artefacts.export_c import CFLAGS
from i2sl.errors import UserError

CPU_FLAGS = ("-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard")  # STM32F405
SECTION_FLAGS = ("-ffunction-sections", "-fdata-sections")
# The harness and startup need GNU C (inline asm, register variables); the controller keeps CFLAGS.
SUPPORT_FLAGS = ("-std=gnu99", "-O2", "-Wall", "-Wextra", "-Werror")
LINK_FLAGS = ("-nostartfiles", "--specs=nano.specs", "-Wl,--gc-sections")
TOOLS = ("arm-none-eabi-gcc", "arm-none-eabi-size", "qemu-system-arm")
APT_PACKAGES = ("gcc-arm-none-eabi", "libnewlib-arm-none-eabi", "qemu-system-arm")
QEMU_ARGS = ("-M", "netduinoplus2", "-nographic", "-monitor", "none", "-serial", "none",
             "-semihosting-config", "enable=on,target=native", "-icount", "shift=0,align=off")
CLOCK_HZ = 168e6  # STM32F405 core clock [Hz]: the implied time assumes one instruction per cycle
# issue 18's targets for the distilled controller
FLASH_TARGET_B, RAM_TARGET_B, INSTRUCTIONS_TARGET = 32 * 1024, 8 * 1024, 200_000
TOL = 1e-5  # max |MCU - host C| [m/s] tolerated (the C tests' bar)
MAGIC = 0x4C533249  # "I2SL", the first word of out.bin
PAINT_BYTES = 32768  # harness.c: the painted stack below main's frame
HEADER_WORDS, RECORD_WORDS = 6, 6


def source_dir() -> Path:
    """The startup code, linker script and harnesses (package data)."""
    return Path(str(files("i2sl.artefacts") / "mcu_src"))


def missing_tools() -> list[str]:
    """The cross toolchain and emulator programs not on PATH (empty when the MCU build can run)."""
    return [t for t in TOOLS if shutil.which(t) is None]


def require_toolchain() -> None:
    """Raise a one-line :class:`UserError` naming what is missing and how to install it."""
    missing = missing_tools()
    if missing:
        raise UserError(f"the MCU build needs {', '.join(missing)} (not on PATH): `make mcu` installs them "
                        f"(apt-get install {' '.join(APT_PACKAGES)})")


def run_tool(cmd: list[str], what: str, **kw: object) -> subprocess.CompletedProcess:
    """Run one toolchain command; a failure is one :class:`UserError` line naming ``what``."""
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, check=False, **kw)
    except FileNotFoundError:
        require_toolchain()
        raise
    if res.returncode != 0:
        lines = (res.stderr or res.stdout).strip().splitlines()
        raise UserError(f"{what} failed: {' / '.join(lines[:3]) or f'exit code {res.returncode}'}")
    return res


@dataclass(frozen=True, slots=True)
class Sizes:
    """``arm-none-eabi-size`` (Berkeley) of one file [bytes]."""

    text: int
    data: int
    bss: int

    @property
    def flash(self) -> int:
        """What is stored in flash: code, constants and the initial values of .data."""
        return self.text + self.data

    @property
    def static_ram(self) -> int:
        """.data plus .bss."""
        return self.data + self.bss


def sizes(path: str | Path) -> Sizes:
    """The Berkeley sizes of an object or ELF file."""
    out = run_tool(["arm-none-eabi-size", "-B", str(path)], f"arm-none-eabi-size {path}").stdout.splitlines()
    text, data, bss = (int(v) for v in out[1].split()[:3])
    return Sizes(text, data, bss)


@dataclass(frozen=True, slots=True)
class McuBuild:
    """The two images of one exported controller and their sizes."""

    harness: Path  # the QEMU harness image
    minimal: Path  # the one-decision firmware (flash and static RAM)
    controller: Sizes  # the controller object alone
    image: Sizes  # minimal.elf: startup, controller, libm and a one-decision main
    commands: tuple[str, ...]  # the compile and link command lines, as run


def build(c_file: str | Path, out_dir: str | Path) -> McuBuild:
    """Cross-compile ``i2sl_controller.c`` (its header beside it) into ``out_dir``.

    Raises:
        UserError: the toolchain is missing or a compile or link step fails.
    """
    require_toolchain()
    c_file, out = Path(c_file), Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    src = source_dir()
    gcc = ["arm-none-eabi-gcc", *CPU_FLAGS, *SECTION_FLAGS]
    inc = ["-I", str(c_file.parent)]
    steps = [
        [*gcc, *CFLAGS, "-c", str(c_file), "-o", str(out / "controller.o")],
        *([*gcc, *SUPPORT_FLAGS, *inc, "-c", str(src / f"{n}.c"), "-o", str(out / f"{n}.o")]
          for n in ("startup", "harness", "minimal")),
        *(["arm-none-eabi-gcc", *CPU_FLAGS, *LINK_FLAGS, "-T", str(src / "stm32f405.ld"), str(out / "startup.o"),
           str(out / "controller.o"), str(out / f"{n}.o"), "-lm", "-o", str(out / f"{n}.elf")]
          for n in ("harness", "minimal")),
    ]
    for cmd in steps:
        run_tool(cmd, f"{c_file.name}: {' '.join(cmd[:1] + cmd[-3:])}")
    return McuBuild(out / "harness.elf", out / "minimal.elf", sizes(out / "controller.o"), sizes(out / "minimal.elf"),
                    tuple(" ".join(c) for c in steps))


@dataclass(frozen=True, slots=True)
class McuRun:
    """What the harness measured under QEMU, one entry per window."""

    commands: np.ndarray  # (B, 3) float32 [m/s]
    instructions: np.ndarray  # (B,) guest instructions per decision (calibrated ticks)
    stack_bytes: np.ndarray  # (B,) deepest stack use of the decision [bytes]
    instructions_per_tick: float  # the calibration: 2 x loop passes / their ticks
    command: str  # the QEMU command line, as run


def run_image(image: str | Path, payload: bytes, records: int, record_words: int, work_dir: str | Path, *,
              timeout_s: float = 300.0) -> tuple[np.ndarray, str]:
    """Run a harness image under QEMU on ``in.bin`` = ``payload``: (out.bin's uint32 words, the command line).

    out.bin must hold the :data:`HEADER_WORDS` header (starting with :data:`MAGIC`) and ``records``
    records of ``record_words`` words each.

    Raises:
        UserError: QEMU is missing, times out or exits non-zero, or its output is incomplete.
    """
    require_toolchain()
    work = Path(work_dir)
    work.mkdir(parents=True, exist_ok=True)
    (work / "in.bin").write_bytes(payload)
    (work / "out.bin").unlink(missing_ok=True)
    cmd = ["qemu-system-arm", *QEMU_ARGS, "-kernel", str(Path(image).resolve())]
    try:
        res = subprocess.run(cmd, cwd=work, capture_output=True, text=True, timeout=timeout_s, check=False)
    except subprocess.TimeoutExpired:
        raise UserError(f"{image}: qemu-system-arm timed out after {timeout_s:g} s on {records} windows") from None
    if res.returncode != 0:
        why = " / ".join((res.stderr + res.stdout).strip().splitlines()[:3]) or "no message"
        raise UserError(f"{image}: qemu-system-arm exited with code {res.returncode} ({why})")
    raw = (work / "out.bin").read_bytes() if (work / "out.bin").is_file() else b""
    words = np.frombuffer(raw[: len(raw) // 4 * 4], np.uint32)
    want = HEADER_WORDS + record_words * records
    if words.size != want or words[0] != MAGIC:
        raise UserError(f"{image}: the harness wrote {len(raw)} bytes, expected {4 * want}")
    return words, " ".join(cmd)


def run_qemu(image: str | Path, slots: np.ndarray, work_dir: str | Path, *, timeout_s: float = 300.0) -> McuRun:
    """Run the harness image on ``slots`` (B, 1 + K, H, C) float32 windows, slot 0 the leader.

    C is the build's ``I2SL_CHANNELS`` (4, or 12 with the messages); the harness refuses (exit code
    1) windows of another history or channel count.

    Raises:
        UserError: QEMU is missing, times out or exits non-zero, or its output is incomplete, or a
            decision was refused or overflowed the painted stack.
    """
    require_toolchain()
    r = np.ascontiguousarray(slots, dtype=np.float32)
    if r.ndim != 4:
        raise UserError(f"windows of shape {r.shape}: the harness takes (B, 1 + K, H, C)")
    b, s, h, c = r.shape
    words, cmd = run_image(image, np.array([b, s - 1, h, c], np.int32).tobytes() + r.tobytes(), b, RECORD_WORDS,
                           work_dir, timeout_s=timeout_s)
    empty, passes, once, twice = (int(v) for v in words[2:6])
    if twice <= once:
        raise UserError(f"{image}: SysTick did not advance under QEMU (calibration ticks {once}, {twice})")
    per_tick = 2 * passes / (twice - once)  # the loop's extra `passes` passes are 2 x passes instructions
    rec = words[HEADER_WORDS:].reshape(b, RECORD_WORDS)
    refused = int((rec[:, 5] != 0).sum())
    if refused:
        raise UserError(f"{image}: i2sl_decide refused {refused} of {b} windows on the MCU")
    stack = rec[:, 4].astype(np.int64)
    if (stack >= PAINT_BYTES).any():
        raise UserError(f"{image}: a decision used the whole painted stack ({PAINT_BYTES} bytes)")
    return McuRun(commands=rec[:, :3].copy().view(np.float32), stack_bytes=stack,
                  instructions=(rec[:, 3].astype(np.int64) - empty) * per_tick, instructions_per_tick=per_tick,
                  command=cmd)


def measure(controller: str | Path, slots: np.ndarray, work_dir: str | Path, *, radio: str,
            timeout_s: float = 300.0) -> dict:
    """One row: sizes, stack, instructions per decision and the MCU commands against the host build.

    Args:
        controller: an exported controller file (``.npz``).
        slots: (B, 1 + K, H, C) float32 recorded windows, slot 0 the leader; C the model's (4, or
            12 with the messages).
        work_dir: where the sources, images and QEMU files go.
        radio: the radio named in the exported header.

    Raises:
        UserError: as :func:`build` and :func:`run_qemu`; windows of another channel count than the
            model's; or the MCU's commands differ from the host build of the same C by more than :data:`TOL`.
    """
    from i2sl.artefacts.c_controller import CController
    from i2sl.artefacts.export_c import build_shared, export_c
    from i2sl.artefacts.onboard import load_onboard_net

    net = load_onboard_net(controller)
    net.check_channels(slots)  # before anything is built
    work = Path(work_dir)
    header, source = export_c(controller, work / "c", radio=radio)
    img = build(source, work / "mcu")
    got = run_qemu(img.harness, slots, work / "qemu", timeout_s=timeout_s)
    host = CController(build_shared(source, work / "c" / "libhost.so"), header).decide(slots)
    numpy_cmd = net.decide(slots[:, 0], slots[:, 1:])
    diff_host = float(np.abs(got.commands - host).max())
    if not diff_host <= TOL:
        raise UserError(f"{controller}: the MCU's commands differ from the host build of the same C by "
                        f"{diff_host:.2e} m/s (tolerance {TOL:g})")
    ins, stack = got.instructions, got.stack_bytes
    peak = int(stack.max())
    return {
        "kind": net.kind, "hidden": int(net.f1[0][0].shape[1]), "layers": net.layers, "pooling": net.pooling,
        "activation": net.activation_name, "parameters": net.parameters(), "neighbours": int(slots.shape[1] - 1),
        "windows": int(slots.shape[0]), "channels": int(slots.shape[-1]), "controller_text_b": img.controller.text,
        "controller_data_b": img.controller.data, "controller_bss_b": img.controller.bss,
        "image_text_b": img.image.text, "image_data_b": img.image.data, "image_bss_b": img.image.bss,
        "flash_b": img.image.flash, "static_ram_b": img.image.static_ram, "peak_stack_b": peak,
        "ram_stack_b": img.image.static_ram + peak,
        "instructions_median": float(np.median(ins)), "instructions_max": float(ins.max()),
        "instructions_min": float(ins.min()), "instructions_per_tick": got.instructions_per_tick,
        "implied_us_median_168mhz": float(np.median(ins)) / CLOCK_HZ * 1e6,
        "implied_us_max_168mhz": float(ins.max()) / CLOCK_HZ * 1e6,
        "max_abs_diff_vs_host_c": diff_host, "bit_equal_to_host_c": bool(np.array_equal(got.commands, host)),
        "max_abs_diff_vs_numpy": float(np.abs(got.commands - numpy_cmd).max()),
        "meets_flash": img.image.flash <= FLASH_TARGET_B, "meets_ram_stack": img.image.static_ram + peak <= RAM_TARGET_B,
        "meets_instructions": float(ins.max()) <= INSTRUCTIONS_TARGET,
        "build_commands": list(img.commands), "qemu_command": got.command,
        "toolchain": versions(),
    }


def versions() -> dict:
    """The first line of ``--version`` of each tool."""
    out = {}
    for tool in ("arm-none-eabi-gcc", "qemu-system-arm"):
        res = subprocess.run([tool, "--version"], capture_output=True, text=True, check=False,
                             env={**os.environ, "LC_ALL": "C"})
        out[tool] = (res.stdout.splitlines() or ["unknown"])[0]
    return out
