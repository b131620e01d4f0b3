"""Build worlds and controllers from a validated config."""

from __future__ import annotations

import numpy as np

from i2sl.config.controllers import build_controller, first_state
from i2sl.config.schema import I2SLConfig
from i2sl.contracts.controllers import ReadingsController, TruthController
from i2sl.flocking.experts import check_custom_expert
from i2sl.physics.select import physics_factory
from i2sl.rollout.world import World


def world_from_config(cfg: I2SLConfig) -> World:
    """The world of an experiment config (``flocking.expert=custom``: the user's expert tried once)."""
    if cfg.flocking.expert == "custom":
        pos = first_state(cfg)
        check_custom_expert(cfg.flocking, pos, np.zeros_like(pos))
    return World.build(sim=cfg.sim, swarm=cfg.swarm, flocking=cfg.flocking, sensor=cfg.sensor, leader=cfg.leader.scaled(),
                       physics=physics_factory(cfg.sim), faults=cfg.faults, own_state=cfg.own_state)


def make_controller(cfg: I2SLConfig, world: World, name: str | None = None,
                    iteration: int | None = None) -> TruthController | ReadingsController:
    """The follower controller ``name`` (default ``cfg.controller``), built by its registered builder
    (:data:`i2sl.config.controllers.CONTROLLERS`).

    ``learned`` loads the model of ``iteration`` (default ``cfg.iteration.index``) from
    ``paths.models``; it refuses a missing model or one trained for another swarm or layout.
    ``custom`` imports ``cfg.controller_target`` (:mod:`i2sl.control.custom`).
    """
    return build_controller(cfg, world, name or cfg.controller, cfg.iteration.index if iteration is None else iteration)


def trained_radio(cfg: I2SLConfig, controllers: list[str] | None = None) -> dict | None:
    """:func:`i2sl.artefacts.fit.trained_radio_note` for the model a model-based controller of ``cfg``
    (or of ``controllers``) loads: None when none does, the model is absent (its loader says so) or
    it records no sensor."""
    from dataclasses import asdict
    from pathlib import Path

    from i2sl.artefacts.fit import MODEL_CONTROLLERS, trained_radio_note
    from i2sl.artefacts.layout import model_path

    names = controllers if controllers is not None else [cfg.controller]
    if not any(n in MODEL_CONTROLLERS for n in names):
        return None
    path = Path(model_path(cfg.paths.models, cfg.iteration.index))
    if not path.is_file():
        return None
    from i2sl.policy import checkpoint

    try:
        trained = (checkpoint.read_header(path).get("meta") or {}).get("config", {}).get("sensor")
    except Exception:  # noqa: BLE001 - an unreadable model fails where it is loaded, with its own message
        return None
    return trained_radio_note(path, trained, asdict(cfg.sensor))
