"""The bench results as one markdown table (printed by ``i2sl bench``, saved as ``results.md``)."""

from __future__ import annotations

from pathlib import Path

PROFILE_FILE = "profile.md"  # the collection loop's cProfile before/after, kept beside the results


def _n(x: float | None, unit: str = "") -> str:
    """A number with thousands separators and about three significant digits ("not measured" for None)."""
    if x is None:
        return "not measured"
    if abs(x) >= 100:
        s = f"{x:,.0f}"
    elif abs(x) >= 10:
        s = f"{x:.1f}"
    else:
        s = f"{x:.3g}"
    return f"{s}{unit}"


def _ratio(a: float | None, b: float | None) -> str:
    return f"{a / b:.2f}x" if a is not None and b else "-"


def _peer_at(rows: list, key: str, value: int) -> dict | None:
    return next((r for r in rows if r and r.get(key) == value), None)


def table(res: dict) -> str:
    """The single table: one row per measurement, with the peer measured in the same run."""
    rows = res["rows"]
    out = ["| measurement | setting | result | peer, same run | ours / peer |", "|---|---|---|---|---|"]

    def add(what: str, setting: str, result: str, peer: str = "-", ratio: str = "-") -> None:
        out.append(f"| {what} | {setting} | {result} | {peer} | {ratio} |")

    for r in rows["world_7"]:
        e = r["worlds"]
        v = _peer_at(rows["vmas"], "envs", e)
        rp = _peer_at(rows["rotorpy"], "vehicles", 7 * e)
        peer, ratio = [], []
        if v and "realtime_factor" in v:
            peer.append(f"VMAS {_n(v['realtime_factor'], 'x')}")
            ratio.append(f"VMAS {_ratio(r['realtime_factor'], v['realtime_factor'])}")
        if rp and "realtime_factor_per_7quad_world" in rp:
            peer.append(f"RotorPy {_n(rp['realtime_factor_per_7quad_world'], 'x')} ({rp['vehicles']} veh.)")
            ratio.append(f"RotorPy {_ratio(r['realtime_factor'], rp['realtime_factor_per_7quad_world'])}")
        add("world, 7 agents", f"E={e}, {r['steps']} steps", f"{_n(r['realtime_factor'], 'x')} real time, "
            f"{_n(r['agent_steps_per_s'])} agent-steps/s", "; ".join(peer) or "-", "; ".join(ratio) or "-")
    for r in rows["world_big"] + rows["world_dense"]:
        cut = f"k={r['max_neighbours']} nearest" if r["max_neighbours"] else "all pairs (no cut-off)"
        add(f"world, {r['agents']} agents", f"E={r['worlds']}, {cut}",
            f"{_n(r['agent_steps_per_s'])} agent-steps/s ({_n(r['realtime_factor'], 'x')} real time)")
    e_best = res["collect_best_worlds"]
    v = _peer_at(rows["vmas"], "envs", e_best)
    rp = _peer_at(rows["rotorpy"], "vehicles", 7 * e_best)
    for r in rows["collect_1"]:
        peer = ratio = "-"
        if r["worlds"] == e_best:
            if v and "realtime_factor" in v:
                peer, ratio = f"VMAS {_n(v['realtime_factor'], 'x')}", f"VMAS {_ratio(r['realtime_factor'], v['realtime_factor'])}"
            if rp and "realtime_factor_per_7quad_world" in rp:
                peer += f"; RotorPy {_n(rp['realtime_factor_per_7quad_world'], 'x')}"
                ratio += f"; RotorPy {_ratio(r['realtime_factor'], rp['realtime_factor_per_7quad_world'])}"
        best = " (best E)" if r["worlds"] == e_best else ""
        add("collection loop, iteration 1 (expert)", f"E={r['worlds']}, {r['episodes']} episodes{best}",
            f"{_n(r['realtime_factor'], 'x')} real time ({_n(r['flight_hours'], ' h')} in {_n(r['wall_s'], ' s')}), "
            f"peak {_n(r['peak_rss_mb'], ' MB')}", peer, ratio)
    for r in rows["collect_2"]:
        add("collection loop, iteration 2 (learner in the loop)", f"E={r['worlds']}, {r['episodes']} episodes, "
            f"learner flew {r['learner_share']:.0%}", f"{_n(r['realtime_factor'], 'x')} real time, peak "
            f"{_n(r['peak_rss_mb'], ' MB')}")
    for r in rows["paper_budget"]:
        add("paper budget: 24 h of 7-quad flight", f"E={r['worlds']}, {r['episodes']} episodes, shards=jobs="
            f"{r['jobs']}", f"{_n(r['seconds_per_24h'], ' s')} per 24 h ({_n(r['flight_hours'], ' h')} in "
            f"{_n(r['wall_s'], ' s')}), peak {_n(r['peak_rss_mb'], ' MB')}")
    for r in rows["inference"]:
        add(f"learner inference ({r['model']} model)", f"{r['followers']:,} followers batched",
            f"{_n(r['decisions_per_s'])} decisions/s; one follower {_n(r['latency_follower_ms'], ' ms')}, "
            f"one world (6) {_n(r['latency_world_ms'], ' ms')}")
    for r in rows.get("onboard", []):
        add(f"onboard numpy runner ({r['model']}: {r['hidden']} x {r['layers']})",
            f"{r['parameters']:,} parameters, {r['flops_per_decision']:,} FLOPs/decision, batch {r['batch']:,}",
            f"{_n(r['decisions_per_s_2'])} decisions/s on 2 threads ({_n(r['decisions_per_s_1'])} on 1; per CPU-s "
            f"{_n(r['decisions_per_cpu_s_1'])}); one decision {_n(r['latency_us_median'], ' µs')} median wall, "
            f"{_n(r['latency_us_cpu'], ' µs')} CPU")
        if "onnx_decisions_per_s_1" in r:
            add(f"onboard ONNX Runtime ({r['model']}: {r['hidden']} x {r['layers']})",
                f"format=onnx, {r['onnx_bytes']:,} bytes, batch {r['batch']:,}, 1 thread",
                f"{_n(r['onnx_decisions_per_s_1'])} decisions/s; one decision {_n(r['onnx_latency_us_median'], ' µs')} "
                f"median wall; max |ONNX - numpy| {r['onnx_max_abs_diff_vs_numpy']:.1e} m/s")
        if "c_decisions_per_s_1" in r:
            add(f"onboard C on the host ({r['model']}: {r['hidden']} x {r['layers']})",
                f"format=c, gcc -O2, ctypes, {r['c_library_bytes']:,} B library, batch {r['batch']:,}, 1 thread",
                f"{_n(r['c_decisions_per_s_1'])} decisions/s; one decision {_n(r['c_latency_us_median'], ' µs')} "
                f"median wall (ctypes call included); max |C - numpy| {r['c_max_abs_diff_vs_numpy']:.1e} m/s")
    for r in rows.get("mcu", []):  # i2sl.bench.mcu: the C export on the STM32F405 under QEMU
        if "flash_b" not in r:
            add("onboard C on the STM32F405 (QEMU netduinoplus2)", "`make mcu`",
                f"not measured: {r.get('skipped') or r.get('error')}")
            continue
        what = (f"{r['model']}: {r['hidden']} x {r['layers']}" if "pairs" not in r
                else f"Li et al.'s relative EKF, {r['pairs']} pairs, the expert not included")
        add(f"onboard C on the STM32F405 ({what})",
            f"QEMU netduinoplus2 -icount, {r['windows']} recorded {'steps' if 'pairs' in r else 'windows'}, "
            f"{r['neighbours']} neighbours",
            f"flash {r['flash_b']:,} B, static RAM {r['static_ram_b']:,} B + peak stack {r['peak_stack_b']:,} B; "
            f"{r['instructions_median']:,.0f} instructions/decision median ({r['instructions_max']:,.0f} max, "
            f"~{r['implied_us_median_168mhz']:,.0f} µs at 168 MHz if 1 per cycle: QEMU is not cycle-accurate); "
            f"max |MCU - host C| {r['max_abs_diff_vs_host_c']:.1e} {'m' if 'pairs' in r else 'm/s'}")
    for r in rows["training"]:
        add(f"training F1+F2 ({r['model']} model)", f"batch {r['batch_size']}, {r['train_rows']:,} windows, 1 epoch",
            f"{_n(r['samples_per_s'])} samples/s"
            + (f" ({_n(r['samples_per_cpu_s'])} per CPU-s)" if "samples_per_cpu_s" in r else ""))
    for r in rows.get("env_7", []):  # i2sl.bench.envs: the PettingZoo environment's batched core vs VMAS
        v = r.get("vmas") or {}
        peer = ratio = "-"
        if "env_steps_per_s" in v:
            peer = f"VMAS flocking {_n(v['env_steps_per_s'])} env-steps/s, {_n(v['agent_steps_per_s'])} agent-steps/s"
            ratio = _ratio(r["env_steps_per_s"], v["env_steps_per_s"])
        elif v.get("error"):
            peer = f"VMAS not measured: {v['error']}"
        add("env step (`i2sl.env.BatchedSwarmEnv`), 7 agents", f"E={r['envs']}, random actions, {r['steps']} steps, "
            f"H={r['history']} windows + rewards", f"{_n(r['env_steps_per_s'])} env-steps/s, "
            f"{_n(r['agent_steps_per_s'])} agent-steps/s", peer, ratio)
    for r in rows.get("rotorpy_eval", []):  # i2sl.bench.backend: the transfer cells' physics
        add(f"RotorPy evaluation (`sim={'rotorpy_gusty' if r['gust'] else 'rotorpy'}`), 7 agents",
            f"E={r['worlds']} ({r['worlds'] * r['agents']} vehicles), Physics.step, {r['substeps']} RK4 steps/control step",
            f"{_n(r['vehicle_steps_per_s'])} vehicle-steps/s ({_n(r.get('vehicle_steps_per_cpu_s'))} per CPU-s; "
            f"{_n(r['real_time_factor'])}x real time per batch)")
    for r in rows.get("make_all", []):  # timed in this run (i2sl.bench.make_all)
        if "wall_s" not in r:
            add("`make all` from scratch", f"`{r['command']}`", f"not measured: {r.get('error')}")
            continue
        split = ", ".join(f"{k} {_n(v, ' s')}" for k, v in r["split_s"].items())
        over = f", start-up and make {_n(r['overhead_s'], ' s')}" if r.get("overhead_s") is not None else ""
        add("`make all` from scratch", f"`{r['command']}`, fresh RUN dir, bootstrapped venv",
            f"{_n(r['wall_s'], ' s')} ({split}{over})")
    return "\n".join(out)


