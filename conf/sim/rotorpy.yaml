# Rigid-body reference: RotorPy 3.0 (all E x N vehicles in one BatchedMultirotor), IRIS-like,
# 100 Hz RK4 under 10 Hz velocity setpoints tracked by a PX4-like velocity PI; aero on, motor
# noise 0. Flights start hovering at altitude (the climb is not what is compared).
defaults:
  - default
  - _self_
engine: rotorpy
takeoff: instant
rotorpy:
  vehicle: iris
  dt_s: 0.01
  integrator: rk4
  aero: true
  motor_noise_rad_s: 0.0
