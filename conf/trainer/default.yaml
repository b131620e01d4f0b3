# Adam (0.9, 0.999, 1e-8) and lr 1e-3 as the paper, 80/20 split by episode, early stopping; batch 256
# instead of the paper's 32 (same quality in our measurements, several times the samples/s:
# see README). The paper's exact settings: trainer=paper.
lr: 1.0e-3
batch_size: 256
max_epochs: 8
patience: 3
val_fraction: 0.2
threads: 1
