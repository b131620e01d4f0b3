"""Throughput of two peer simulators, measured in this process on this machine.

* VMAS 1.5.2, ``flocking`` scenario (torch, CPU): ``measure_vmas``.
* RotorPy 3.0.0, ``BatchedMultirotor`` (torch, CPU, rk4, ``cmd_vel``): ``measure_rotorpy``.

Only the simulator's step call is timed (``env.step`` / ``BatchedMultirotor.step``);
building actions happens outside the timed region. vmas, rotorpy and torch are imported
inside the functions so that this module imports without them.

Torch threads: both functions run torch with ONE intra-op thread by default
(``threads=1``) and restore the caller's setting afterwards. On this project's 2-core
machines torch's default (2 threads) is no faster on a quiet machine and collapses by
10-25x as soon as any other process wants a core (OpenMP workers spin and wait for each
other), so one thread gives numbers that are repeatable and compare like for like with
a single-threaded numpy world. Pass ``threads=None`` to keep torch's own setting.

Install the peers with ``pip install -e '.[bench]'``. RotorPy's batched vehicle also
needs ``torchdiffeq`` and ``roma`` (its ``rotorpy[batched]`` extra).
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.metadata
import json
import math
import time
from collections.abc import Iterator

_INSTALL_HINT = "pip install -e '.[bench]'"

# Modules each peer needs before it can run at all.
_REQUIREMENTS: dict[str, tuple[str, ...]] = {
    "vmas": ("torch", "vmas"),
    "rotorpy": ("torch", "rotorpy", "torchdiffeq", "roma"),
}


def _importable(module: str) -> bool:
    try:
        importlib.import_module(module)
    except Exception:  # missing, or installed but broken: either way unusable
        return False
    return True


def _missing(peer: str) -> list[str]:
    return [m for m in _REQUIREMENTS[peer] if not _importable(m)]


def available() -> dict[str, bool]:
    """Which peers import here, e.g. ``{"vmas": True, "rotorpy": False}``.

    Really imports them (and torch), so the first call takes a second or two.
    """
    return {peer: not _missing(peer) for peer in _REQUIREMENTS}


def _require(peer: str) -> None:
    missing = _missing(peer)
    if not missing:
        return
    if peer in missing:
        raise RuntimeError(f"{peer} is not installed: {_INSTALL_HINT}")
    hint = _INSTALL_HINT
    if peer == "rotorpy":
        hint += (
            " (RotorPy's batched vehicle needs its extra: pip install 'rotorpy[batched]==3.0.0')"
        )
    raise RuntimeError(f"{peer} needs {', '.join(missing)}, which is not installed: {hint}")


def _version(dist: str) -> str:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def _check_sizes(**sizes: int) -> None:
    for name, value in sizes.items():
        if name == "warmup":
            if value < 0:
                raise ValueError(f"{name} must be >= 0, got {value}")
        elif value < 1:
            raise ValueError(f"{name} must be >= 1, got {value}")


@contextlib.contextmanager
def _torch_threads(threads: int | None) -> Iterator[None]:
    """Run with ``torch.set_num_threads(threads)``, restoring the old count afterwards.

    ``None`` leaves torch's own setting alone (one thread per core by default).
    """
    import torch

    before = torch.get_num_threads()
    if threads is not None:
        torch.set_num_threads(threads)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def measure_vmas(
    envs: int = 256,
    agents: int = 7,
    steps: int = 200,
    warmup: int = 20,
    *,
    threads: int | None = 1,
) -> dict:
    """Steps/s of VMAS's ``flocking`` scenario, ``envs`` parallel worlds of ``agents`` agents.

    Actions are uniform random in each agent's action range, drawn outside the timed
    region; only ``env.step`` is timed. ``threads`` is torch's intra-op thread count
    during the run (``None``: leave torch's setting); see the module docstring.
    """
    _check_sizes(envs=envs, agents=agents, steps=steps, warmup=warmup)
    if threads is not None:
        _check_sizes(threads=threads)
    _require("vmas")
    with _torch_threads(threads):
        return _measure_vmas(envs, agents, steps, warmup)


def _measure_vmas(envs: int, agents: int, steps: int, warmup: int) -> dict:
    import torch
    import vmas

    env = vmas.make_env(
        "flocking",
        num_envs=envs,
        device="cpu",
        continuous_actions=True,
        seed=0,
        n_agents=agents,
    )
    env.reset()
    dt = float(env.world.dt)

    def actions() -> list:
        return [env.get_random_action(agent) for agent in env.agents]

    elapsed = 0.0
    with torch.no_grad():
        for _ in range(warmup):
            env.step(actions())
        for _ in range(steps):
            acts = actions()
            t0 = time.perf_counter()
            env.step(acts)
            elapsed += time.perf_counter() - t0

    env_steps_per_s = steps * envs / elapsed
    return {
        "peer": "vmas",
        "version": _version("vmas"),
        "envs": envs,
        "agents": agents,
        "env_steps_per_s": env_steps_per_s,
        "agent_steps_per_s": env_steps_per_s * agents,
        "dt_s": dt,
        "realtime_factor": env_steps_per_s * dt,
        "steps": steps,
        "torch_threads": torch.get_num_threads(),
    }


def measure_rotorpy(
    vehicles: int = 1792,
    steps: int = 200,
    warmup: int = 10,
    *,
    threads: int | None = 1,
) -> dict:
    """Vehicle-steps/s of RotorPy's ``BatchedMultirotor`` (crazyflie, rk4, dt 0.01 s).

    Every vehicle starts hovering at its own spot and gets a random world-frame velocity
    command (``cmd_vel``), redrawn outside the timed region; only ``step`` is timed.
    ``realtime_factor_per_7quad_world`` is simulated seconds per wall second for one
    world of 7 quadrotors, comparable with i2sl's 7-agent worlds. ``threads`` as for
    :func:`measure_vmas`.
    """
    _check_sizes(vehicles=vehicles, steps=steps, warmup=warmup)
    if threads is not None:
        _check_sizes(threads=threads)
    _require("rotorpy")
    with _torch_threads(threads):
        return _measure_rotorpy(vehicles, steps, warmup)


def _measure_rotorpy(vehicles: int, steps: int, warmup: int) -> dict:
    import torch
    from rotorpy.vehicles.crazyflie_params import quad_params
    from rotorpy.vehicles.multirotor import BatchedMultirotor, BatchedMultirotorParams

    dt = 0.01
    device = torch.device("cpu")
    gen = torch.Generator().manual_seed(0)

    params = BatchedMultirotorParams([quad_params] * vehicles, vehicles, device)
    hover = math.sqrt(quad_params["mass"] * params.g / (4 * quad_params["k_eta"]))
    state = {
        "x": torch.rand(vehicles, 3, generator=gen, dtype=torch.double) * 10.0,
        "v": torch.zeros(vehicles, 3, dtype=torch.double),
        "q": torch.tensor([0.0, 0.0, 0.0, 1.0], dtype=torch.double).repeat(vehicles, 1),
        "w": torch.zeros(vehicles, 3, dtype=torch.double),
        "wind": torch.zeros(vehicles, 3, dtype=torch.double),
        "rotor_speeds": torch.full((vehicles, 4), hover, dtype=torch.double),
    }
    sim = BatchedMultirotor(
        params,
        vehicles,
        state,
        device,
        control_abstraction="cmd_vel",
        aero=True,
        integrator="rk4",
    )

    def control() -> dict:
        return {"cmd_v": (torch.rand(vehicles, 3, generator=gen, dtype=torch.double) - 0.5)}

    elapsed = 0.0
    with torch.no_grad():
        for _ in range(warmup):
            state = sim.step(state, control(), dt)
        for _ in range(steps):
            ctrl = control()
            t0 = time.perf_counter()
            state = sim.step(state, ctrl, dt)
            elapsed += time.perf_counter() - t0

    if not bool(torch.isfinite(state["x"]).all()):
        raise RuntimeError("rotorpy produced non-finite states; the measurement is not valid")

    vehicle_steps_per_s = steps * vehicles / elapsed
    return {
        "peer": "rotorpy",
        "version": _version("rotorpy"),
        "vehicles": vehicles,
        "vehicle_steps_per_s": vehicle_steps_per_s,
        "dt_s": dt,
        "realtime_factor_per_7quad_world": vehicle_steps_per_s * dt / 7,
        "steps": steps,
        "torch_threads": torch.get_num_threads(),
    }


if __name__ == "__main__":
    print(json.dumps({"vmas": measure_vmas(), "rotorpy": measure_rotorpy()}, indent=2))
