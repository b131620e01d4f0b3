# Root config: the structured schema (i2sl/config/schema.py) first, then one choice per group.
# Override any key on the command line: `i2sl zigzag seed=3 swarm.followers=8 sensor=realistic`.
defaults:
  - base_config
  - sim: default
  - swarm: default
  - trainer: default
  - sensor: paper
  - flocking: reynolds_safe
  - leader: default
  - experiment: zigzag
  - iteration: "1"
  - beta: exponential
  - model: set
  - scale: small
  - recipe: default
  - platform: iris
  - faults: none
  - generalize: default
  - specmap: default
  - _self_
