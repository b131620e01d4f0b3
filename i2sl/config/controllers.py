"""Every follower controller by name (``controller=``, ``evaluate.controllers``, ...): the registry.

``CONTROLLERS`` maps a name to a :data:`BuildController`, which builds the controller of a run
from its config, its world and the iteration whose model it flies. A builder imports its
controller's module when called (torch only for ``learned``, ONNX Runtime only for ``onnx``).
:func:`register_controller` adds one from user code (a module outside ``i2sl``), so
``controller=<name>`` flies it without a change to the package; ``controller=custom`` with
``controller_target=pkg.module:Class`` is the other plug-in (:mod:`i2sl.control.custom`).

The registry sits on the config floor because a builder reads the whole root config; the schema
checks every controller name against :func:`controller_names`. Adding a controller: its module in
the room it belongs to (a baseline in ``i2sl/control/``), one builder line here
(``docs/code-layout.md``, "How to add").
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from i2sl.artefacts.layout import c_dir, controller_path, il4mrc_path, model_path, onnx_path
from i2sl.contracts.controllers import ReadingsController, TruthController, TruthView
from i2sl.errors import UserError
from i2sl.registry import Registry
from i2sl.sim.spawn import line_spawn

if TYPE_CHECKING:  # the root schema imports this registry for the names: the types only, no cycle
    from i2sl.config.schema import I2SLConfig
    from i2sl.rollout.world import World
    from i2sl.sensors.config import SensorConfig

Controller = TruthController | ReadingsController
BuildController = Callable[["I2SLConfig", "World", int], Controller]  # (config, world, iteration) -> controller


def first_state(cfg: I2SLConfig) -> np.ndarray:
    """(1, N, 3) positions [m] a user's controller or expert is first asked about: the line spawn at
    the take-off altitude (the same every time: no draw)."""
    return line_spawn(1, cfg.swarm, cfg.sim.takeoff_altitude_m)


def _oracle(cfg: I2SLConfig, world: World, iteration: int) -> Controller:
    from i2sl.flocking.controllers import OracleController

    return OracleController(cfg.flocking)


def _inverted(cfg: I2SLConfig, world: World, iteration: int) -> Controller:
    from i2sl.control.inverted import InvertedController

    if cfg.sensor.family == "uwb" and not cfg.sensor.uwb.angles:
        raise UserError(f"controller=inverted turns angles and a range into a position: sensor={cfg.sensor.profile} "
                        "ranges only (sensor.uwb.angles=false); fly controller=ekf or learned")
    return InvertedController(cfg.flocking, world.radio, history=cfg.model.history, dt_s=cfg.sim.control_dt)


def _relative(cfg: I2SLConfig, world: World, relative_filter: str) -> Controller:
    """The expert on each follower's relative filters (``controller=ekf``: Li et al.'s; ``gsf``: the Gaussian sum)."""
    from i2sl.control.ekf import EkfController
    from i2sl.estimation.relative_ekf import ekf_params

    if not cfg.sensor.messages:
        raise UserError(f"controller={relative_filter} needs each neighbour's message and its own state: "
                        f"sensor={cfg.sensor.profile} has sensor.messages=false (fly sensor=uwb_twr)")
    if cfg.sensor.family != "uwb":
        raise UserError(f"controller={relative_filter} fuses two-way ranges: sensor.family={cfg.sensor.family} "
                        "is not a ranging radio")
    u = cfg.sensor.uwb
    return EkfController(cfg.flocking, world.radio, ekf_params(u.range_sigma_m, u.range_bias_m, u.range_bias_per_m),
                         history=cfg.model.history, dt_s=cfg.sim.control_dt, relative_filter=relative_filter)


def _ekf(cfg: I2SLConfig, world: World, iteration: int) -> Controller:
    return _relative(cfg, world, "ekf")


def _gsf(cfg: I2SLConfig, world: World, iteration: int) -> Controller:
    return _relative(cfg, world, "gsf")


def for_radio(names: list[str], sensor: SensorConfig) -> list[str]:
    """The controllers of a comparison (``evaluate.controllers``) that this radio can fly.

    Under a range-only radio (``sensor.uwb.angles=false``) the inverted baseline has no angle to
    invert and is left out; with ``sensor.messages`` Li et al.'s EKF (``ekf``) joins, after the
    oracle, so the learned controller is compared with the method the radio was built for.
    """
    out = list(names)
    if sensor.family == "uwb" and not sensor.uwb.angles:
        out = [n for n in out if n != "inverted"]
    if sensor.messages and "ekf" not in out:
        at = out.index("oracle") + 1 if "oracle" in out else len(out)
        out.insert(at, "ekf")
    return out


def load_learned(cfg: I2SLConfig, iteration: int, followers: int) -> ReadingsController:
    """The learned controller of ``iteration`` from ``cfg.paths.models``, refused where it does not fit.

    A ``paper`` model is tied to its training swarm size; a ``set`` model runs for any size.
    """
    from i2sl.artefacts.fit import refuse_unfit
    from i2sl.policy.controller import load_learned_controller  # torch only when needed

    path = model_path(cfg.paths.models, iteration)
    if not path.is_file():
        raise UserError(f"no model for iteration {iteration}: {path} is missing (run `i2sl train iteration={iteration}`)")
    ctrl = load_learned_controller(path, cfg.flocking.vmax_ms)
    refuse_unfit(path, ctrl.kind, ctrl.followers, ctrl.floor_dbm, followers=followers,
                 floor_dbm=cfg.sensor.sensitivity_dbm, k_strongest=cfg.sensor.k_strongest,
                 trained_messages=ctrl.messages, messages=cfg.sensor.messages,
                 trained_filter=ctrl.relative_filter, relative_filter=flown_filter(cfg))
    return ctrl


def _learned(cfg: I2SLConfig, world: World, iteration: int) -> Controller:
    return load_learned(cfg, iteration, followers=cfg.swarm.followers)


def _il4mrc(cfg: I2SLConfig, world: World, iteration: int) -> Controller:
    from i2sl.control.il4mrc import load_il4mrc_controller

    if cfg.sensor.k_strongest:
        raise UserError(f"sensor.k_strongest={cfg.sensor.k_strongest}: IL4MRC reads one transmitter per agent "
                        "in id order; fly it with sensor.k_strongest=0")
    return load_il4mrc_controller(il4mrc_path(cfg.paths.models, iteration), iteration, world.radio,
                                  followers=cfg.swarm.followers)


def _exported(cfg: I2SLConfig, world: World, iteration: int) -> Controller:
    from i2sl.artefacts.onboard import OnboardController

    return OnboardController.load(controller_path(cfg.paths.models, iteration), **_fit(cfg), name="exported",
                                  hint=f"i2sl export iteration={iteration}")


def _distilled(cfg: I2SLConfig, world: World, iteration: int) -> Controller:
    from i2sl.artefacts.onboard import OnboardController

    return OnboardController.load(controller_path(cfg.paths.models, iteration, small=True), **_fit(cfg),
                                  name="distilled", hint=f"i2sl distill iteration={iteration}")


def _onnx(cfg: I2SLConfig, world: World, iteration: int) -> Controller:
    from i2sl.artefacts.onnx_controller import OnnxController

    return OnnxController.load(onnx_path(cfg.paths.models, iteration), **_fit(cfg),
                               hint=f"i2sl export iteration={iteration} format=onnx")


def _c(cfg: I2SLConfig, world: World, iteration: int) -> Controller:
    from i2sl.artefacts.c_controller import CController

    return CController.load(c_dir(cfg.paths.models, iteration), **_fit(cfg),
                            hint=f"i2sl export iteration={iteration} format=c")


def _fit(cfg: I2SLConfig) -> dict:
    """What an exported runner is checked against (:meth:`i2sl.artefacts.runner.ExportedRunner.load`)."""
    return {"vmax_ms": cfg.flocking.vmax_ms, "followers": cfg.swarm.followers, "floor_dbm": cfg.sensor.sensitivity_dbm,
            "messages": cfg.sensor.messages, "relative_filter": flown_filter(cfg)}


def flown_filter(cfg: I2SLConfig) -> str | None:
    """The relative filter behind this run's reading channels 12..14, None without them."""
    return cfg.sensor.relative_filter if cfg.sensor.relative_ekf else None


