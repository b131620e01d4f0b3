# @package _global_
# The original square: [-x,-x,-y,-y,+x,+x,+y,+y] x 2, 6 m legs, 1 m/s.
experiment:
  name: square
leader:
  pilot: square
  repeats: 2
