# The default trainer with a stronger risk-averse repulsion and a risk-averse chase, for a radio with
# no bearing (sensor=uwb_twr selects it): a separation short of its label costs 1 + 64 times more, and
# so does a chase short of its F1 label. Under sensor=uwb_twr with the Gaussian-sum channels, iteration
# 5 of three seeds has 1 bad flight of 360 (the default trainer: 11); docs/platform.md, "The bearing found".
defaults:
  - default
  - _self_
repel_weight: 64.0
follow_weight: 64.0
