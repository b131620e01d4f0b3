"""The measured-data commands as jobs (:mod:`i2sl.workflow.job`): import, radio-fit, radio-check, replay-compare.

``i2sl import`` writes the log its ``--out`` names (with its truth track and ranges beside it,
all or nothing); the other three write into the output directory the runner makes whole or not
at all (``out=`` or ``<paths.runs>/<run id>``).
"""

from __future__ import annotations

import functools
from pathlib import Path

from i2sl.workflow.job import Job, JobContext, Line, Outcome, text


def _import(ctx: JobContext, source: str, src: Path, out: Path, leader: str, ends: str, hold_s: float,
            messages: bool) -> Outcome:
    from i2sl.workflow.measured.imports import run_import

    r = run_import(ctx.cfg, source, src, out, leader=leader, ends=ends, hold_s=hold_s, messages=messages)
    lines = [Line(f"{r['experiment']}: leader {r['leader']}, followers {', '.join(r['followers']) or 'none'}; "
                  f"{r['steps']} steps at {r['rate_hz']:g} Hz ({r['duration_s']:.1f} s); {r['inter_ranges']} "
                  f"inter-robot and {r['anchor_ranges']} anchor ranges; {r['received_share']:.1%} of readings "
                  "received; " + ("angles from motion capture (flagged in the log)" if r["angles"] == "from_truth"
                                  else "range only (angles 0)")
                  + ("; messages and own state from the truth track with the own-state noise (flagged)"
                     if messages else ""), highlight=False),
             Line(f"output: {r['log']} (+ {Path(r['truth']).name}, {Path(r['ranges']).name})")]
    return Outcome(r, lines, inputs=[("experiment", src, None)], outputs=[(Path(f).name, f) for f in r["files"]])


def import_job(source: str, src: Path, out: Path, *, leader: str, ends: str, hold_s: float,
               messages: bool = False) -> Job:
    """``i2sl import SOURCE DIR --out LOG [--messages]`` (under ``sensor=uwb`` unless the overrides choose another)."""
    return Job("import", functools.partial(_import, source=source, src=src, out=out, leader=leader, ends=ends,
                                           hold_s=hold_s, messages=messages), defaults=("sensor=uwb",))


def _radio_fit(ctx: JobContext, log: Path, kind: str, name: str) -> Outcome:
    from i2sl.workflow.measured.fit import run_radio_fit

    r = run_radio_fit(ctx.cfg, log, kind, name, ctx.out)
    f = r["fit"]
    lines = [Line(f"{r['n']} {kind} ranges: bias {f['bias_m']:+.3f} ± {f['bias_m_se']:.3f} m "
                  f"{f['bias_per_m']:+.3f} ± {f['bias_per_m_se']:.3f} m/m x d, sigma {f['sigma_m']:.3f} ± "
                  f"{f['sigma_m_se']:.3f} m, outliers {f['outlier_rate']:.1%}", highlight=False)]
    if r.get("profile"):
        lines.append(Line(f"profile: {r['profile']} (fly it: sensor={r['name']})"))
    lines.append(Line(f"output: {ctx.final}"))
    return Outcome(r, lines, inputs=[("log", log, None)], outputs=[("fit", ctx.final)],
                   metrics={k: v for k, v in f.items() if isinstance(v, int | float)})


def radio_fit_job(log: Path, kind: str, name: str) -> Job:
    """``i2sl radio-fit LOG --kind KIND [--name NAME]``: the fit's report, and conf/sensor/NAME.yaml with a name."""
    return Job("radio-fit", functools.partial(_radio_fit, log=log, kind=kind, name=name), output_dir=True,
               defaults=("sensor=uwb",))


def _radio_check(ctx: JobContext, log: Path, profiles: list[str]) -> Outcome:
    from i2sl.workflow.measured.check import run_radio_check

    r = run_radio_check(ctx.cfg, log, profiles, ctx.out)
    return Outcome(r, [text(r["markdown"]), Line(f"output: {ctx.final}")], inputs=[("log", log, None)],
                   outputs=[("check", ctx.final)])


def radio_check_job(log: Path, profiles: list[str]) -> Job:
    """``i2sl radio-check LOG --profiles A,B``: each profile simulated at the log's true positions."""
    return Job("radio-check", functools.partial(_radio_check, log=log, profiles=profiles), output_dir=True,
               defaults=("sensor=uwb",))


def _replay_compare(ctx: JobContext, log: Path, controllers: list[str], also: str) -> Outcome:
    from i2sl.workflow.measured.compare import run_replay_compare

    r = run_replay_compare(ctx.cfg, log, controllers, ctx.out, also)
    return Outcome(r, [text(r["markdown"]), Line(f"output: {ctx.final}")], inputs=[("log", log, None)],
                   outputs=[("compare", ctx.final)])


def replay_compare_job(log: Path, controllers: list[str], also: str = "") -> Job:
    """``i2sl replay-compare LOG --controllers A,B [--also PROFILE]``; the overrides add the log's swarm size
    (:func:`i2sl.workflow.measured.compare.log_overrides`)."""
    return Job("replay-compare", functools.partial(_replay_compare, log=log, controllers=controllers, also=also),
               output_dir=True)


def names(csv: str) -> list[str]:
    """A comma-separated option as its names (blanks dropped)."""
    return [p.strip() for p in csv.split(",") if p.strip()]
