# Vasarhelyi et al. 2018: repulsion, friction alignment with the braking curve, self-propulsion
# toward the leader (i2sl/flocking/vasarhelyi.py). robotsim's defaults, distances scaled to this swarm.
expert: vasarhelyi
r_max_m: 100.0
vmax_ms: 2.0
vasarhelyi:
  v_flock_ms: 1.0
  r0_rep_m: 2.4
  p_rep: 2.0
  r0_frict_m: 1.0
  c_frict: 0.05
  v_frict_ms: 0.5
  p_frict: 2.0
  a_frict: 2.5
