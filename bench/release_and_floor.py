"""Where the learned range-only swarm's last bad flights come from, and how low every swarm flies:
`python bench/release_and_floor.py paths.models=RUN/models [overrides ...]`.

Flies the evaluation's cells (zigzag, square, staircase from line and random spawns; the
evaluation's own generator, so the flights of `i2sl evaluate` with the same seed and overrides)
with `controller=learned` (iteration 5 unless `iteration=` is given) and the oracle under
`platform=crazyflie sensor=uwb_twr` plus the overrides, and prints two markdown tables:

1. Per learned flight with a collision (the leader counted): the cell, the flight, the time of
   its first collision after the followers' release, the pair (the one deepest in the collision
   shape then), and how fast each of the two closed on the other in the first second after the
   release (its command along the unit vector to the other, mean over that second [m/s]; > 0:
   towards), next to the oracle's on the same flight (same spawn and noise).
2. Per cell and controller, how low the followers fly: the flights in which a follower comes
   below 0.2 m and below 0.05 m (the world's floor is z = 0: it stops a descent; a follower within
   `sim.floor_contact_m` of it is a floor contact, a bad flight, and `sim.floor_guard_m` keeps the
   followers above it: docs/platform.md, "The floor counted and guarded"), and the median over
   flights of the lowest follower altitude.

Pure numpy; reads no files but the model.
"""
import sys

import numpy as np

from i2sl.config.compose import load_config
from i2sl.rollout.flight import release_step
from i2sl.workflow.evaluation.evaluate import fly_cell

CELLS = [(e, s) for e in ("zigzag", "square", "staircase") for s in ("line", "random")]
LOW_M = (0.2, 0.05)


def closing(log, e: int, a: int, b: int, k0: int, k1: int) -> tuple[float, float]:  # noqa: ANN001
    """Mean command of follower a towards b and of b towards a [m/s] over steps k0..k1 of flight e."""
    rel = log.pos[k0:k1, e, b] - log.pos[k0:k1, e, a]
    u = rel / np.maximum(np.linalg.norm(rel, axis=-1, keepdims=True), 1e-9)
    return (float(np.mean(np.sum(log.cmd[k0:k1, e, a] * u, -1))),
            float(np.mean(np.sum(log.cmd[k0:k1, e, b] * -u, -1))))


def main() -> None:
    extra = sys.argv[1:]
    if not any(a.startswith("iteration=") for a in extra):
        extra = ["iteration=5", *extra]
    cfg = load_config(["platform=crazyflie", "sensor=uwb_twr", "evaluate.record=none", "evaluate.figures=false",
                       *extra])[0]
    dt = cfg.sim.control_dt
    release = release_step(cfg.leader, dt)
    second = int(round(1.0 / dt))
    ell = cfg.sim.ellipsoid
    scale = 1.0 if ell is None else 1.0 / np.array([ell[0], ell[0], ell[1]])  # scaled distance < 1: a collision
    print(f"Command: `{' '.join(['python bench/release_and_floor.py', *sys.argv[1:]])}`")
    hits, floor = [], []
    for exp, spawn in CELLS:
        logs = {name: fly_cell(cfg, exp, spawn, name)[1] for name in ("learned", "oracle")}
        learned, oracle = logs["learned"], logs["oracle"]
        hit = (learned.metrics["colliding_pairs"] > 0) & learned.alive  # (T, E) the leader counted
        for e in np.flatnonzero(hit.any(axis=0)):
            last = int(np.argmax(hit[:, e]))  # the first step with a collision
            d = np.linalg.norm((learned.pos[last, e][:, None] - learned.pos[last, e][None]) * scale, axis=-1)
            np.fill_diagonal(d, np.inf)
            a, b = sorted(np.unravel_index(np.argmin(d), d.shape))  # the pair deepest in the collision shape
            la, lb = closing(learned, e, a, b, release, release + second)
            oa, ob = closing(oracle, e, a, b, release, release + second)
            hits.append(f"| {exp} | {spawn} | {e} | {(last - release) * dt:.1f} | {a}-{b} | "
                        f"{la:+.2f}, {lb:+.2f} | {oa:+.2f}, {ob:+.2f} |")
        for name, log in logs.items():
            z = np.where(log.alive, log.metrics["z_min"], np.inf).min(axis=0)  # (E,) the lowest follower
            low = " | ".join(f"{int((z < m).sum())}/{len(z)}" for m in LOW_M)
            floor.append(f"| {exp} | {spawn} | {name} | {low} | {np.median(z):.2f} |")
    print("\n| experiment | spawn | flight | collision, s after release | pair (0: leader) | learned: each closing on the other, first second [m/s] | oracle, same flight |")
    print("|---|---|---|---|---|---|---|")
    print("\n".join(hits) if hits else "| (no learned flight with a collision) | | | | | | |")
    print("\n| experiment | spawn | controller | flights below 0.2 m | below 0.05 m | median lowest follower altitude [m] |")
    print("|---|---|---|---|---|---|")
    print("\n".join(floor))


if __name__ == "__main__":
    main()
