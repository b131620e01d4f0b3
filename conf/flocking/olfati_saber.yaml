# Olfati-Saber 2006 Algorithm 2: alpha-lattice, the leader as gamma-agent (i2sl/flocking/olfati_saber.py).
# a, b, eps, h, r = 1.2 d and c2 = 2 sqrt(c1) as in the paper; d scaled from 7 m to this swarm.
expert: olfati_saber
r_max_m: 100.0
vmax_ms: 2.0
olfati_saber:
  d_m: 1.8
  r_ratio: 1.2
  a: 5.0
  b: 5.0
  eps: 0.1
  h: 0.2
  c_alpha_q: 1.0
  c_alpha_p: 0.3
  c1: 1.2
  c2: null
