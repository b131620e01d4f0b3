# beta_i = max(0, 1 - step (i-1)).
schedule: linear
step: 0.5
mode: coin
