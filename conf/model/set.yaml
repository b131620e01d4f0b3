# Permutation-invariant F2: one network shared by every neighbour, applied to that neighbour's
# 5-state history, averaged over the neighbours it receives (the Reynolds rule is such a mean).
name: set
history: 5
hidden: 128
layers: 2
activation: silu
dropout: 0.0
angle_encoding: sincos
