"""The i2sl command line: thin Typer commands over i2sl.workflow (one library call each)."""

from __future__ import annotations

from typing import Annotated

import typer

from i2sl.cli.common import STATE, console, out_dir, progress_bar, run_command

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="I2SL: learn a wireless-sensor-only swarm follower controller by iterative imitation.")

Overrides = Annotated[list[str] | None, typer.Argument(help="Hydra overrides key=value, e.g. seed=3 sensor=realistic")]


@app.callback()
def _root(debug: Annotated[bool, typer.Option("--debug", help="show tracebacks")] = False) -> None:
    STATE["debug"] = debug


@app.command()
def zigzag(overrides: Overrides = None) -> None:
    """Fly seeded flights of an experiment (zigzag by default; experiment=square|waypoints|random)."""
    from i2sl.workflow.artifacts import atomic_dir
    from i2sl.workflow.flights import run_flights_command

    def body(cfg, config_yaml, run):  # noqa: ANN001, ANN202
        final = out_dir(cfg, run)
        with atomic_dir(final) as tmp, progress_bar(f"{cfg.experiment.name} x{cfg.experiment.flights}", None) as bar:
            task = bar.add_task("fly", total=None)
            metrics = run_flights_command(cfg, config_yaml, tmp, on_progress=lambda k: bar.update(task, completed=k + 1))
        run.add_output("flights", str(final))
        run.log_metrics({k: v for k, v in metrics.items() if k != "per_flight"})
        console.print(f"{cfg.experiment.name}: {metrics['flights']} flight(s), controller {metrics['controller']}: "
                      f"collisions {metrics['collisions']}, separations {metrics['separations']}, "
                      f"d_min {metrics['d_min']:.2f} m, d_max {metrics['d_max']:.2f} m, "
                      f"mean leader distance {metrics['mean_leader_distance_m']:.2f} m")
        console.print(f"output: {final}")
        return metrics

    run_command("zigzag", overrides, body)


def main() -> None:
    """Console-script entry point."""
    app()


if __name__ == "__main__":
    main()
