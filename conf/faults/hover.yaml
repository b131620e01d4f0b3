# One follower per flight stops and hovers in place 40 s after take-off, its radio still on
# (issue 9 item 6; i2sl/rollout/faults.py). Which one is drawn from each flight's seed.
kind: hover
time_s: 40.0
follower: -1
radio_on: true
