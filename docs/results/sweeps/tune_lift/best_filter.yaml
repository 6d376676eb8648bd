# esocbf-gym tune robosuite:Lift: trial 20 (least conservatism among the configurations with zero violations on the validation episodes).
# Conservatism = task cost lost (rad): mean ||q_goal - q||, filtered minus unfiltered; campaign seed 0, tuning episodes 0-7, validation episodes 8-23.
omega:
- 54.615936
delta: 7.552656
start: hold
max_hold_time: 0.5
k1: 35.478901
k2: 24.694341
margin_rate: 60.363472
