"""The Reynolds flocking oracle (paper eq. 1-5), numpy only."""

from i2sl.flocking.config import FlockingConfig
from i2sl.flocking.reynolds import FlockingCommand, flocking_command, migration_term, reynolds_terms

__all__ = ["FlockingCommand", "FlockingConfig", "flocking_command", "migration_term", "reynolds_terms"]
