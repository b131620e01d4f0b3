"""Shared helpers of the reliability tests: the CLI runner, tiny collection sizes, file snapshots."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import pytest
from typer.testing import CliRunner


@pytest.fixture
def cli() -> Callable[..., object]:
    """``cli(*args)``: invoke ``i2sl`` in-process (typer's CliRunner) and return the result."""
    from i2sl.cli.main import app

    runner = CliRunner()

    def invoke(*args: str) -> object:
        return runner.invoke(app, list(args))

    return invoke


@pytest.fixture(scope="session")
def pristine_datasets(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A datasets root holding iteration 1 collected (4 episodes) and aggregated, built once."""
    from i2sl.cli.main import app

    root = tmp_path_factory.mktemp("pristine")
    runner = CliRunner()
    paths = [f"paths.datasets={root / 'datasets'}", f"paths.runs={root / 'runs'}"]
    for args in (["collect", "iteration.episodes=4", "iteration.worlds=2", "experiment.max_duration_s=5",
                  "collect.rrd_episodes=0", *paths], ["aggregate", *paths]):
        res = runner.invoke(app, args)
        assert res.exit_code == 0, res.output
    return root / "datasets"


@pytest.fixture
def copy_datasets(pristine_datasets: Path) -> Callable[[Path], Path]:
    """``copy_datasets(dest)``: a private copy of the pristine datasets root at ``dest``."""

    def copy(dest: Path) -> Path:
        shutil.copytree(pristine_datasets, dest, symlinks=True)
        return dest

    return copy
