"""Commands on measured data: ``i2sl import miluv``, ``i2sl radio-fit``, ``i2sl radio-check``, ``i2sl replay-compare``.

Each parses its arguments and hands a job of :mod:`i2sl.workflow.measured.jobs` to the runner
(:mod:`i2sl.cli.runner`), which composes the config (Hydra overrides, e.g. ``sensor=uwb``),
records the run and prints the job's lines.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from i2sl.cli.common import ShowCfg, config_help, guarded
from i2sl.cli.runner import run_job

Overrides = Annotated[list[str] | None, typer.Argument(help="Hydra overrides key=value, e.g. sensor=uwb")]
Log = Annotated[Path, typer.Argument(help="an imported readings log (.parquet), from `i2sl import`")]
import_app = typer.Typer(help="Import a measured experiment: a readings log, its truth track and its ranges.",
                         no_args_is_help=True)


@import_app.command("miluv", epilog=config_help(["sensor=uwb"]))
def import_miluv(src: Annotated[Path, typer.Argument(help="a MILUV experiment directory (ifo001/, ifo002/, ...)")],
                 out: Annotated[Path, typer.Option("--out", "-o", help="the log to write (.parquet)")],
                 leader: Annotated[str, typer.Option("--leader", help="the robot that leads")] = "ifo001",
                 ends: Annotated[str, typer.Option("--ends", help="who reads a range: both | initiator")] = "both",
                 hold_s: Annotated[float, typer.Option("--hold-s", help="hold a reading up to this long [s]")] = 0.0,
                 messages: Annotated[bool, typer.Option(
                     "--messages", help="add the message and own-state columns: truth + own_state.* noise, flagged")] = False,
                 overrides: Overrides = None, show_cfg: ShowCfg = False) -> None:
    """One MILUV experiment as a readings log (angles from truth, flagged), its truth track and ranges."""
    from i2sl.workflow.measured.jobs import import_job

    run_job(import_job("miluv", src, out, leader=leader, ends=ends, hold_s=hold_s, messages=messages), overrides,
            show_cfg=show_cfg)


def radio_fit(log: Log, kind: Annotated[str, typer.Option("--kind", help="inter (robot-robot) | anchor")] = "inter",
              name: Annotated[str, typer.Option("--name", help="profile to write: conf/sensor/NAME.yaml")] = "",
              overrides: Overrides = None, show_cfg: ShowCfg = False) -> None:
    """Fit the range-error model (bias, sigma, outliers, rate, loss); write conf/sensor/NAME.yaml and a report."""
    from i2sl.workflow.measured.jobs import radio_fit_job

    run_job(radio_fit_job(log, kind, name), overrides, show_cfg=show_cfg)


def radio_check(log: Log, profiles: Annotated[str, typer.Option("--profiles", help="comma-separated sensor profiles")] = "uwb",
                overrides: Overrides = None, show_cfg: ShowCfg = False) -> None:
    """Simulate each profile at the log's true positions; compare with the measured ranges (KS, loss, intervals)."""
    from i2sl.workflow.measured.jobs import names, radio_check_job

    run_job(radio_check_job(log, names(profiles)), overrides, show_cfg=show_cfg)


def replay_compare(log: Log, controllers: Annotated[str, typer.Option("--controllers", help="comma-separated")] = "learned,inverted",
                   also: Annotated[str, typer.Option("--also", help="a third reference: readings simulated under this profile")] = "",
                   overrides: Overrides = None, show_cfg: ShowCfg = False) -> None:
    """Open-loop |command differences| on a real log: against the oracle on truth, and against simulated readings."""
    from i2sl.workflow.measured.compare import log_overrides
    from i2sl.workflow.measured.jobs import names, replay_compare_job

    def go() -> None:
        given = list(overrides or [])
        run_job(replay_compare_job(log, names(controllers), also), [*log_overrides(log, given), *given],
                show_cfg=show_cfg)

    guarded(go)


def register(app: typer.Typer) -> None:
    """Add the measured-data commands to the i2sl app."""
    app.add_typer(import_app, name="import")
    app.command("radio-fit", epilog=config_help(["sensor=uwb"]))(radio_fit)
    app.command("radio-check", epilog=config_help(["sensor=uwb"]))(radio_check)
    app.command("replay-compare", epilog=config_help())(replay_compare)
