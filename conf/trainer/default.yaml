# Adam (0.9, 0.999, 1e-8) as the paper, 80/20 split by episode, early stopping; batch 1024 instead of
# the paper's 32 with a cosine-decayed lr of 4e-3 (the paper: constant 1e-3), 3 epochs of 400k windows
# from scratch and 1 when warm-starting from the previous iteration (its validation curve is flat
# after 1-2 epochs), validation on a fixed 64k-window subset: the time budget of `make all` (issue 27:
# batch 256, lr 2e-3, 5 + 2 epochs before; docs/benchmarks.md#half-the-wait-issue-27). The paper's exact
# settings: trainer=paper.
lr: 4.0e-3
schedule: cosine
warmup_steps: 100
batch_size: 1024
max_epochs: 3
warm_max_epochs: 1
patience: 3
val_fraction: 0.2
val_samples: 65536
threads: 1
# Risk-averse repulsion (model.pooling=split only, the pooling with a sum part): a separation short
# of its label costs 1 + 32 times more. Under sensor=realistic it takes iteration 5 from 10/120 flights
# with a collision to 0/120 and meets the bar in every cell of iterations 4 and 5 with the worst
# random-spawn d_min at -19 % (8: 0/120, -24 %; 64: -12 % but d_max +19 %, and iteration 4 misses it);
# under the paper radio and uwb the bar holds as without it (docs/radios.md#learning-under-these-radios-issue-10-item-4).
repel_weight: 32.0
# A chase short of its F1 label costs 1 + follow_weight times more (0: off, the paper); see docs/platform.md.
follow_weight: 0.0
