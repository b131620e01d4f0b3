"""The flocking experts pi* (``flocking=``): the paper's Reynolds model and the related work, numpy only."""

from i2sl.flocking.config import EXPERTS, FlockingConfig
from i2sl.flocking.experts import expert_command, expert_of_surroundings
from i2sl.flocking.relative import FlockingCommand, Surroundings, from_truth
from i2sl.flocking.reynolds import flocking_command, migration_term, reynolds_terms

__all__ = ["EXPERTS", "FlockingCommand", "FlockingConfig", "Surroundings", "expert_command",
           "expert_of_surroundings", "flocking_command", "from_truth", "migration_term", "reynolds_terms"]
