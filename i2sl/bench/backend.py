"""Throughput of the physics engines behind the world interface (``sim.engine``), whole control steps.

Unlike :mod:`i2sl.bench.peers` (RotorPy's bare ``BatchedMultirotor.step``), this times
``Physics.step`` as the flight loop calls it: setpoint checks, the PX4-like velocity loop, state
conversion and, for RotorPy, ``substeps`` rigid-body steps per control period. A vehicle-step is
one vehicle advanced by one integration step (RotorPy: ``sim.rotorpy.dt_s``; reduced: 1/physics_hz).

Run: ``OMP_NUM_THREADS=1 python -m i2sl.bench.backend`` (prints JSON).
"""

from __future__ import annotations

import json
import time

import numpy as np


def measure_engine(engine: str, worlds: int, agents: int = 7, control_steps: int = 20, gust: bool = False) -> dict:
    """Vehicle-steps/s of ``Physics.step`` for ``worlds`` x ``agents`` vehicles under moving setpoints."""
    import torch

    from i2sl.physics.select import physics_factory
    from i2sl.sim.config import RotorPyConfig, SimConfig, SwarmConfig
    from i2sl.sim.state import make_params

    torch.set_num_threads(1)
    sim = SimConfig(engine=engine, takeoff="instant", rotorpy=RotorPyConfig(gust=gust))
    params = make_params(sim, SwarmConfig(followers=agents - 1), 1.0)
    ph = physics_factory(sim)(sim, params)
    rng = np.random.default_rng(0)
    pos = rng.uniform(0, 20, (worlds, agents, 3)) + [0.0, 0.0, 45.0]
    state = ph.hover(pos)
    sp = rng.uniform(-1, 1, (worlds, agents, 3))
    state = ph.step(state, sp, rng)  # warm-up (builds the batched vehicle)
    t0, c0 = time.perf_counter(), time.process_time()
    for k in range(control_steps):
        state = ph.step(state, np.roll(sp, k, axis=1), rng)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    substeps = int(round(sim.control_dt / sim.rotorpy.dt_s)) if engine == "rotorpy" else sim.substeps
    vs = worlds * agents * substeps * control_steps / wall
    return {"engine": engine, "gust": gust, "worlds": worlds, "agents": agents, "substeps": substeps,
            "control_steps": control_steps, "wall_s": round(wall, 3), "vehicle_steps_per_s": round(vs),
            # per CPU second of this process: what a loaded shared machine does not distort as much
            "vehicle_steps_per_cpu_s": round(worlds * agents * substeps * control_steps / max(cpu, 1e-9)),
            "real_time_factor": round(control_steps * sim.control_dt / wall, 2)}  # batch sim-s per wall-s


if __name__ == "__main__":
    rows = [measure_engine("rotorpy", e) for e in (1, 5, 20, 64)]
    rows += [measure_engine("rotorpy", 20, gust=True), measure_engine("reduced", 20, control_steps=200)]
    print(json.dumps(rows, indent=2))
