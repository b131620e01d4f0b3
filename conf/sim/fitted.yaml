# The reduced PX4-like model with its velocity gains and lags fitted to RotorPy's IRIS-like rigid
# body (i2sl fidelity, runs/fidelity3: worst rise-time gap 35 % -> 9 % over the x/z steps of 1 and
# 2 m/s and the 90° turn). Everything else as sim=default; the defaults are not changed.
defaults:
  - default
  - _self_
vehicle:
  vel_p_xy: 1.3026  # was 1.8 [1/s]
  vel_p_z: 5.4903  # was 4.0 [1/s]
  tau_attitude_s: 0.0602  # was 0.10 [s]
  tau_thrust_s: 0.0172  # was 0.05 [s]
