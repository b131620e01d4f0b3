"""``make mcu`` / ``i2sl mcu``: the onboard controller on the Crazyflie's STM32F405, under QEMU (issue 18, item 3).

Flash, static RAM, peak stack and instructions per decision (:mod:`i2sl.artefacts.mcu`) of the
distilled ``tiny`` controller and of the chain's ``set`` model (``conf/model/<name>.yaml``), each
run on the same few hundred follower windows recorded in short zigzag flights under the
realistic radio, and of ``tiny`` reading 12 channels (``sensor.messages``: each neighbour's
message and the follower's own state) on windows recorded under ``platform=crazyflie
sensor=uwb_twr``; each one's commands checked against the host build of the same C. Without a trained
chain the weights are seeded random (``torch.manual_seed(0)``) with a normalisation fitted on the
recorded windows: the sizes do not depend on the weight values, the instruction counts only
through the data-dependent branches of ReLU and of libm (expf, tanhf, cosf, sinf).
``--controller`` (``make mcu CONTROLLER=``) measures a controller file instead (e.g.
``models/iterN/controller_small.npz`` of ``i2sl distill``). Without it a last row measures Li et
al.'s relative EKF, the range-only baseline, through its C port (:mod:`i2sl.bench.mcu_ekf`).
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np

from i2sl.artefacts import mcu
from i2sl.contracts.controllers import ReadingsController
from i2sl.contracts.readings import ReadingWindow, channel_count

MODELS = (("tiny", False), ("set", False), ("tiny", True))  # (model, sensor.messages): the distilled size (the
# targets), the chain's default network, the distilled size reading the 12 channels of a radio with messages
SEEDED = "seeded random (torch.manual_seed(0)), normalisation fitted on the recorded windows"
RADIO = "realistic"
MESSAGES_RADIO = ("platform=crazyflie", "sensor=uwb_twr", "sensor.relative_ekf=false")  # 12 channels: sensor.messages


def filter_radio(relative_filter: str) -> tuple[str, ...]:
    """The overrides of windows with that relative filter's channels (15: ``sensor=uwb_twr``'s own)."""
    return "platform=crazyflie", "sensor=uwb_twr", "sensor.relative_ekf=true", f"sensor.relative_filter={relative_filter}"


class _Recorder(ReadingsController):
    """Flies the sensor baseline and keeps every follower window it was given, in slot layout."""

    def __init__(self, inner: ReadingsController) -> None:
        self.inner, self.history, self.kept = inner, inner.history, []

    def reset(self, worlds: int) -> None:
        self.inner.reset(worlds)

    def command(self, window: ReadingWindow) -> np.ndarray:
        self.kept.append(window.slots())  # (E F, 1 + K, H, C)
        return self.inner.command(window)


def record_windows(count: int, *, followers: int = 6, seed: int = 0, messages: bool = False,
                   relative_filter: str | None = None) -> np.ndarray:
    """(count, followers, H, C) follower windows (slot 0 the leader) of two short zigzag flights.

    The sensor baseline (:class:`InvertedController`) flies two 25 s zigzags under the realistic
    radio (take-off, lost readings and all), or with ``messages`` under :data:`MESSAGES_RADIO`
    (C = 12: each neighbour's message and the follower's own state), or with ``relative_filter`` under
    ``sensor=uwb_twr`` with that filter in channels 12..14 (C = 15); ``count`` windows evenly
    spaced over every follower window of the recording are kept. Deterministic for a given seed.
    """
    from i2sl.config.compose import load_config
    from i2sl.control.inverted import InvertedController
    from i2sl.rollout.experiment import fly_experiment
    from i2sl.workflow.build import world_from_config
    from i2sl.workflow.seeding import derive_rng

    radio = (list(filter_radio(relative_filter)) if relative_filter else list(MESSAGES_RADIO) if messages
             else [f"sensor={RADIO}"])
    cfg = load_config(["experiment.flights=2", "experiment.max_duration_s=25", *radio,
                       f"swarm.followers={followers}", "experiment.record=false", "experiment.figures=false"])[0]
    world = world_from_config(cfg)
    rec = _Recorder(InvertedController(cfg.flocking, world.radio, history=cfg.model.history))
    fly_experiment(world, rec, cfg.experiment, derive_rng(seed, "mcu-windows"), 0)
    every = np.concatenate(rec.kept)  # (T E F, F, H, C)
    pick = np.linspace(0, len(every) - 1, min(count, len(every))).round().astype(int)
    return np.ascontiguousarray(every[pick], dtype=np.float32)


def seeded_controller(model: str, slots: np.ndarray, path: str | Path, relative_filter: str = "gsf") -> Path:
    """A controller file of ``conf/model/<model>.yaml`` with seeded random weights, normalised on ``slots``
    (B, S, H, C): a model with the messages when C is 12, and with ``relative_filter``'s channels when 15."""
    import torch

    from i2sl.artefacts.export_npz import export_net
    from i2sl.config.compose import load_config
    from i2sl.policy.features import FeatureLayout
    from i2sl.policy.models import I2SLNet
    from i2sl.policy.train import fit_normalisation

    cfg = load_config([f"model={model}", f"sensor={RADIO}"])[0]
    torch.manual_seed(0)
    layout = FeatureLayout(encoding=cfg.model.angle_encoding, history=cfg.model.history, followers=slots.shape[1],
                           floor_dbm=cfg.sensor.sensitivity_dbm, messages=slots.shape[-1] >= channel_count(True),
                           ekf=slots.shape[-1] == channel_count(True, True), relative_filter=relative_filter)
    net = I2SLNet(cfg.model, layout)
    newest = torch.from_numpy(slots[:, :, -1])  # (B, S, C) the newest readings
    fit_normalisation(net, newest[:, 0], newest[:, 1:])
    return export_net(path, net.eval(), cfg.model, vmax_ms=cfg.flocking.vmax_ms,
                      source={"weights": SEEDED, "model": model})


