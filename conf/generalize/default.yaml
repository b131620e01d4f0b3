# The generalisation table (`i2sl generalize iteration=3`): each cell is a name and the Hydra
# overrides that make it; the learned controller and its expert fly the same seeds in every cell.
# A new cell is one entry of overrides; staircase-* fly the 3-D path, hover-* fail one follower at
# t = 40 s (faults=hover: it hovers with its radio on).
# The model is trained at swarm.followers=6 (the default); the cells fly it without retraining.
# Random spawns keep the density of F = 6 in 8 m: the radius grows with sqrt(F / 6).
flights: 10
controllers: [learned, oracle]
cells:
  F3-line: [swarm.followers=3, swarm.spawn=line]
  F3-random: [swarm.followers=3, swarm.spawn=random]
  F6-line: [swarm.followers=6, swarm.spawn=line]
  F6-random: [swarm.followers=6, swarm.spawn=random]
  F10-line: [swarm.followers=10, swarm.spawn=line]
  F10-random: [swarm.followers=10, swarm.spawn=random, swarm.random_radius_m=10.0]
  F20-line: [swarm.followers=20, swarm.spawn=line]
  F20-random: [swarm.followers=20, swarm.spawn=random, swarm.random_radius_m=15.0]
  staircase-line: [experiment=staircase, swarm.spawn=line]
  staircase-random: [experiment=staircase, swarm.spawn=random]
  hover-line: [faults=hover, swarm.spawn=line]
  hover-random: [faults=hover, swarm.spawn=random]
