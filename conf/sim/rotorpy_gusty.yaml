# RotorPy with its batched Dryden gusts around a 1 m/s mean wind from the west (as sim=windy), one
# gust per world: stationary std 0.5 m/s per axis (RotorPy's intensity is scaled to it), length
# scales of RotorPy's default 2 m altitude (Lx = Ly = 15 m, Lz = 2 m; at V = 1 m/s they vary
# within seconds; at 45 m, 45-190 m scales would make them a near-constant offset over a flight).
defaults:
  - rotorpy
  - _self_
rotorpy:
  gust: true
  gust_mean_ms: [1.0, 0.0, 0.0]
  gust_sigma_ms: 0.5
  gust_altitude_m: 2.0