# (key, target, higher is better, what limits it when missed)
TARGETS = (
    ("collect_realtime_factor_7", 3000.0, True, "parquet encoding (the data layer's zstd + dictionary on float "
     "columns) on the second core; the simulation alone is in the world rows"),
    ("vmas_ratio", 4.5, True, "parquet encoding: the collection loop waits for its writer; the world alone is ~10x VMAS"),
    ("paper_budget_seconds", 30.0, False, "parquet encoding, and the other jobs sharing the 2 cores"),
    ("peak_rss_mb_paper", 2000.0, False, ""),
    ("inference_decisions_per_s", 1e6, True, "compute: ~0.24 MFLOP per decision (set model, 5 neighbours) "
     "on one fp32 thread; needs a smaller or quantised net, or more cores"),
    ("onboard_distilled_decisions_per_s_2cores", 1e6, True, "the other jobs sharing the 2 cores (see the "
     "per-CPU-second rate in the onboard row)"),
    ("onboard_distilled_latency_us", 50.0, False, "numpy's per-call overhead (~25 calls per decision)"),
    ("train_samples_per_s_bs32", 150e3, True, "per-optimiser-step overhead at batch 32 (i2sl.policy.train)"),
    ("train_samples_per_s_chain", 100e3, True, "compute: the set model's matmuls and SiLU on one fp32 thread "
     "(the set-up and validation pass are in the row)"),
    ("make_all_seconds", 180.0, False, "the critical path: iteration 1's training, then each evaluation "
     "(it runs beside the next iteration's training under -j2); see the split in the make-all row"),
)


