# @package _global_
# One random direction, as in the collection episodes, but at flight speed.
experiment:
  name: random
  tail_s: 0.0
leader:
  pilot: random
  duration_s: 80.0
