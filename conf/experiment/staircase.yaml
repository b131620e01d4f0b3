# @package _global_
# The 3-D path: the square of experiment=square seen from above ([-x,-x,-y,-y,+x,+x,+y,+y] x 2,
# 6 m legs, 1 m/s), flown as a staircase. On the way out (-x, -y) the first leg of each side
# climbs one step of leader.step_m = 3 m while it flies its 6 m (a 27 deg climb, 0.45 m/s up at
# 1 m/s), the second leg is level; on the way back (+x, +y) the same steps go down. Each lap
# climbs 0 -> 3 -> 3 -> 6 -> 6 -> 3 -> 3 -> 0 -> 0 m above the start, like a pilot inspecting a
# facade floor by floor and returning: gentle next to a multicopter's limits (PX4's default
# MPC_Z_VEL_MAX_UP is 3 m/s).
experiment:
  name: staircase
leader:
  pilot: staircase
  repeats: 2
  step_m: 3.0