def mcu_rows(*, controller: str | Path | None = None, windows: int = 300, timeout_s: float = 600.0) -> list[dict]:
    """One row per model of :data:`MODELS` (seeded weights), or one for ``controller``.

    Raises:
        UserError: the toolchain is missing, a build or QEMU run fails, or the MCU's commands
            differ from the host build.
    """
    mcu.require_toolchain()
    if controller is not None:
        from i2sl.artefacts.onboard import load_onboard_net

        net = load_onboard_net(controller)
        jobs = [(Path(controller).name, None, net.messages, net.followers, net.relative_filter)]
    else:  # (row name, seeded model, messages, F, relative filter)
        jobs = [(f"{m}+messages" if msg else m, m, msg, 6, None) for m, msg in MODELS]
    recorded = {(msg, f, rf): record_windows(windows, followers=f, messages=msg, relative_filter=rf)
                for _, _, msg, f, rf in jobs}
    rows = []
    with tempfile.TemporaryDirectory(prefix="i2sl-mcu-") as tmp:
        for name, model, msg, f, rf in jobs:
            slots = recorded[(msg, f, rf)]
            work = Path(tmp) / name
            if model is None:
                path, weights = Path(controller), f"from the controller file {controller}"
            else:
                path, weights = seeded_controller(model, slots, Path(tmp) / f"{name}.npz"), SEEDED
            radio = " ".join(filter_radio(rf)) if rf else " ".join(MESSAGES_RADIO) if msg else RADIO
            row = mcu.measure(path, slots, work, radio=radio, timeout_s=timeout_s)
            short = (str(work) + "/", str(mcu.source_dir()) + "/")  # the commands as run from their directories
            row["build_commands"] = [_strip(c, short) for c in row["build_commands"]]
            rows.append({"model": name, "weights": weights, "radio": radio, **row})
        if controller is None:  # Li et al.'s relative EKF beside the networks (its C port, 6 pairs)
            from i2sl.bench.mcu_ekf import ekf_row

            row = ekf_row(Path(tmp) / "ekf", timeout_s=timeout_s)
            short = (str(Path(tmp) / "ekf") + "/", str(mcu.source_dir()) + "/")
            port = str(_port_dir())  # the port's directory, as the repository names it
            row["build_commands"] = [_strip(c.replace(port, "i2sl/estimation/c_src"), short) for c in row["build_commands"]]
            rows.append(row)
    return rows


