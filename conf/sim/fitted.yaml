# The reduced PX4-like model with its velocity gains and lags fitted to RotorPy's IRIS-like rigid
# body (i2sl fidelity: worst rise-time gap 35 % -> 9 % over the x/z steps of 1 and 2 m/s and the
# 90° turn). These are now the defaults (sim=default); the name is kept for older commands.
defaults:
  - default
  - _self_
