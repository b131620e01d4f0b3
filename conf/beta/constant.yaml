# The same beta in every iteration (beta.value).
schedule: constant
value: 0.5
mode: coin
