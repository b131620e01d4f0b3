# The piloted leader in the zigzag/square experiments: 1 m/s, 5 s head start.
speed_ms: 1.0
head_start_s: 5.0
head_start_direction: [0.0, -1.0, 0.0]
leg_m: 6.0
acceptance_m: 0.25
