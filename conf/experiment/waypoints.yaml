# @package _global_
# Fly a CSV path: `i2sl zigzag experiment=waypoints leader.path=my_path.csv` (header x,y,z,
# positions relative to the leader's start, straight segments at leader.speed_ms).
experiment:
  name: waypoints
leader:
  pilot: waypoints
