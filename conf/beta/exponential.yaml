# The paper's schedule: beta_i = e^{-decay (i-1)}, decay = 0.69314 -> 1, 0.5, 0.25, ...; DAgger coin mixing.
schedule: exponential
decay: 0.69314
mode: coin
