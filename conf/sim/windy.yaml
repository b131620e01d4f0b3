# PX4-like model with Ornstein-Uhlenbeck gusts (0.5 m/s, 3 s) around a 1 m/s mean wind from the west.
defaults:
  - default
  - _self_
wind:
  enabled: true
  mean_ms: [1.0, 0.0, 0.0]
  sigma_ms: 0.5
  tau_s: 3.0
