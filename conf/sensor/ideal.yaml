# What the original code fed its networks: exact range and angles. The RSS channel carries a
# noise-free free-space reading (n = 2, no 1 m floor), a one-to-one function of the true distance.
profile: ideal
frequency_mhz: 2442.0
tx_power_dbm: 15.0
tx_gain_dbi: 10.0
rx_gain_dbi: 10.0
sensitivity_dbm: -200.0
path_loss_exp: 2.0
nlos_path_loss_exp: 2.0
floor_m: 0.001
noise_model: none
noise_sigma_db: 0.0
aoa_sigma_deg: 0.0
aoa_outlier_rate: 0.0
