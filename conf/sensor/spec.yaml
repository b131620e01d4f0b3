# A radio given by its datasheet errors (i2sl/sensors/spec.py): range sigma and AoA sigma set directly,
# i.i.d. per reading, no channel model. The range rides in the RSS channel through the paper radio's
# numbers below (n = 6, floor 1 m, P_0 of the original world) minus the paper's mean folded loss, so
# a model trained under sensor=paper (the default chain) reads it in its own units, and the inverted
# baseline reads the range back exactly. `i2sl specmap` sweeps sensor.spec over a grid.
profile: spec
family: spec
frequency_mhz: 2442.0
tx_power_dbm: 15.0
tx_gain_dbi: 10.0
rx_gain_dbi: 10.0
sensitivity_dbm: -105.0
path_loss_exp: 6.0             # the encoding's exponent (the paper radio's), not a channel model
nlos_path_loss_exp: 12.0
floor_m: 1.0                   # as the paper radio: ranges below 1 m read as 1 m
noise_model: none
noise_sigma_db: 0.0
aoa_sigma_deg: 0.0
aoa_outlier_rate: 0.0
packet_loss: 0.0
rate_hz: 0.0
spec:
  range_model: lognormal       # ln(d_hat / d) ~ N(0, range_sigma_pct / 100); gaussian | absolute (range_sigma_m)
  range_sigma_pct: 10.0
  range_sigma_m: 0.25
  az_sigma_deg: 5.0
  el_sigma_deg: 5.0
  rss_offset_db: 4.787307      # 6 sqrt(2/pi): the paper radio's mean folded loss (its readings' mean offset)
