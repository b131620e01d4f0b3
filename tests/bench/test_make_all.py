"""`make_all_seconds` is measured in the bench run: a real `make all` into a temporary dir.

``time_make_all`` runs real make on a Makefile whose ``all`` is two real, tiny ``i2sl`` commands
(its timing, the split by command from the ledger, the clean environment and the clean-up), and
the checkout's own ``make all`` is checked as a dry run: it reaches every step of the chain with
the bench's I2SL, RUN and OVR. The chain itself runs for real in tests/workflow/test_make_graph.py.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from i2sl.bench import make_all, suite

I2SL = Path(sys.executable).parent / "i2sl"
pytestmark = [pytest.mark.skipif(shutil.which("make") is None or not I2SL.is_file(),
                                 reason="needs GNU make and the i2sl console script beside the python")]

# Two oracle zigzags of one short flight each: the command the split sums over; fails on MAKEFLAGS
# of an enclosing make (the bench must drop them, as a user's shell would not have them).
TWO_ZIGZAGS = """\
all:
\t@case "$$MAKEFLAGS" in *no-such-flag*) echo "leaked MAKEFLAGS: $$MAKEFLAGS"; exit 3;; esac
\t@test -z "$$OMP_NUM_THREADS" || { echo "leaked OMP_NUM_THREADS=$$OMP_NUM_THREADS"; exit 3; }
\t$(I2SL) zigzag experiment.flights=1 experiment.max_duration_s=3 experiment.record=false \\
\t\texperiment.figures=false out=$(RUN)/a $(OVR)
\t$(I2SL) zigzag experiment.flights=1 experiment.max_duration_s=3 experiment.record=false \\
\t\texperiment.figures=false out=$(RUN)/b $(OVR)
"""


def test_make_all_is_timed_and_split_by_command(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    repo = tmp_path / "repo"
    repo.mkdir()
    (repo / "Makefile").write_text(TWO_ZIGZAGS)
    monkeypatch.setenv("TMPDIR", str(tmp_path))  # where its RUN dir goes (and is removed from)
    monkeypatch.setenv("MAKEFLAGS", "-k --no-such-flag")  # an enclosing make's flags must not leak in
    monkeypatch.setenv("OMP_NUM_THREADS", "7")
    before = set(Path("runs").glob("*")) if Path("runs").is_dir() else set()
    r = make_all.time_make_all(("ITERATIONS=1",), ("seed=3",), repo=repo)
    assert "error" not in r, r["error"] if "error" in r else r
    assert set(r["split_s"]) == {"zigzag"}  # both runs, summed
    assert 0 < r["split_s"]["zigzag"] < r["wall_s"] and r["overhead_s"] == pytest.approx(
        r["wall_s"] - r["split_s"]["zigzag"]) and r["overhead_s"] > 0
    assert r["command"] == "make -j1 all ITERATIONS=1 OVR=seed=3"
    assert not list(tmp_path.glob("i2sl-bench-make-all-*"))  # nothing kept
    assert (set(Path("runs").glob("*")) if Path("runs").is_dir() else set()) == before  # no ledger lines here


def test_the_checkouts_make_all_reaches_every_step_with_the_bench_settings(tmp_path: Path) -> None:
    run, ledger = tmp_path / "chain", tmp_path / "runs"
    argv = ["make", "--no-print-directory", "-C", str(make_all.REPO), "-n", "all", f"I2SL={I2SL}", f"RUN={run}",
            "ITERATIONS=1", f"OVR={' '.join([*suite.MAKE_ALL_TINY, f'paths.runs={ledger}'])}"]
    env = {k: v for k, v in __import__("os").environ.items() if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL")}
    dry = subprocess.run(argv, env=env, capture_output=True, text=True, check=True, timeout=120).stdout
    steps = [ln.split()[1] for ln in dry.splitlines() if ln.startswith(str(I2SL))]
    # the reference cells' evaluation (no model) first among the evaluations, then iteration 1's
    assert steps == ["zigzag", "collect", "aggregate", "train", "evaluate", "evaluate", "report"], dry
    assert [("reference_only=true" in ln) for ln in dry.splitlines() if ln.startswith(f"{I2SL} evaluate")] \
        == [True, False]
    assert all(f"paths.runs={ledger}" in ln and f"paths.datasets={run}/datasets" in ln
               for ln in dry.splitlines() if ln.startswith(str(I2SL)))


def test_a_failing_make_all_is_reported_not_timed() -> None:
    r = make_all.time_make_all(("ITERATIONS=0",))
    assert "wall_s" not in r and "ITERATIONS=0: must be an integer >= 1" in r["error"]
