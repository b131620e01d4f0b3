"""The contracts every floor shares, on the lowest floor: nothing here imports the rest of i2sl.

- :mod:`i2sl.contracts.readings`: the layout of a wireless reading (RSS, azimuth, elevation,
  valid) and of a follower's reading window, which the sensors write and the controllers read;
- :mod:`i2sl.contracts.controllers`: the two controller interfaces (``TruthController`` for the
  experts, ``ReadingsController`` for sensor-only controllers) that the experts, the learned and
  exported controllers and the flight loop all use.
"""
