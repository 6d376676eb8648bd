# esocbf-gym tune robosuite:Lift: trial 30 (least conservatism among the configurations with zero violations on the validation episodes).
# Conservatism = task cost lost (rad): mean ||q_goal - q||, filtered minus unfiltered; campaign seed 0, tuning episodes 0-7, validation episodes 8-23.
omega:
- 49.230049
delta: 5.634141
start: hold
max_hold_time: 0.5
k1: 18.393064
k2: 3.08662
margin_rate: 7.702057
