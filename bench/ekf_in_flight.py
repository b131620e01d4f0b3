"""Li et al.'s relative EKF inside i2sl's flights: `python bench/ekf_in_flight.py [overrides ...]`.

Flies `controller=ekf` under `platform=crazyflie sensor=uwb_twr` (plus any overrides) on the
zigzag with line and random spawns, and prints one markdown row per spawn: the horizontal error of
every follower's estimate of every other agent against the truth, over the pairs the controller
uses (fresh and converged) and over all, at 5, 10 and 20 s after release and over the whole
flight, with the share of pairs in use. 8 worlds per spawn, seed 3; pure numpy.
"""
import sys

import numpy as np

from i2sl.config.compose import load_config
from i2sl.rollout.flight import controller_policy, release_step, run_flights
from i2sl.sim.spawn import spawn
from i2sl.workflow.build import make_controller, world_from_config

WORLDS, SEED = 8, 3


def fly(overrides: list[str]) -> dict:
    cfg = load_config(["platform=crazyflie", "sensor=uwb_twr", "controller=ekf", *overrides])[0]
    world = world_from_config(cfg)
    ctrl = make_controller(cfg, world)
    rng = np.random.default_rng(SEED)
    start = spawn(WORLDS, cfg.swarm, cfg.sim.takeoff_altitude_m, rng)[0]
    lead = cfg.leader.scaled()
    release = release_step(lead, cfg.sim.control_dt)
    rows: list[tuple[int, np.ndarray, np.ndarray, np.ndarray]] = []

    def on_step(rec) -> None:  # noqa: ANN001
        if ctrl.state is None or rec.k < release:
            return
        rel, _, ok = ctrl.estimates()
        true = rec.pos[:, None, :, :] - rec.pos[:, 1:, None, :]  # (E, F, N, 3)
        err = np.linalg.norm(rel[..., :2] - true[..., :2], axis=-1)  # (E, F, N)
        pair = np.ones(err.shape, bool)
        f = err.shape[1]
        pair[:, np.arange(f), np.arange(1, f + 1)] = False
        rows.append((rec.k - release, err, ok & pair & rec.alive[:, None, None], pair & rec.alive[:, None, None]))

    ctrl.reset(WORLDS)
    end = run_flights(world, controller_policy(ctrl), start, rng, history=cfg.model.history,
                      max_duration_s=cfg.experiment.max_duration_s, tail_s=cfg.experiment.tail_s, on_step=on_step)
    dt = cfg.sim.control_dt

    def med(sel: list, use: int) -> str:
        vals = np.concatenate([r[1][r[use]] for r in sel]) if sel else np.zeros(0)
        return f"{np.median(vals):.2f}" if vals.size else "-"

    out = {"bad": int((end.reason != "time").sum())}
    for s in (5, 10, 20):
        at = [r for r in rows if r[0] == round(s / dt)]
        out[f"{s}s"] = f"{med(at, 2)} / {med(at, 3)}"
    out["all"] = f"{med(rows, 2)} / {med(rows, 3)}"
    used = sum(int(r[2].sum()) for r in rows) / max(1, sum(int(r[3].sum()) for r in rows))
    out["used"] = f"{used:.2f}"
    return out


def main() -> None:
    extra = sys.argv[1:]
    print(f"Command: `{' '.join(['python bench/ekf_in_flight.py', *extra])}`")
    print()
    print("| spawn | flights ended early | error at 5 s [m] (used / all) | at 10 s | at 20 s | whole flight | pairs in use |")
    print("|---|---|---|---|---|---|---|")
    for sp in ("line", "random"):
        r = fly([f"swarm.spawn={sp}", *extra])
        print(f"| {sp} | {r['bad']}/{WORLDS} | {r['5s']} | {r['10s']} | {r['20s']} | {r['all']} | {r['used']} |")


if __name__ == "__main__":
    main()
