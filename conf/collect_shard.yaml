# Primary config of the cluster entry point `python -m i2sl.cli.hydra_entry` (one collection shard
# per job): the root config with experiment=collect, exactly as `i2sl collect` composes it, plus
# collect.shard. Hydra's own logs of each job go under <paths.runs>/shards/.
defaults:
  - config
  - override experiment: collect
  - _self_
hydra:
  run:
    dir: ${paths.runs}/shards/${now:%Y%m%d-%H%M%S}-shard${collect.shard}
  sweep:
    dir: ${paths.runs}/shards/${now:%Y%m%d-%H%M%S}
    subdir: shard${collect.shard}
