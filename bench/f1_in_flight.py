"""The learned migration head (F1) against the expert's in the learner's own flights:
`python bench/f1_in_flight.py LABEL=MODELS_DIR:ITERATION ... [-- overrides ...]`
(a model trained with ``sensor.relative_ekf`` flies with it).

Flies each model (`controller=learned`) under `platform=crazyflie sensor=uwb_twr` plus the
overrides on the zigzag from random spawns (8 worlds, seed 3), and prints one markdown row per
model and stretch of flight: the median and 10th percentile of the cosine between the learned F1
and the expert's F1 on the true positions (v_mig + v_sep,L of reynolds_safe), the median length of
each, and the median distance to the leader. A short chase (|learned| < |expert|) loses the
leader a little every step. Pure numpy plus the model's torch forward.
"""
import sys
from pathlib import Path

import numpy as np

from i2sl.artefacts.layout import model_path
from i2sl.config.compose import load_config
from i2sl.policy.checkpoint import read_header
from i2sl.policy.controller import LearnedController
from i2sl.rollout.flight import controller_policy, run_flights
from i2sl.sim.spawn import spawn
from i2sl.workflow.build import make_controller, world_from_config

WORLDS, SEED = 8, 3
STRETCHES_S = ((5, 15), (15, 40), (40, 80), (80, 140))  # after the start [s]


def fly(models: str, iteration: str, overrides: list[str]) -> list[str]:
    cfg = load_config(["platform=crazyflie", "sensor=uwb_twr", "controller=learned", "swarm.spawn=random",
                       f"paths.models={models}", f"iteration={iteration}", *overrides])[0]
    world = world_from_config(cfg)
    ctrl = make_controller(cfg, world)
    assert isinstance(ctrl, LearnedController)
    last: dict = {}
    heads = ctrl.heads

    def spy(window):  # noqa: ANN001, ANN202 - the learned heads, kept for the step's record
        mig, rey = heads(window)
        last["mig"] = mig.numpy().reshape(WORLDS, -1, 3).copy()
        return mig, rey

    ctrl.heads = spy
    p = cfg.flocking.reynolds_safe
    rows: list[tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []

    def on_step(rec) -> None:  # noqa: ANN001
        if "mig" not in last:
            return
        to_l = rec.pos[:, :1] - rec.pos[:, 1:]  # (E, F, 3) p_L - p_i
        d2 = (to_l ** 2).sum(-1, keepdims=True)
        want = (p.k_mig * to_l / np.sqrt(d2) - p.k_sep_leader * to_l / d2)[..., :2]
        got = last["mig"][..., :2]
        alive = np.broadcast_to(rec.alive[:, None], got.shape[:2])
        cos = (got * want).sum(-1) / (np.linalg.norm(got, axis=-1) * np.linalg.norm(want, axis=-1) + 1e-12)
        rows.append((rec.k * cfg.sim.control_dt, cos[alive], np.linalg.norm(got, axis=-1)[alive],
                     np.linalg.norm(want, axis=-1)[alive], np.sqrt(d2[..., 0])[alive]))

    rng = np.random.default_rng(SEED)
    start = spawn(WORLDS, cfg.swarm, cfg.sim.takeoff_altitude_m, rng)[0]
    run_flights(world, controller_policy(ctrl), start, rng, history=cfg.model.history,
                max_duration_s=cfg.experiment.max_duration_s, tail_s=cfg.experiment.tail_s, on_step=on_step)
    out = []
    for lo, hi in STRETCHES_S:
        sel = [r for r in rows if lo <= r[0] < hi]
        if not sel:
            continue
        cos, got, want, dist = (np.concatenate([r[i] for r in sel]) for i in range(1, 5))
        out.append(f"{lo}-{hi} s | {np.median(cos):.2f} | {np.percentile(cos, 10):.2f} | {np.median(got):.3f} | "
                   f"{np.median(want):.3f} | {np.median(dist):.2f}")
    return out


def main() -> None:
    args = sys.argv[1:]
    split = args.index("--") if "--" in args else len(args)
    models, overrides = args[:split], args[split + 1:]
    print(f"Command: `{' '.join(['python bench/f1_in_flight.py', *args])}`")
    print()
    print("| model | stretch | cos median | cos p10 | learned F1 [m/s] | expert F1 [m/s] | leader distance [m] |")
    print("|---|---|---|---|---|---|---|")
    for item in models:
        label, _, where = item.partition("=")
        path, _, iteration = where.rpartition(":")
        layout = read_header(model_path(Path(path), int(iteration)))["layout"]
        ekf = ["sensor.relative_ekf=true"] if layout.get("ekf") else []  # the channels the model was trained on
        for row in fly(path, iteration, [*ekf, *overrides]):
            print(f"| {label} | {row} |")


if __name__ == "__main__":
    main()