def targets(res: dict) -> str:
    """Issue 5's targets against this run's numbers."""
    out = ["| target | this run | met |", "|---|---|---|"]
    for key, goal, up, why in TARGETS:
        v = res.get(key)
        sign = ">=" if up else "<="
        met = "not measured" if v is None else ("yes" if (v >= goal if up else v <= goal) else f"no: {why}")
        out.append(f"| `{key}` {sign} {_n(goal)} | {_n(v)} | {met} |")
    return "\n".join(out)


def markdown(res: dict, profile_dir: Path | None = None) -> str:
    """results.md: the table, the headline keys, the machine, and the loop's profiles if saved."""
    m = res["machine"]
    lines = [
        "# i2sl benchmark" + (" (quick smoke run: sizes too small to mean anything)" if res["quick"] else ""),
        "",
        f"Machine: {m['cores']} cores, {m['cpu']}; Python {m['python']}, numpy {m['numpy']}, torch {m['torch']}, "
        f"pyarrow {m['pyarrow']}; {m['date']}; 1-min load average at the start {m['load_avg_1min_at_start']:.2f}.",
        f"Every throughput row is the best of {res['repeats']} repeats (the machine is shared: other jobs only "
        "slow a run down), except the scanned collection rows other than the best E, the iteration-2 row and "
        "the 24 h budget rows: one run each. Torch runs with 1 thread (ours and peers). "
        "Produced by `make bench` (`i2sl bench`).",
        "",
        table(res),
        "",
        "Headline keys (results.json): " + ", ".join(
            f"`{k}` = {_n(res[k])}"
            for k in ("collect_realtime_factor_7", "vmas_ratio", "rotorpy_ratio", "paper_budget_seconds",
                      "peak_rss_mb_paper", "inference_decisions_per_s", "train_samples_per_s_bs32",
                      "train_samples_per_s_chain", "make_all_seconds", "agent_steps_per_s_n1000")) + f" (paper budget with {res['paper_budget_setting']}).",
        "",
        targets(res),
        "",
        "Real time factor = simulated swarm-seconds per wall-second (E worlds x simulated time / wall time). "
        "World rows fly the collection world (random pilot, instant take-off, no head start) with the oracle "
        "through the flight loop: physics 200 Hz, control 10 Hz, sensing, oracle and metrics, nothing written. Collection rows are "
        "`run_collect` in a fresh process (world, expert labels, parquet) with its peak RSS. VMAS: `flocking`, "
        "7 agents, same E; RotorPy: `BatchedMultirotor` with 7 x E vehicles (per 7-quad world).",
    ]
    prof = (profile_dir or Path("bench")) / PROFILE_FILE
    if prof.is_file():
        lines += ["", prof.read_text().rstrip()]
    return "\n".join(lines) + "\n"
