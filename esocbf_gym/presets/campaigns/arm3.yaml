# Randomized safety campaign on the 3-joint example arm esocbf_gym/Arm3Obstacle-v0 (a user's own arm:
# no safety_spec, masses from <geom mass=>, no stated joint limits), run with
#   esocbf-gym campaign --spec configs/campaigns/arm3.yaml --out results/any_arm
# The "default" filter is ESOCBFSafetyFilter(env, robot_model=MuJoCoRobotModel(...), obstacles=,
# torque_limits=, dt=, q_from_obs=) with no FilterConfig (esocbf_gym.experiments.campaign_arm3).
# Units: m, s, rad, N*m. docs/any_arm.md has the results.
description: >
  The 3-joint arm, wrapped with no FilterConfig, against nominals that drive the end-effector point
  through the obstacle, within the disturbance and noise the default filter states.
env: esocbf_gym.experiments.campaign_arm3:ARM3
episodes: 200
seed: 0
episode_duration: 2.5             # s: the motion (<= 2 s) and 0.5 s at its goal
nominals: [pid, jitter]           # pid: computed-torque PD along the motion; jitter: the same + random torques and jumps
filters:
  none: {type: none}              # unfiltered
  default: {type: default}        # no FilterConfig: every default derived from the robot
run_filters: [none, default]
envelope:
  obstacle:
    offset_max: 0.02              # m: below the smallest radius, so the motion passes through every sphere
    radius: [0.03, 0.06]          # m
    start_clearance: 0.005        # m: surface at least 5 mm from the start point p(q0)
  encounter_time: [0.3, 1.5]      # s: the motion reaches the obstacle centre (at most its duration)
  reference_duration: [1.0, 2.0]  # s: min-jerk joint motion
  disturbance:
    shapes: [constant, sinusoid, random_walk]
    scale: [0.0, 1.5]             # x nominal per joint, random sign: up to the default bound min(0.25 tau, 9) = (9, 9, 5) N*m
    nominal: [6.0, 6.0, 3.3333]   # N*m: 2/3 of the default disturbance bound
    frequency: [0.05, 2.0]        # Hz
    rate_max: 12.0                # 1/s x nominal = 8/s x the bound: the default disturbance_rate
    ramp: 0.25                    # s
    step_std: 0.05
  delay: [0.0, 0.0]               # the env has no input delay
  delay_excess: [0.0, 0.0]
  noise: [0.0, 1.0e-5]            # rad: std of the Gaussian joint-position noise (the default noise bound is 5e-5)
sets:
  envelope:
    inside: true
    description: within the disturbance and noise the default filter states
run_sets: [envelope]
