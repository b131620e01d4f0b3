# Iteration 5 of I2SL. beta comes from the beta group's schedule (beta=exponential: e^{-decay (i-1)}).
index: 5
episodes: 128
worlds: 128
init_from: previous
