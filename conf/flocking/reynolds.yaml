# Leader-follower Reynolds model (paper eq. 1-5), gains of the original code and Schilling et al.
expert: reynolds
k_sep: 7.0
k_coh: 1.0
k_mig: 1.0
r_max_m: 100.0
vmax_ms: 2.0
