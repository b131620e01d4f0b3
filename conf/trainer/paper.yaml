# The paper's trainer: Adam (0.9, 0.999, 1e-8), lr 1e-3, batch 32, 80 % / 20 % split.
lr: 1.0e-3
batch_size: 32
max_epochs: 30
patience: 4
val_fraction: 0.2
threads: 1
