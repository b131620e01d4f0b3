# @package _global_
# The paper's zigzag: after the head start the leader flies [-x,-x,-y,+x,+x,-y] x 3, 6 m legs, 1 m/s.
experiment:
  name: zigzag
leader:
  pilot: zigzag
  repeats: 3
