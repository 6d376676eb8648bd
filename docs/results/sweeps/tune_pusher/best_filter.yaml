# esocbf-gym tune Pusher-v5: trial 15 (least conservatism among the configurations with zero violations on the validation episodes).
# Conservatism = task cost lost (rad): mean ||q_goal - q||, filtered minus unfiltered; campaign seed 0, tuning episodes 0-15, validation episodes 16-47.
omega:
- 10.624059
delta: 16.342381
k1: 3.443875
k2: 32.782466
start: hold
max_hold_time: 1.0
margin_rate: 3.44288
