# @package _global_
# The small default of `make all` (minutes on 2 cores): the iteration files' episode counts, and a
# cap on training windows per epoch so a growing aggregate does not grow training time.
trainer:
  max_samples: 400000
