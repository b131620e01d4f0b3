# The leader while collecting (paper §3.2): one random direction per episode at 0.7 m/s for 80 s.
pilot: random
speed_ms: 0.7
head_start_s: 5.0
duration_s: 80.0
