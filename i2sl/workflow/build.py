"""Build worlds and controllers from a validated config."""

from __future__ import annotations

from i2sl.config.schema import I2SLConfig
from i2sl.control.interface import ReadingsController, TruthController
from i2sl.errors import UserError
from i2sl.flocking.controllers import InvertedReynoldsController, OracleController
from i2sl.physics.select import physics_factory
from i2sl.rollout.world import World


def world_from_config(cfg: I2SLConfig) -> World:
    """The world of an experiment config."""
    return World.build(sim=cfg.sim, swarm=cfg.swarm, flocking=cfg.flocking, sensor=cfg.sensor, leader=cfg.leader,
                       physics=physics_factory(cfg.sim))


def make_controller(cfg: I2SLConfig, world: World, name: str | None = None,
                    iteration: int | None = None) -> TruthController | ReadingsController:
    """The follower controller ``name`` (default ``cfg.controller``).

    ``learned`` loads the model of ``iteration`` (default ``cfg.iteration.index``) from
    ``paths.models``; it refuses a missing model or one trained for another swarm or layout.
    """
    name = name or cfg.controller
    if name == "oracle":
        return OracleController(cfg.flocking)
    if name == "inverted":
        return InvertedReynoldsController(cfg.flocking, world.radio, history=cfg.model.history)
    if name == "learned":
        from i2sl.policy.controller import load_learned_controller  # torch only when needed

        it = cfg.iteration.index if iteration is None else iteration
        return load_learned_controller(cfg, it, followers=cfg.swarm.followers)
    raise UserError(f"controller={name!r}: unknown controller")
