# The default trainer with a stronger risk-averse repulsion and a risk-averse chase, for a radio with
# no bearing (sensor=uwb_twr selects it): a separation short of its label costs 1 + 64 times more, and
# so does a chase short of its F1 label. Both shortfalls are measured in 3-D (trainer.shortfall_axes=xyz):
# a net that cannot know a neighbour's bearing makes up the horizontal shortfall with a vertical command
# three times the label's, and that vertical escape is what keeps the swarm apart. Measured in the plane
# (shortfall_axes=xy) the seed-0 chain had 27-43 flights of 120 with a collision at iterations 1-4
# (docs/platform.md, "The vertical the risk-averse loss bends").
defaults:
  - default
  - _self_
repel_weight: 64.0
follow_weight: 64.0
