# The default trainer with a stronger risk-averse repulsion and a risk-averse chase, for a radio with
# no bearing (sensor=uwb_twr selects it): a separation short of its label costs 1 + 64 times more, and
# so does a chase short of its F1 label. Both shortfalls are measured in the horizontal plane only
# (shortfall_axes: xy): measured in 3-D, a net that cannot know a neighbour's bearing made up the
# horizontal shortfall by an exaggerated vertical command, and the swarm dived to the floor guard
# after its release (docs/platform.md, "The vertical the risk-averse loss bent"; trainer.shortfall_axes=xyz: before).
defaults:
  - default
  - _self_
repel_weight: 64.0
follow_weight: 64.0
shortfall_axes: xy
