# What the real Franka adds (docs/realrobot.md), one set per option and per combination, on
# esocbf_gym/PandaObstacle-v0 (`esocbf-gym campaign --spec configs/campaigns/realrobot.yaml`).
# Read strictly by esocbf_gym.experiments.campaign.load_spec; a set's `env:` holds the env's
# real-robot options for all its episodes (REAL_ROBOT_OPTIONS, checked by the env's own parsers).
# Units: m, s, rad, N*m. Sized for <= 25 min of one core (PID nominal, 20 episodes per set).
description: >
  The real-robot options of the environments against the default filter and the unfiltered arm:
  every set shares the base envelope below (the default campaign's, without input delay, the
  encounter 1.5 s after reset) and adds one option, or a combination of them.
episodes: 20
seed: 0
episode_duration: 4.0             # s: encounter at 1.5 s, the rest of the motion (<= 2 s) fits
nominals: [pid]
filters:
  none: {type: none}
  default: {type: default}
run_filters: [none, default]
envelope:
  obstacle:
    offset_max: 0.03
    radius: [0.015, 0.04]
    start_clearance: 0.001
  encounter_time: [1.5, 1.5]
  reference_duration: [2.5, 3.5]
  disturbance:
    shapes: [constant, sinusoid, random_walk]
    scale: [0.0, 1.5]
    nominal: [6.0, 6.0, 6.0, 6.0, 2.0, 2.0, 2.0]
    frequency: [0.05, 2.0]
    rate_max: 12.0
    ramp: 0.25
    step_std: 0.05
  delay: [0.0, 0.0]
  delay_excess: [0.0, 0.0]
  noise: [0.0, 1.0e-5]
sets:
  ideal:
    description: the paper's ideal simulator (no option), the reference row
  friction:
    inside: false
    description: Gaz et al. 2019 identified Panda friction (inside the stated f bound only where the drawn disturbance leaves room)
    env: {friction: franka}
  gravity_compensated:
    description: libfranka's torque interface (the robot adds G(q); the filter's model has G = 0)
    env: {torque_interface: gravity_compensated}
  lowpass_rate_limit:
    inside: false
    description: libfranka's 100 Hz low-pass and 1000 N*m/s torque-rate limit (the torque is not held as commanded)
    env: {torque_lowpass_hz: 100.0, torque_rate_limit: 1000.0}
  encoder:
    description: 19-bit encoder resolution (1.2e-5 rad quantisation)
    env: {encoder_resolution: 1.2e-5}
  noise_2e-5:
    inside: false
    description: joint-position noise std 2e-5 rad (the default noise bound 5e-5 rad is 2.5 sigma of it)
    envelope: {noise: [2.0e-5, 2.0e-5]}
  dropped_1pct:
    inside: false
    description: 1 % of the commands lost (the last one repeats)
    env: {command_faults: {drop_prob: 0.01}}
  late_jitter:
    inside: false
    description: command lateness 0.3 ms half-normal (0.09 % miss their period)
    env: {command_faults: {jitter: 3.0e-4}}
  sensor_stuck:
    inside: false
    description: the reading of joint 1 (0-based) stuck for 50 ms at 1.3 s
    env: {sensor_faults: {stuck: {joint: 1, t: 1.3, duration: 0.05}}}
  sensor_spike:
    inside: false
    description: a 10 mrad spike on the reading of joint 3 (0-based) at 1.4 s
    env: {sensor_faults: {spike: {joint: 3, size: 0.01, t: 1.4}}}
  sensor_nan:
    inside: false
    description: joint 2 (0-based) reads NaN for 2 ms at 1.4 s
    env: {sensor_faults: {nan: {joint: 2, t: 1.4, duration: 0.002}}}
  combination:
    inside: false
    description: friction + gravity-compensated interface + 2e-5 rad noise + 1 % dropped commands
    envelope: {noise: [2.0e-5, 2.0e-5]}
    env: {friction: franka, torque_interface: gravity_compensated, command_faults: {drop_prob: 0.01}}
  combination_libfranka:
    inside: false
    description: the combination with libfranka's low-pass and torque-rate limit
    envelope: {noise: [2.0e-5, 2.0e-5]}
    env: {friction: franka, torque_interface: gravity_compensated, command_faults: {drop_prob: 0.01},
          torque_lowpass_hz: 100.0, torque_rate_limit: 1000.0}
run_sets: [ideal, friction, gravity_compensated, lowpass_rate_limit, encoder, noise_2e-5, dropped_1pct,
           late_jitter, sensor_stuck, sensor_spike, sensor_nan, combination, combination_libfranka]
