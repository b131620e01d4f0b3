"""The evaluation commands as jobs (:mod:`i2sl.workflow.job`): zigzag, fidelity, evaluate, generalize,
report and specmap. Each writes into the output directory the runner makes whole or not at all."""

from __future__ import annotations

import functools

from i2sl.workflow.job import Job, JobContext, Line, Outcome, text, warning


def _zigzag(ctx: JobContext) -> Outcome:
    from i2sl.workflow.evaluation.flights import run_flights_command

    cfg = ctx.cfg
    with ctx.progress(f"{cfg.experiment.name} x{cfg.experiment.flights}", "fly", None) as tick:
        m = run_flights_command(cfg, ctx.config_yaml, ctx.out, on_progress=lambda k: tick(completed=k + 1))
    lines = [*warning(m.get("trained_radio")),  # a model trained under another radio
             Line(f"{cfg.experiment.name}: {m['flights']} flight(s), controller {m['controller']}: collisions "
                  f"{m['collisions']}, separations {m['separations']}, d_min {m['d_min']:.2f} m, d_max "
                  f"{m['d_max']:.2f} m, mean leader distance {m['mean_leader_distance_m']:.2f} m")]
    if "failed_collisions" in m:
        closest = "no flight reached the fault" if m["failed_d_min"] is None else f"{m['failed_d_min']:.2f} m"
        lines.append(Line(f"failed follower (faults.{cfg.faults.kind} at {cfg.faults.time_s:g} s): collisions with it "
                          f"{m['failed_collisions']}, closest approach {closest}"))
    lines.append(Line(f"output: {ctx.final}"))
    return Outcome(m, lines, outputs=[("flights", ctx.final)],
                   metrics={k: v for k, v in m.items() if k != "per_flight"})


def _fidelity(ctx: JobContext) -> Outcome:
    from i2sl.workflow.evaluation.fidelity import run_fidelity

    (ctx.out / "config.yaml").write_text(ctx.config_yaml)
    s = run_fidelity(ctx.cfg, ctx.out, on_progress=lambda what: ctx.echo(f"flying {what}"))
    lines = [Line((ctx.out / "fidelity.md").read_text(), markup=False)]
    if "fitted_vehicle" in s:
        lines.append(Line(f"fitted reduced model (rise gap {s['rise_gap']:.0%} -> {s['fitted_rise_gap']:.0%}): "
                          f"{s['fitted_vehicle']}"))
    lines.append(Line(f"output: {ctx.final}"))
    fitted = {"fitted_rise_gap": s["fitted_rise_gap"]} if "fitted_rise_gap" in s else {}
    return Outcome(s, lines, outputs=[("fidelity", ctx.final)], metrics={"rise_gap": s["rise_gap"], **fitted})


def _transfer_sims(ctx: JobContext) -> dict:
    from i2sl.config.compose import transfer_sims

    return transfer_sims(ctx.cfg, ctx.overrides)  # an unknown sim option fails before anything is written


def _evaluate(ctx: JobContext, cells_via: object = None) -> Outcome:
    from i2sl.config.compose import sim_choice
    from i2sl.workflow.evaluation.evaluate import flown_controllers, run_evaluate

    cfg, transfer, ev = ctx.cfg, ctx.prepared, ctx.cfg.evaluate
    if ev.reference_only:
        transfer = {}
    cells = len(ev.experiments) * (len(ev.spawns) * len(flown_controllers(cfg))
                                   + len(transfer) * len(ev.transfer_spawns))
    with ctx.progress(f"evaluate iteration {cfg.iteration.index}", "cells", cells) as tick:
        r = run_evaluate(cfg, ctx.config_yaml, ctx.out, on_progress=lambda _: tick(), shown_as=ctx.final,
                         sim_name=sim_choice(ctx.overrides), transfer=transfer, cells_via=cells_via)  # type: ignore[arg-type]
    return Outcome(r, [*warning(r.get("trained_radio")), text((ctx.out / "summary.md").read_text()),
                       Line(f"output: {ctx.final}")],
                   outputs=[("evaluation", ctx.final)], values={"cells": r["cells"]},
                   metrics={"learned_meets_bar_all_cells": r["learned_meets_bar_all_cells"], "flights": r["flights"]})


def evaluate_job(cells_via: object = None) -> Job:
    """``i2sl evaluate``; ``cells_via`` flies the cells elsewhere (one launcher job per cell)."""
    return Job("evaluate", functools.partial(_evaluate, cells_via=cells_via), output_dir=True, prepare=_transfer_sims)


def _generalize(ctx: JobContext) -> Outcome:
    from i2sl.workflow.evaluation.generalize import run_generalize

    cfg = ctx.cfg
    total = len(cfg.generalize.selected()) * len(cfg.generalize.controllers)
    with ctx.progress(f"generalize iteration {cfg.iteration.index}", "cells", total) as tick:
        r = run_generalize(cfg, ctx.overrides, ctx.config_yaml, ctx.out, on_progress=lambda _: tick())
    return Outcome(r, [text((ctx.out / "generalize.md").read_text()), Line(f"output: {ctx.final}")],
                   outputs=[("generalize", ctx.final)], values={"cells": r["cells"]})


def _report(ctx: JobContext) -> Outcome:
    from i2sl.workflow.evaluation.report import run_report

    r = run_report(ctx.cfg, ctx.out)
    return Outcome(r, [text((ctx.out / "report.md").read_text()), Line(f"output: {ctx.final / 'report.md'}")],
                   outputs=[("report", ctx.final)], metrics={"final_meets_bar": r["final_meets_bar"]})


def _specmap(ctx: JobContext) -> Outcome:
    from i2sl.workflow.evaluation.specmap import run_specmap

    cfg, sm = ctx.cfg, ctx.cfg.specmap
    cells = len(sm.controllers) * len(sm.range_sigmas) * len(sm.aoa_sigmas_deg)
    with ctx.progress(f"specmap iteration {cfg.iteration.index}", "cells", cells) as tick:
        r = run_specmap(cfg, ctx.config_yaml, ctx.out, on_progress=lambda _: tick())
    return Outcome(r, [text((ctx.out / "report.md").read_text()), Line(f"output: {ctx.final / 'report.md'}")],
                   outputs=[("specmap", ctx.final)], metrics={"flights": r["flights"], "wall_s": r["wall_s"]})


ZIGZAG = Job("zigzag", _zigzag, output_dir=True)
FIDELITY = Job("fidelity", _fidelity, output_dir=True)
EVALUATE = evaluate_job()
GENERALIZE = Job("generalize", _generalize, output_dir=True)
REPORT = Job("report", _report, output_dir=True, always_overwrite=True)
SPECMAP = Job("specmap", _specmap, output_dir=True)


def review_lines(r: dict, out: object) -> list[Line]:
    """What ``i2sl review`` prints: the flight, each controller's re-flown metrics, how to open it."""
    lines = [Line(f"{r['flight']} (seed {r['seed']}, iteration {r['iteration']}): {r['why']}", highlight=False)]
    for name, m in r["controllers"].items():
        same = "as in metrics.parquet" if m["reproduced"] else "DIFFERS from metrics.parquet (code or model changed?)"
        lines.append(Line(f"  {name:9s} d_min {m['d_min']:.3f} m, d_max {m['d_max']:.3f} m, collisions "
                          f"{m['collisions']:.0f}, separations {m['separations']:.0f}, ends {m['end_reason']} ({same})",
                          highlight=False))
    return [*lines, Line(f"open: rerun {out}   (in a browser: rerun --web-viewer {out})", highlight=False),
            Line(f"output: {out}")]
