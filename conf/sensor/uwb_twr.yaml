# @package _global_
# DW1000 two-way ranging, range only, as on the Crazyflie's Loco deck: no PDoA, so no angle channel.
# The range error is the fit of measured drone-to-drone ranges (MILUV, `i2sl radio-fit ... --name miluv`,
# conf/sensor/miluv.yaml; docs/real.md). The exchange carries the sender's velocity, yaw rate and height
# (Li et al. 2020, arXiv 2003.05853), and each reading the follower's own estimate (sensor.messages).
# Channel: one shared TDMA channel, every pair in turn (the Crazyflie's TWR-TDMA, Bitcraze: 4 ms slots).
defaults:
  - /sensor/uwb@sensor
  - override /trainer: range_only   # the risk-averse chase and repulsion this radio learns best with
  - _self_
sensor:
  profile: uwb_twr
  packet_loss: 0.05              # estimate (no source gave a figure), per ranging exchange; the excerpt's 0.27 is its subsampling (docs/real.md)
  messages: true                 # velocity, yaw rate and height on the exchange; own state in every reading
  relative_ekf: true             # each follower runs a relative filter on these readings: x, y, σ of every agent (15 channels)
  relative_filter: gsf           # the Gaussian sum of Li et al.'s EKFs (sensor.relative_filter=ekf: theirs; docs/platform.md)
  uwb:
    angles: false                # range only
    range_sigma_m: 0.1573        # MILUV drone-drone fit, +- 0.010 (conf/sensor/miluv.yaml)
    range_bias_m: 0.004825       # fitted +- 0.044
    range_bias_per_m: 0.004452   # fitted +- 0.014
    range_outlier_rate: 0.01626  # fitted (beyond 4 sigma), 68 % interval 0.008-0.032
    range_outlier_min_m: 0.6968  # the smallest measured outlier's excess
    range_outlier_max_m: 0.797   # the largest
    channel: tdma                # one shared channel: the pairs range in turn
    twr_rate_hz: 250.0           # Bitcraze TWR-TDMA: 4 ms slots, one ranging per slot
    max_age_s: 1.0               # Li et al.'s firmware stops flying after ~1 s without a range
