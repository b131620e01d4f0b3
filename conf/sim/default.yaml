# Reduced PX4-like multicopter, IRIS-like, physics 200 Hz under 10 Hz velocity setpoints; gains and
# lags fitted to RotorPy (sim=px4_v1: the earlier nominal PX4 values).
physics_hz: 200
control_hz: 10
takeoff: fly
vehicle:
  model: px4
