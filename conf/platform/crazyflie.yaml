# @package _global_
# The Crazyflie 2.x (issue 19): a 27-33 g quadrotor flown indoors at about 1 m, ranging over UWB.
# Sources: the source column of docs/platform.md's table, one line each here.
# The world is the IRIS world scaled by 0.3 in lengths and speeds (times unchanged), so every
# flight keeps its time structure (5 s head start, 6 s legs): 0.3 = the 1 m line spacing shrunk to
# 2.5 x the ellipsoid's 0.12 m horizontal radius, the IRIS's 2 x its 0.5 m sphere. Gains in m/s
# scale by 0.3, gains in m^2/s by 0.09 (v_sep = k r / |r|^2), gains in 1/s stay.
defaults:
  - override /sensor: uwb_cf         # UWB + PDoA; the radio a Crazyflie really has is sensor=uwb_twr (range only)
platform: crazyflie
sim:
  takeoff_altitude_m: 1.0            # indoors at about 1 m (issue 19)
  takeoff_speed_ms: 0.5              # estimate: a gentle climb
  collision_distance_m: 0.15         # the IRIS's 0.5 m scaled (used only by plots' reference line under the ellipsoid)
  collision_shape: ellipsoid
  ellipsoid_xy_m: 0.12               # robot-robot ellipsoid (0.12, 0.12, 0.30) m: Hönig et al. T-RO 2018 code (whoenig/smoothener)
  ellipsoid_z_m: 0.30
  separation_distance_m: 9.0         # the IRIS's 30 m scaled
  floor_contact_m: 0.0145            # a floor contact: the centre within half the Crazyflie's 29 mm height (Bitcraze CF 2.1 datasheet)
  floor_guard_m: 0.5                 # indoors at 1 m: below 0.5 m a follower climbs at least 0.45 (1/h - 1/0.5) m/s, whatever it is commanded
  floor_guard_k: 0.45                # as the leader repels (k_sep_leader); without the guard the expert grounds a follower in every line flight
  downwash:
    enabled: true                    # the push below another, fitted to the Neural-Swarm logs (i2sl/sim/downwash.py)
  vehicle:                           # the reduced model fitted to RotorPy's Crazyflie by `i2sl fidelity platform=crazyflie`
    mass_kg: 0.03                    # RotorPy crazyflie_params (Bitcraze: 27 g bare)
    width_m: 0.092                   # Bitcraze: 92 mm motor to motor
    drag_n_per_ms: 0.007             # the IRIS's drag per mass (0.233 1/s), kept so that the fit below holds
    vel_p_xy: 1.6233                 # fitted (rise-time gap to RotorPy 50 % -> 4 %)
    vel_p_z: 6.4452                  # fitted
    tau_attitude_s: 0.1819           # fitted
    tau_thrust_s: 0.0042             # fitted
  rotorpy:
    vehicle: crazyflie               # RotorPy's crazyflie_params: 30 g, 43 mm arms, 2500 rad/s, tau_m 0.072 s
    gust_altitude_m: 1.0             # the flight altitude
swarm:
  follower_max_speed_ms: 0.3         # the IRIS's 1 m/s scaled (Crazyswarm flew 0.76 m/s average: well inside)
  line_spacing_m: 0.3
  random_radius_m: 2.4
  random_min_gap_m: 0.3
  random_area_m2: 0.36               # 4 m^2 x 0.3^2
  path_clearance_m: 0.9
  grid_spacing_m: 0.75
leader:
  scale: 0.3                         # the pilot's lengths and speeds: 1 m/s -> 0.3 m/s, 6 m legs -> 1.8 m
  climb_band_m: 0.8                  # absolute: collection climbs stay within 0.8 m of 1 m (above the floor)
flocking:
  r_max_m: 30.0
  vmax_ms: 0.6                       # 2 m/s scaled
  k_sep: 0.63                        # reynolds (recipe=paper): 7 m^2/s x 0.09
  k_coh: 1.0
  k_mig: 0.3
  reynolds_safe:
    k_sep: 0.27                      # 3 m^2/s x 0.09
    k_sep_leader: 0.45               # 5 m^2/s x 0.09
    r_sep_m: 1.2                     # 4 m x 0.3
    k_coh: 0.3
    k_mig: 0.3                       # 1 m/s x 0.3
  vasarhelyi:
    v_flock_ms: 0.3
    r0_rep_m: 0.72
    r0_frict_m: 0.3
    v_frict_ms: 0.15
    a_frict: 0.75
sensor:                              # the channel only: the range error is the profile's (sensor=uwb_cf, uwb_twr, miluv)
  uwb:
    channel: tdma                    # one shared channel: the pairs range in turn
    twr_rate_hz: 250.0               # Bitcraze TWR-TDMA: 4 ms slots, one ranging per slot
    max_age_s: 1.0                   # Li et al.'s firmware stops flying after ~1 s without a range
