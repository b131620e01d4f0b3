"""The controller interface between the swarm world and the policies that fly it."""

from i2sl.contracts.controllers import ReadingsController, TruthController, TruthView
from i2sl.contracts.readings import AZ, CHANNELS, EL, RSS, VALID, ReadingWindow

__all__ = ["AZ", "CHANNELS", "EL", "RSS", "VALID", "ReadingWindow", "ReadingsController",
           "TruthController", "TruthView"]
