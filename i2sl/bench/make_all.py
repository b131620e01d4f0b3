"""``make_all_seconds``: the wall time of a ``make all`` from scratch, measured in the bench run.

The checkout's ``make all`` runs in a subprocess into a fresh temporary ``RUN`` directory with a
ledger of its own (``OVR=paths.runs=...``), on the venv the bench runs from (``I2SL=`` its console
script), with a clean environment: no ``MAKEFLAGS`` of an enclosing make and no
``OMP_NUM_THREADS``, as a user's shell would start it. The directory is removed afterwards. Its
ledger gives the split of the wall time by command; ``overhead_s`` is the rest (process start-up,
imports, make itself).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]  # the checkout whose Makefile is timed
_DROP_ENV = ("MAKEFLAGS", "MFLAGS", "MAKELEVEL", "OMP_NUM_THREADS")


def time_make_all(args: Sequence[str] = (), ovr: Sequence[str] = (), *, jobs: int = 1,
                  repo: str | Path | None = None) -> dict:
    """Run ``make -j<jobs> all`` into a temporary directory and time it.

    Args:
        args: extra make arguments, e.g. ``("ITERATIONS=1",)``.
        ovr: Hydra overrides for every command of the chain (``OVR=``), e.g. tiny sizes.
        jobs: make's ``-j``.
        repo: the checkout holding the Makefile (default: the one this code runs from).

    Returns:
        ``{"command", "jobs", "wall_s", "split_s": {command: seconds}, "overhead_s"}``, or
        ``{"command", "error"}`` when make is missing, there is no Makefile, or ``make all`` failed.
    """
    repo = Path(repo or REPO)
    i2sl = Path(sys.executable).parent / "i2sl"
    shown = " ".join(["make", f"-j{jobs}", "all", *args] + ([f"OVR={' '.join(ovr)}"] if ovr else []))
    if shutil.which("make") is None or not (repo / "Makefile").is_file() or not i2sl.is_file():
        return {"command": shown, "error": f"needs make, {repo / 'Makefile'} and {i2sl}"}
    env = {k: v for k, v in os.environ.items() if k not in _DROP_ENV}
    tmp = Path(tempfile.mkdtemp(prefix="i2sl-bench-make-all-"))
    try:
        ledger = tmp / "runs"
        argv = ["make", "--no-print-directory", "-C", str(repo), f"-j{jobs}", "all", f"I2SL={i2sl}",
                f"RUN={tmp / 'chain'}", *args, f"OVR={' '.join([*ovr, f'paths.runs={ledger}'])}"]
        with open(tmp / "make.log", "w") as log:
            t0 = time.perf_counter()
            rc = subprocess.run(argv, env=env, stdout=log, stderr=subprocess.STDOUT, check=False).returncode
            wall = time.perf_counter() - t0
        if rc != 0:
            tail = (tmp / "make.log").read_text(errors="replace").strip().splitlines()[-3:]
            return {"command": shown, "error": f"make all failed (exit {rc}): " + " / ".join(tail)}
        split = _split(ledger)
        return {"command": shown, "jobs": jobs, "wall_s": wall, "split_s": split,
                "overhead_s": wall - sum(split.values()) if jobs == 1 else None}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _split(ledger: Path) -> dict[str, float]:
    """Seconds per command (summed over iterations) from the run ledger of the timed ``make all``."""
    from i2sl.ledger.runs import list_runs

    df = list_runs(ledger)
    if df.empty:
        return {}
    return {str(k): float(v) for k, v in df.groupby("command", sort=False)["wall_s"].sum().items()}