def _port_dir() -> Path:
    from i2sl.estimation.relative_ekf_c import source_dir

    return source_dir()


def bench_rows(quick: bool = False) -> list[dict]:
    """The ``make bench`` rows: :func:`mcu_rows` when the toolchain is on PATH, else one row saying why not."""
    from i2sl.errors import UserError

    missing = mcu.missing_tools()
    if missing:
        return [{"skipped": f"{', '.join(missing)} not on PATH; `make mcu` installs them and measures"}]
    try:
        return mcu_rows(windows=50 if quick else 300)
    except UserError as exc:
        return [{"error": str(exc)}]


def _strip(cmd: str, prefixes: tuple[str, ...]) -> str:
    for p in prefixes:
        cmd = cmd.replace(p, "")
    return cmd


def _yes(ok: bool) -> str:
    return "yes" if ok else "no"


def table(rows: list[dict]) -> str:
    """The MCU table: one row per controller, the targets in the last column."""
    out = ["| model | flash B | static RAM B | peak stack B | RAM+stack B | instructions/decision (median, max) "
           "| implied µs at 168 MHz (median, max) | max \\|diff\\| vs host C | meets target? |",
           "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        met = (f"flash {_yes(r['meets_flash'])}, RAM {_yes(r['meets_ram_stack'])}, "
               f"instructions {_yes(r['meets_instructions'])}")
        what = (f"{r['model']} ({r['kind']}, {r['hidden']} x {r['layers']} {r['activation']}, {r['pooling']}; "
                f"{r['parameters']:,} parameters)" if "pairs" not in r else
                f"Li et al.'s relative EKF, {r['pairs']} pairs (EKF only, the expert not included)")
        out.append(f"| {what} | {r['flash_b']:,} | {r['static_ram_b']:,} | {r['peak_stack_b']:,} "
                   f"| {r['ram_stack_b']:,} | {r['instructions_median']:,.0f}, {r['instructions_max']:,.0f} "
                   f"| {r['implied_us_median_168mhz']:,.0f}, {r['implied_us_max_168mhz']:,.0f} "
                   f"| {r['max_abs_diff_vs_host_c']:.1e}{' (bit-equal)' if r['bit_equal_to_host_c'] else ''} | {met} |")
    return "\n".join(out)


