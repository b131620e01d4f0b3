# UWB ranging + PDoA angles on the Crazyflie (what `platform=crazyflie` flew before the range-only
# profile existed): conf/sensor/uwb.yaml with the range error of Li et al.'s simulation of the same
# deck and outliers scaled with the 0.3 world. The Loco deck (DW1000) has no PDoA: for the radio a
# Crazyflie really has, fly sensor=uwb_twr. The channel (TDMA) is the platform's (conf/platform/crazyflie.yaml).
defaults:
  - uwb
  - _self_
profile: uwb_cf
uwb:
  range_sigma_m: 0.1               # Li et al.'s simulation of the same deck (devObser = 0.1 m, main_simulation.py)
  range_outlier_min_m: 0.15        # estimates, scaled with the world (0.5 and 3 m x 0.3)
  range_outlier_max_m: 0.9
