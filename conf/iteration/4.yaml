# Iteration 4 of I2SL. beta comes from the beta group's schedule (beta=exponential: e^{-decay (i-1)}).
index: 4
episodes: 128
worlds: 128
init_from: previous
