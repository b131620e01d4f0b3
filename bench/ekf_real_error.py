"""The EKF's relative positions on a real log: `python bench/ekf_real_error.py runs/real/c3m.parquet [LOG ...]`.

Each LOG is an `i2sl import miluv ... --messages sensor=uwb_twr` log (docs/real.md). Its readings go
step by step through `controller=ekf` (platform=crazyflie, sensor=uwb_twr, as `i2sl replay` feeds
them), and each follower's estimate of every other agent's relative position is compared with the
motion-capture truth (body centres, horizontal): median and 95th percentile of the error over the
(step, follower, agent) pairs whose estimate the controller uses (fresh and converged,
`EkfController.estimates`). The same on readings simulated under sensor=uwb_twr at the same true
positions (one draw, seed 1: every exchange at the profile's rate) separates the real ranging's
sparsity from the filter. Li et al. 2020 (arXiv 2003.05853) report < 0.2 m with dense ranging.
"""
import sys
from pathlib import Path

import numpy as np

from i2sl.config.compose import load_config
from i2sl.data.readings_log import read_log
from i2sl.workflow.build import make_controller, world_from_config
from i2sl.workflow.measured.check import simulate
from i2sl.workflow.measured.tables import read_truth


def errors(readings: np.ndarray, pos: np.ndarray, followers: int) -> tuple[np.ndarray, np.ndarray]:
    """(T, L) horizontal error [m] of each (follower, other agent) estimate and (T, L) used; readings (T, 1, F, N, 12)."""
    cfg, _ = load_config(["platform=crazyflie", "sensor=uwb_twr", "controller=ekf", f"swarm.followers={followers}"])
    world = world_from_config(cfg)
    ekf = make_controller(cfg, world)
    buffer = world.receiver(ekf.history)
    ekf.reset(1)
    other = ~np.eye(followers, followers + 1, 1, dtype=bool)  # (F, N): not the follower itself
    err, used = [], []
    for k in range(len(readings)):  # a loop over the steps: the filters run in time
        ekf.observe(buffer.push(readings[k]))
        rel, _, ok = ekf.estimates()  # (1, F, N, 3), (1, F, N)
        true = pos[k][None, :, :] - pos[k][1:, None, :]  # (F, N, 3) p_j - p_i
        err.append(np.linalg.norm((rel[0] - true)[..., :2], axis=-1)[other])
        used.append(ok[0][other])
    return np.array(err), np.array(used)


LATE_STEP = 200  # 20 s at 10 Hz: the filters' start left out


def stats(e: np.ndarray) -> str:
    return f"{np.median(e):.2f} | {np.percentile(e, 95):.2f}" if e.size else "- | -"


def row(name: str, readings: np.ndarray, pos: np.ndarray, followers: int) -> str:
    err, used = errors(readings, pos, followers)
    got = readings[:, 0, ..., 3][:, ~np.eye(followers, followers + 1, 1, dtype=bool)] > 0.5
    late = err[LATE_STEP:][used[LATE_STEP:]]
    return f"| {name} | {got.mean():.3f} | {used.mean():.3f} | {stats(err[used])} | {stats(late)} |"


logs = [Path(a) for a in sys.argv[1:]] or [Path("runs/real/c3m.parquet")]
print("| readings | received share | estimate used share | median error [m] | p95 error [m] | median after 20 s [m] | "
      "p95 after 20 s [m] |")
print("|---|---|---|---|---|---|---|")
for path in logs:
    log = read_log(path)
    if not log.messages:
        print(f"error: {path}: no message columns (import it with --messages sensor=uwb_twr)", file=sys.stderr)
        sys.exit(2)
    truth = read_truth(path)
    cfg, _ = load_config(["platform=crazyflie", "sensor=uwb_twr", f"swarm.followers={log.followers}"])
    print(row(f"{path.name} (real)", log.readings(cfg.sensor.sensitivity_dbm)[:, None], truth.pos, log.followers))
    sim = simulate(cfg, truth, np.random.default_rng(1), 1)  # (T, 1, F, N, 12)
    print(row(f"{path.name} positions, sensor=uwb_twr simulated", sim, truth.pos, log.followers))