def _custom(cfg: I2SLConfig, world: World, iteration: int) -> Controller:
    """The user's class (``controller_target``), built as Class(cfg) and tried once."""
    from i2sl.control.custom import load_custom_controller

    pos = first_state(cfg)
    rng = np.random.default_rng(0)  # the first call's readings: a fixed draw, not the run's generator
    return load_custom_controller(cfg.controller_target, cfg, TruthView(pos=pos, vel=np.zeros_like(pos)),
                                  lambda h: world.receiver(h).push(world.sense(pos, rng), world.link_ids(pos)))


CONTROLLERS: Registry[BuildController] = Registry("controller", "a builder (config, world, iteration) -> controller",
                                                   callable, {
    "oracle": _oracle,  # the flocking expert on true states (flocking.expert)
    "learned": _learned,  # the trained network, models/iter<i>/model.safetensors (torch)
    "inverted": _inverted,  # the sensor-inverted expert (the paper's baseline)
    "ekf": _ekf,  # Li et al.'s range-based relative EKF feeding the expert (sensor.messages)
    "gsf": _gsf,  # the same expert on the Gaussian sum of those EKFs (i2sl.estimation.range_gsf)
    "il4mrc": _il4mrc,  # IL4MRC, models/iter<i>/il4mrc.npz
    "exported": _exported,  # the numpy runner of models/iter<i>/controller.npz (i2sl export)
    "distilled": _distilled,  # the numpy runner of models/iter<i>/controller_small.npz (i2sl distill)
    "onnx": _onnx,  # ONNX Runtime on models/iter<i>/controller.onnx (i2sl export format=onnx)
    "c": _c,  # the host build of models/iter<i>/c/ (i2sl export format=c)
    "custom": _custom,  # the user's class named by controller_target
})
controller_names = CONTROLLERS.names  # the controller choices (the schema's and --help's list)
register_controller = CONTROLLERS.register  # user code: register_controller(name, build), then controller=<name>


def build_controller(cfg: I2SLConfig, world: World, name: str, iteration: int) -> Controller:
    """The controller ``name`` of this run.

    Raises:
        UserError: an unregistered name, or what its builder refuses.
    """
    if name not in CONTROLLERS:
        raise UserError(f"controller={name!r}: unknown controller")
    return CONTROLLERS[name](cfg, world, iteration)
