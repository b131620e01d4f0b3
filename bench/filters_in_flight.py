"""The relative filters on the same flights: `python bench/filters_in_flight.py [overrides ...]`.

Flies `controller=` (default: the oracle) under `platform=crazyflie sensor=uwb_twr` plus the
overrides, on the evaluation's square cells from line and random spawns (20 seeded flights each,
the evaluation's own generator), then runs every registered relative filter
(`sensor.relative_filter`: Li et al.'s `ekf`, the Gaussian sum `gsf`) over the same logged
12-channel readings, and prints one markdown row per (spawn, filter): the median (and 90th
percentile) horizontal error of every follower's estimate of every other agent at 1, 5, 10, 20
and 40 s after the leader's release, over the flights still going. Pure numpy.
"""
import sys

import numpy as np

from i2sl.config.compose import load_config
from i2sl.contracts.readings import RSS, channel_count
from i2sl.estimation.filters import RELATIVE_FILTERS
from i2sl.rollout.flight import release_step
from i2sl.rollout.perception import with_ekf_channels
from i2sl.sensors.wireless import invert_range_m
from i2sl.workflow.build import world_from_config
from i2sl.workflow.evaluation.evaluate import cell_config, fly_cell

TIMES_S = (1, 5, 10, 20, 40)


def errors(world, log, name: str) -> list[str]:  # noqa: ANN001
    """Median / p90 error [m] at each of TIMES_S of the filter ``name`` replayed over ``log``."""
    r = log.readings[..., :channel_count(True)].astype(np.float64)  # (T, E, F, N, 12)
    rng = invert_range_m(world.radio, r[..., RSS])
    t_n, e_n, f_n, n_n, _ = r.shape
    rel = log.pos[:, :, None, :, :2] - log.pos[:, :, 1:, None, :2]  # (T, E, F, N, 2) p_j - p_i
    other = np.ones((f_n, n_n), bool)
    other[np.arange(f_n), np.arange(1, n_n)] = False
    state, out = None, []
    dt = world.sim.control_dt
    release = release_step(world.leader, dt)
    want = {release + int(round(s / dt)): s for s in TIMES_S}
    got: dict[float, str] = {}
    for k in range(t_n):
        wide, state = with_ekf_channels(r[k], rng[k], world.ekf_params, state, dt, name)
        if k in want:
            alive = log.alive[k]
            err = np.linalg.norm(wide[..., 12:14] - rel[k], axis=-1)[:, other][alive]
            got[want[k]] = f"{np.median(err):.2f} ({np.percentile(err, 90):.2f})" if err.size else "-"
    out = [got.get(s, "-") for s in TIMES_S]
    return out


def main() -> None:
    extra = sys.argv[1:]
    cfg = load_config(["platform=crazyflie", "sensor=uwb_twr", *extra])[0]
    print(f"Command: `{' '.join(['python bench/filters_in_flight.py', *extra])}` (controller={cfg.controller})")
    print()
    print("| spawn | filter | " + " | ".join(f"error at {s} s [m], median (p90)" for s in TIMES_S) + " |")
    print("|---|---|" + "---|" * len(TIMES_S))
    for spawn in ("line", "random"):
        ccfg, log = fly_cell(cfg, "square", spawn, cfg.controller)
        world = world_from_config(cell_config(cfg, "square", spawn))
        for name in RELATIVE_FILTERS:
            print(f"| {spawn} | {name} | " + " | ".join(errors(world, log, name)) + " |")


if __name__ == "__main__":
    main()
