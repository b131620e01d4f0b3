# Reduced PX4-like multicopter, IRIS-like, physics 200 Hz under 10 Hz velocity setpoints.
physics_hz: 200
control_hz: 10
takeoff: fly
vehicle:
  model: px4
