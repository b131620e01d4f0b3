"""What every command shares: the consoles, progress bars, one-line errors, the config help and printout."""

from __future__ import annotations

import traceback
from collections.abc import Callable
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from i2sl.config.compose import config_groups, expand_sweep, load_config, to_yaml
from i2sl.config.registries import choices_help
from i2sl.errors import UserError

err_console = Console(stderr=True, soft_wrap=True)
console = Console(soft_wrap=True)
STATE: dict[str, bool] = {"debug": False}

EXIT_USER = 2

ShowCfg = Annotated[bool, typer.Option(
    "--cfg", help="print the composed, validated config as YAML and exit (writes nothing)")]


def fail(message: str) -> None:
    """Print one line and exit 2 (user error)."""
    err_console.print(f"[bold red]error:[/] {message}", highlight=False, soft_wrap=True)
    raise typer.Exit(EXIT_USER)


def progress_bar(label: str, total: int | None) -> Progress:
    """A rich progress bar on stderr (quiet when stderr is not a terminal)."""
    return Progress(TextColumn(label), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                    console=err_console, transient=True, disable=not err_console.is_terminal)


def guarded(fn: Callable[[], Any]) -> Any:
    """Run ``fn``; user errors become one line and exit 2, Ctrl-C a clean message and exit 130."""
    try:
        return fn()
    except UserError as exc:
        if STATE["debug"]:
            traceback.print_exc()
        fail(str(exc))
    except KeyboardInterrupt as exc:
        notes = "".join(f"; {n}" for n in getattr(exc, "__notes__", ()))  # e.g. how to resume
        err_console.print(f"interrupted: stopped cleanly; no partial output was kept{notes}",
                          highlight=False, soft_wrap=True)
        raise typer.Exit(130) from None
    except typer.Exit:
        raise
    except Exception:
        if STATE["debug"]:
            raise
        err_console.print("internal error (a bug in i2sl, not in your input); traceback:")
        traceback.print_exc()
        raise typer.Exit(1) from None


def _group_lines(group: str, options: list[str], width: int = 72) -> list[str]:
    """``group=a|b|...`` lines of at most ``width`` characters (a long group goes on as ``group=...`` again,
    so every line fits an 80-column terminal and is still a valid override)."""
    lines, cur = [], []
    for o in options:
        if cur and len(group) + 1 + len("|".join([*cur, o])) > width:
            lines.append(f"{group}=" + "|".join(cur))
            cur = []
        cur.append(o)
    return [*lines, f"{group}=" + "|".join(cur)]


def config_help(defaults: list[str] | None = None) -> str:
    """A command's ``--help`` epilog: every config group and its options, read from conf/ now."""
    lines = [line for g, options, d in config_groups(defaults)
             for line in _group_lines(g, [f"{o}*" if o == d else o for o in options])]
    return ("Config groups (GROUP=OPTION; * marks the default; --cfg prints the result):\n\n" + "\n".join(lines)
            + "\n\nRegistered names (KEY=NAME, from the registries: i2sl.config.registries):\n\n" + choices_help())


def print_config(overrides: list[str] | None, defaults: list[str] | None = None, *, sweep: bool = False) -> None:
    """Print the composed, validated config as YAML (one document per sweep point); write nothing."""

    def go() -> None:
        points = expand_sweep(list(overrides or [])) if sweep else [list(overrides or [])]
        docs = [(ov, to_yaml(load_config(ov, defaults)[1])) for ov in points]  # validate all first
        for ov, text in docs:
            if sweep:
                typer.echo(f"--- # {' '.join(ov)}")
            typer.echo(text, nl=False)

    guarded(go)


def show_table(df: Any, title: str = "") -> None:
    """Print a DataFrame as a rich table."""
    from rich.table import Table

    table = Table(title=title)
    for col in df.columns:
        table.add_column(str(col))
    for row in df.itertuples(index=False):
        table.add_row(*[f"{v:.4g}" if isinstance(v, float) else str(v) for v in row])
    console.print(table)
