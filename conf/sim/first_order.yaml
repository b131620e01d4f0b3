# The simpler model: the velocity follows the setpoint with one first-order lag.
defaults:
  - default
  - _self_
vehicle:
  model: first_order
