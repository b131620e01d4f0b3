# The paper's swarm: 1 leader + 6 followers, followers bounded at 1 m/s, line spawn 1 m apart.
followers: 6
follower_max_speed_ms: 1.0
spawn: line
line_spacing_m: 1.0
