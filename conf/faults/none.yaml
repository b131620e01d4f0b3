# No fault: every follower flies its controller to the end (i2sl/rollout/faults.py).
kind: none
