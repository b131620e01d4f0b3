"""The make graph of the iteration chain (workflows/iterations.mk), driven by real `make` runs.

A tiny two-iteration chain runs into a temporary directory with a copy of ``conf/`` (so touching
an iteration file never touches the checkout's). The module fixture starts ``make -j2 all``, kills
the whole make process group with SIGKILL while iteration 2 trains, and runs ``make -j2 all``
again; the tests read the run ledger (one record per command) and the stamps it left.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
I2SL = Path(sys.executable).parent / "i2sl"  # the console script of the venv running the tests
TINY = ["iteration.episodes=4", "iteration.worlds=4", "experiment.max_duration_s=6", "collect.rrd_episodes=0",
        "experiment.record=false", "experiment.figures=false", "trainer.max_epochs=2", "model.hidden=16",
        "trainer.threads=1", "evaluate.flights=1", "evaluate.experiments=[zigzag]", "evaluate.spawns=[random]",
        "evaluate.rrd=false", "evaluate.figures=false"]
STEPS = ("collect", "aggregate", "train", "evaluate")

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(shutil.which("make") is None or not I2SL.is_file(),
                                 reason="needs GNU make and the i2sl console script beside the python")]


class Chain:
    """One temporary chain: its directories and a way to run make on it."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.run = root / "chain"
        self.conf = root / "conf"
        self.ledger = root / "ledger"
        shutil.copytree(REPO / "conf", self.conf)

    def argv(self, *args: str, ovr: list[str] | None = None) -> list[str]:
        ovr = [*TINY, f"paths.runs={self.ledger}"] if ovr is None else ovr
        return ["make", "--no-print-directory", "-C", str(REPO), "-f", "workflows/iterations.mk",
                f"I2SL={I2SL}", f"RUN={self.run}", f"CONF={self.conf}", "ITERATIONS=2", f"OVR={' '.join(ovr)}",
                "EVAL_JOBS=1",  # one cell at a time: two worker processes would only cost their start-up here
                *args]

    @staticmethod
    def env() -> dict[str, str]:
        # a clean make: not a sub-make of `make test` (its MAKEFLAGS name a jobserver we do not hold)
        return {k: v for k, v in os.environ.items() if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL")}

    def make(self, *args: str, ovr: list[str] | None = None, check: bool = True) -> subprocess.CompletedProcess:
        res = subprocess.run(self.argv(*args, ovr=ovr), env=self.env(), capture_output=True, text=True,
                             timeout=600, check=False)
        if check and res.returncode != 0:
            pytest.fail(f"make {' '.join(args)} failed ({res.returncode}):\n{res.stdout[-3000:]}\n{res.stderr[-3000:]}")
        return res

    def records(self) -> list[dict]:
        """Every run record of the ledger (finished or killed), oldest first."""
        out = []
        for p in self.ledger.glob("*.json"):
            try:
                out.append(json.loads(p.read_text()))
            except (OSError, json.JSONDecodeError):
                continue  # an id reserved this instant, not yet written
        return sorted(out, key=lambda r: (r["started_at"] or "", r["id"]))

    def runs_of(self, command: str, iteration: int | None = None, records: list[dict] | None = None) -> list[dict]:
        return [r for r in (self.records() if records is None else records) if r["command"] == command
                and (iteration is None or r["config"]["iteration"]["index"] == iteration)]

    def stamps(self) -> dict[str, int]:
        """Stamp file -> mtime [ns]."""
        return {str(p.relative_to(self.run)): p.stat().st_mtime_ns for p in self.run.rglob("*.done")}


def _wait_and_kill(proc: subprocess.Popen, chain: Chain, timeout_s: float = 400.0) -> dict:
    """SIGKILL make's process group once iteration 2's training is running; the killed record."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        running = [r for r in chain.runs_of("train", 2) if r["status"] == "running"]
        if running:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=60)
            return running[0]
        if proc.poll() is not None:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    out, err = proc.communicate(timeout=60)
    pytest.fail(f"iteration 2 never started training (make exit {proc.returncode}):\n{out[-3000:]}\n{err[-3000:]}")


@pytest.fixture(scope="module")
def killed_and_rerun(tmp_path_factory: pytest.TempPathFactory) -> dict:
    chain = Chain(tmp_path_factory.mktemp("make-graph"))
    proc = subprocess.Popen(chain.argv("-j2", "all"), env=chain.env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    killed = _wait_and_kill(proc, chain)
    before = {"stamps": chain.stamps(), "records": chain.records()}
    rerun = chain.make("-j2", "all")
    return {"chain": chain, "killed": killed, "before": before, "rerun": rerun}


def test_a_kill_in_iteration_2_then_a_rerun_collects_iteration_1_once(killed_and_rerun: dict) -> None:
    chain, before = killed_and_rerun["chain"], killed_and_rerun["before"]
    # the kill hit iteration 2 mid-way: its data was collected, its model and evaluation were not
    assert {"iter1/collect.done", "iter1/train.done", "iter2/collect.done"} <= set(before["stamps"])
    assert "iter2/train.done" not in before["stamps"] and "report.done" not in before["stamps"]
    records = chain.records()
    assert [r["status"] for r in chain.runs_of("collect", 1, records)] == ["ok"]
    assert [r["status"] for r in chain.runs_of("collect", 2, records)] == ["ok"]  # finished before the kill
    trains = chain.runs_of("train", 2, records)
    assert [r["id"] for r in trains][0] == killed_and_rerun["killed"]["id"]
    assert [r["status"] for r in trains] == ["running", "ok"]  # killed outright, then trained again
    for step in STEPS[:3]:
        assert len(chain.runs_of(step, 1, records)) == 1, step
    after = chain.stamps()
    for name, mtime in before["stamps"].items():
        if name.startswith("iter1/") or name == "iter2/collect.done":
            assert after[name] == mtime, f"{name} was rebuilt"
    assert {f"iter{i}/{s}.done" for i in (1, 2) for s in STEPS} | {"zigzag.done", "reference.done", "report.done"} \
        <= set(after)
    # every stamp holds the output its command printed
    assert (chain.run / "iter2" / "evaluate.done").read_text().strip() == str(chain.run / "eval-iter2")
    assert (chain.run / "eval-iter2" / "summary.json").is_file()
    assert Path((chain.run / "iter2" / "train.done").read_text().strip()).is_file()
    assert (chain.run / "report" / "report.md").is_file()
    # two i2sl processes at a time (-j2) appended whole index lines, one per finished run
    lines = [json.loads(s) for s in (chain.ledger / "index.jsonl").read_text().splitlines()]
    assert sorted(x["id"] for x in lines) == sorted(r["id"] for r in records if r["status"] != "running")


def test_a_second_make_all_is_a_no_op_and_a_touched_iteration_reruns_from_there(killed_and_rerun: dict) -> None:
    chain = killed_and_rerun["chain"]
    n = len(chain.records())
    assert chain.make("-q", "all", check=False).returncode == 0  # make itself: everything up to date
    res = chain.make("all")
    assert "i2sl" not in res.stdout and len(chain.records()) == n

    stamps = chain.stamps()
    os.utime(chain.conf / "iteration" / "2.yaml")
    assert chain.make("-q", "all", check=False).returncode == 1
    chain.make("-j2", "all")
    new = chain.records()[n:]
    assert sorted(r["command"] for r in new) == sorted([*STEPS, "report"])
    assert all(r["config"]["iteration"]["index"] == 2 for r in new if r["command"] in STEPS)
    after = chain.stamps()
    for name, mtime in stamps.items():
        assert (after[name] == mtime) == (name.startswith("iter1/") or name in ("zigzag.done", "reference.done")), name

    # another ITERATIONS only re-makes the report; another OVR re-makes everything (dry runs)
    dry = chain.make("-n", "all", "ITERATIONS=1").stdout
    assert "i2sl report report.iterations=1" in dry and "i2sl collect" not in dry and "i2sl train" not in dry
    dry = chain.make("-n", "all", ovr=[*TINY, f"paths.runs={chain.ledger}", "evaluate.flights=2"]).stdout
    assert "i2sl collect --resume iteration=1" in dry and "i2sl zigzag" in dry


def test_bad_iterations_is_one_line_and_exit_2(tmp_path: Path) -> None:
    chain = Chain(tmp_path)
    res = chain.make("all", "ITERATIONS=zero", check=False)
    assert res.returncode == 2
    assert "ITERATIONS=zero: must be an integer >= 1" in res.stderr
    assert not chain.run.exists() and not chain.ledger.exists()


def test_make_specmap_maps_the_last_model_and_the_next_report_shows_it(killed_and_rerun: dict) -> None:
    chain = killed_and_rerun["chain"]
    # a tiny grid in the chain's own conf copy: conf/specmap is no chain step, so nothing else re-runs
    (chain.conf / "specmap" / "default.yaml").write_text(
        "range_sigmas: [5.0, 40.0]\naoa_sigmas_deg: [1.0]\nflights: 1\nexperiment: zigzag\nspawn: line\n"
        "controllers: [learned, inverted]\nfigures: true\n")
    chain.make("-t", "all")  # the dry runs above rewrote the params files: declare the chain up to date again
    assert chain.make("-q", "all", check=False).returncode == 0
    n = len(chain.records())
    chain.make("specmap")
    assert [r["command"] for r in chain.records()[n:]] == ["specmap"]
    assert chain.runs_of("specmap")[0]["config"]["iteration"]["index"] == 2  # the last iteration's model
    assert (chain.run / "specmap.done").read_text().strip() == str(chain.run / "specmap" / "report.md")
    assert (chain.run / "specmap" / "heatmap_learned.png").is_file()
    chain.make("all")  # the report is older than the map: it is made again, and shows it
    assert [r["command"] for r in chain.records()[n:]] == ["specmap", "report"]
    assert "## Sensor-spec map" in (chain.run / "report" / "report.md").read_text()
    assert (chain.run / "report" / "heatmap_inverted.png").is_file()


def test_every_training_is_listed_before_any_evaluation(tmp_path: Path) -> None:
    # make -j2 starts the ready target listed first: a freed slot goes to the next collection (the
    # critical path), not to an earlier evaluation; the last evaluation leads the others
    chain = Chain(tmp_path)
    # the reference cells (no model) come before every evaluation, which then finds them cached
    dry = chain.make("-n", "all", "ITERATIONS=3").stdout
    steps = [(c, i, "reference" if "reference_only=true" in rest else "")
             for c, i, rest in re.findall(r"i2sl (train|evaluate) iteration=(\d)(.*)", dry)]
    assert steps == [("train", "1", ""), ("train", "2", ""), ("train", "3", ""), ("evaluate", "1", "reference"),
                     ("evaluate", "3", ""), ("evaluate", "1", ""), ("evaluate", "2", "")]
