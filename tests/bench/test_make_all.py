"""`make_all_seconds` is measured in the bench run: a real, tiny `make all` into a temporary dir."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pytest

from i2sl.bench import make_all, suite

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(shutil.which("make") is None or not (Path(sys.executable).parent / "i2sl").is_file(),
                                 reason="needs GNU make and the i2sl console script beside the python")]


def test_a_tiny_make_all_is_timed_and_split_by_command(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("TMPDIR", str(tmp_path))  # where its RUN dir goes (and is removed from)
    monkeypatch.setenv("MAKEFLAGS", "-k --no-such-flag")  # an enclosing make's flags must not leak in
    before = set(Path("runs").glob("*")) if Path("runs").is_dir() else set()
    r = make_all.time_make_all(("ITERATIONS=1",), suite.MAKE_ALL_TINY)
    assert "error" not in r, r["error"] if "error" in r else r
    assert set(r["split_s"]) == {"zigzag", "collect", "aggregate", "train", "evaluate", "report"}
    assert 0 < sum(r["split_s"].values()) < r["wall_s"] and r["overhead_s"] > 0
    assert r["command"].startswith("make -j1 all ITERATIONS=1 OVR=iteration.episodes=4")
    assert not list(tmp_path.glob("i2sl-bench-make-all-*"))  # nothing kept
    assert (set(Path("runs").glob("*")) if Path("runs").is_dir() else set()) == before  # no ledger lines here


def test_a_failing_make_all_is_reported_not_timed() -> None:
    r = make_all.time_make_all(("ITERATIONS=0",))
    assert "wall_s" not in r and "ITERATIONS=0: must be an integer >= 1" in r["error"]
