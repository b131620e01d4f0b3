# The reduced PX4-like model with the nominal PX4 gains and lags it had before the fit to RotorPy
# (its horizontal rise time is 35 % faster than RotorPy's; every result before commit "sim: the
# fitted ... are the default" was flown with it).
defaults:
  - default
  - _self_
vehicle:
  vel_p_xy: 1.8  # PX4 MPC_XY_VEL_P_ACC [1/s]
  vel_p_z: 4.0  # PX4 MPC_Z_VEL_P_ACC [1/s]
  tau_attitude_s: 0.10  # [s]
  tau_thrust_s: 0.05  # [s]