def notes(rows: list[dict]) -> list[str]:
    """The lines under the table: targets, caveat, weights, windows and the commands."""
    nets = [r for r in rows if "pairs" not in r]
    r0 = nets[0] if nets else rows[0]
    tools = "; ".join(r0["toolchain"].values())
    lines = [
        f"Targets (issue 18, for the distilled controller): flash <= {mcu.FLASH_TARGET_B:,} B, static RAM + stack "
        f"<= {mcu.RAM_TARGET_B:,} B, <= {mcu.INSTRUCTIONS_TARGET:,} instructions per decision (the max over the windows).",
        *(f"{r['model']} misses: " + ", ".join(m for ok, m in (
            (r["meets_flash"], f"flash ({r['flash_b']:,} B)"), (r["meets_ram_stack"], f"RAM + stack ({r['ram_stack_b']:,} B)"),
            (r["meets_instructions"], f"instructions ({r['instructions_max']:,.0f})")) if not ok)
          + " (the targets are set for the distilled controller; this model does not fit them)."
          for r in rows if not (r["meets_flash"] and r["meets_ram_stack"] and r["meets_instructions"])),
        "Caveat: QEMU is not cycle-accurate. The counts are guest instructions (SysTick under `-icount shift=0`, "
        f"calibrated in the same run by a `subs`/`bne` loop: {r0['instructions_per_tick']:.4g} instructions per tick); "
        "the implied time assumes one instruction per cycle at 168 MHz, and a Cortex-M4's FP loads, divides, "
        "branches and flash wait states take more.",
        "Flash = text + data of a minimal firmware (startup, the controller, newlib-nano's libm, a main that decides "
        "once; `--gc-sections`); static RAM = its data + bss (the 1-window readings buffer and libm's state "
        "included); peak stack = the deepest stack word a decision wrote (painted stack), max over the windows.",
        f"Weights: {r0['weights']}. Windows: {r0['windows']} follower windows ({r0['neighbours']} neighbour slots) "
        "recorded in two 25 s zigzag flights of the sensor baseline under the realistic radio"
        + "".join(f"; {r['model']}'s under `{r['radio']}` ({r['channels']} channels per reading: each neighbour's "
                  "message and the follower's own state)" for r in rows if r.get("channels", 4) != 4) + ".",
        "Max |diff| vs host C: the QEMU commands against the same C built with the host gcc (`-std=c99 -O2`, "
        "ISO mode, so no FMA contraction on either side); any difference is libm (newlib vs glibc). "
        + "; ".join(f"{r['model']} vs the numpy runner {r['max_abs_diff_vs_numpy']:.1e}" for r in nets) + " [m/s].",
        f"Toolchain: {tools}.",
        "Commands (per model; sources c/ from `i2sl export format=c`, startup, harness and linker script "
        "from i2sl/artefacts/mcu_src/): `" + "`; `".join(r0["build_commands"]) + "`; `"
        + r0["qemu_command"].split(" -kernel ")[0] + " -kernel harness.elf`.",
        *(ekf_note(r) for r in rows if "pairs" in r),
    ]
    return lines


def ekf_note(r: dict) -> str:
    """The line under the table for the EKF's row: what a decision is, its inputs, its checks, its commands."""
    return (f"EKF: the C port `i2sl/estimation/c_src/relative_ekf.c` (float32; {r['weights']}), one decision = one "
            f"`i2sl_ekf_step` over {r['pairs']} pairs and the read-out of each estimate and freshness flag; the expert on "
            f"the estimates is not in the image. Static RAM: the filter's state (4 + 104 B per pair) and one step's "
            f"inputs. Inputs: {r['sequences']} follower sequences of {r['steps']} steps "
            f"({r['dt_s']:g} s), every control step of two 25 s `controller=ekf` zigzags under `{r['radio']}` with "
            f"{r['pairs']} followers (head start included, collisions not stopping them; "
            f"{100 * r['received_fraction']:.0f} % of the exchanges received), each filter from the prior; median over every decision, "
            f"{r['instructions_median_all_received']:,.0f} where all {r['pairs']} exchanges arrived, "
            f"{r['instructions_median_some_lost']:,.0f} where one or more was lost (a lost exchange skips its update). "
            f"MCU vs host C: {r['max_abs_diff_vs_host_c']:.1e} m{' (bit-equal)' if r['bit_equal_to_host_c'] else ''}; "
            f"vs the numpy filter (float64) on the same inputs {r['max_abs_diff_vs_numpy']:.1e} m over the flights "
            f"(freshness flags {'identical' if r['fresh_equal_to_numpy'] else 'different'}). Commands: `"
            + "`; `".join(r["build_commands"]) + "`; the QEMU command above on this harness.elf (`ekf_harness.c`).")


def markdown(rows: list[dict]) -> str:
    """bench/mcu.md: the table and its notes."""
    return "\n".join(["# i2sl onboard controller on the STM32F405 (QEMU netduinoplus2)", "",
                      "Produced by `make mcu` (`i2sl mcu`).", "", table(rows), "", *notes(rows)]) + "\n"


def write(out: str | Path, rows: list[dict]) -> tuple[Path, Path]:
    """``out/mcu.md`` and ``out/mcu.json``, each written to a temporary file and renamed."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = (out / "mcu.md", out / "mcu.json")
    for path, text in zip(paths, (markdown(rows), json.dumps(rows, indent=2) + "\n"), strict=True):
        tmp = path.with_name(f".{path.name}.tmp")
        tmp.write_text(text)
        os.replace(tmp, path)
    return paths
