# RotorPy with its batched Dryden gusts (sigma 0.5 m/s per axis, length scales at 45 m) around a
# 1 m/s mean wind from the west (as sim=windy), one gust per world.
defaults:
  - rotorpy
  - _self_
rotorpy:
  gust: true
  gust_mean_ms: [1.0, 0.0, 0.0]
  gust_sigma_ms: 0.5
  gust_altitude_m: 45.0
