"""State estimation a follower runs onboard (numpy, batch first).

- :mod:`i2sl.estimation.relative_ekf`: Li et al. 2020's range-based relative-localisation EKF, one
  filter per (follower, neighbour) pair, fed by UWB ranges and by the velocity, yaw rate and
  height each neighbour sends on the same packets.
- :mod:`i2sl.estimation.range_gsf`: a Gaussian sum of those EKFs on a pair's first range circle,
  which finds the bearing sooner; :mod:`i2sl.estimation.filters` names the two
  (``sensor.relative_filter``) for the relative-filter reading channels.
- :mod:`i2sl.estimation.own_state`: the noise of what a follower knows of its own state (velocity
  and height from the Crazyflie's flow deck and Kalman estimator).
- :mod:`i2sl.estimation.relative_ekf_c`: the filter's C99 float32 port (``c_src/``) for one
  observer, its host build and ctypes binding (the MCU row of ``make mcu`` cross-compiles it).
- :mod:`i2sl.estimation.flops`: floating-point operations per EKF decision, for the cost
  comparison with the learned controller.
- :mod:`i2sl.estimation.synthetic`: a synthetic swarm flying Li et al.'s relative-motion pattern
  through the filter (for the tests and ``bench/ekf_synthetic.py``).

Flown by ``controller=ekf`` (:mod:`i2sl.control.ekf`; see ``docs/ekf.md``). This package imports
only numpy, the standard library, :mod:`i2sl.contracts`, :mod:`i2sl.errors` and :mod:`i2sl.registry`.
"""
