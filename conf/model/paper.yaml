# The paper's network for F1 and F2: 2 hidden layers x 256, sigmoid, Glorot init, dropout 0.5 over
# the concatenated 5-state input, raw angles.
name: paper
history: 5
hidden: 256
layers: 2
activation: sigmoid
dropout: 0.5
angle_encoding: raw
