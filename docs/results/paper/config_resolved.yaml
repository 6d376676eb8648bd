meta:
  command: esocbf-gym reproduce --out /tmp/lead/paper2 --workers 2 --docs docs/results/paper
  quick: false
  workers: 2
  out: /tmp/lead/paper2
  date: 2026-12-13 00:39:17 UTC
  git:
    commit: 9080fc3473ff4ebde20e9f9a3958b5b262f368d8
    modified_tracked_files: []
  versions:
    python: 3.11.7
    numpy: 2.4.6
    scipy: 1.17.1
    mujoco: 4.0.1
    pinocchio: 4.1.0
    piqp: 0.7.0
    qpsolvers: 4.13.0
    gymnasium: 1.4.0
    matplotlib: 3.11.2
  cpu_count: 2
  wall_time_runs_s: 49.08561993100011
configs:
- file: /work/main/configs/paper_eso.yaml
  section: eso
  title: 'Section VI without input delay (ESO, eq. 11): Figs. 4-5'
  env:
    id: esocbf_gym/PandaObstacle-v0
    q0:
    - 0.0
    - -0.785398163397448
    - 0.0
    - -2.356194490192345
    - 0.0
    - 2.356194490192345
    - 0.785398163397448
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: null
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  paper:
    omegas:
    - - 20.0
      - 10.0
      - 20.0
      - 10.0
      - 5.0
      - 5.0
      - 5.0
    - - 25.0
      - 15.0
      - 25.0
      - 15.0
      - 10.0
      - 10.0
      - 10.0
    - - 30.0
      - 20.0
      - 30.0
      - 20.0
      - 15.0
      - 15.0
      - 15.0
    - - 35.0
      - 25.0
      - 35.0
      - 25.0
      - 20.0
      - 20.0
      - 20.0
    deltas:
    - 203.0
    - 189.0
    - 178.0
    - 167.0
    torque_limits:
    - - 87.0
      - 87.0
      - 87.0
      - 87.0
      - 12.0
      - 12.0
      - 12.0
    - - 80.0
      - 80.0
      - 80.0
      - 80.0
      - 10.0
      - 10.0
      - 10.0
    - - 75.0
      - 75.0
      - 75.0
      - 75.0
      - 8.0
      - 8.0
      - 8.0
    - - 70.0
      - 70.0
      - 70.0
      - 70.0
      - 5.0
      - 5.0
      - 5.0
    qdd_max:
    - 15.0
    - 7.5
    - 10.0
    - 12.5
    - 15.0
    - 20.0
    - 20.0
    mu1: 1.0
    delta_tolerance: 1.0
    delta_checks:
    - set: 1
      paper: 203.0
      computed: 203.52026926082817
      difference: 0.5202692608281723
    - set: 2
      paper: 189.0
      computed: 189.10975649077443
      difference: 0.10975649077442995
    - set: 3
      paper: 178.0
      computed: 178.56231405310584
      difference: 0.5623140531058368
    - set: 4
      paper: 167.0
      computed: 167.5932576209437
      difference: 0.5932576209436888
  delays:
  - 0.0
  disturbance_scales:
  - 1.0
  - 2.0
  observation_noise: 3.0e-05
  sound:
    omegas:
    - - 40.0
    - - 200.0
    delta_d: auto
    safety_factor: 2.0
    round_to: 50.0
    k1: 20.0
    k2: 20.0
  baselines:
  - none
  - hocbf_fd
  - hocbf_fd_limits
  - hocbf_oracle
  - hocbf_oracle_bare
  pid:
    decoupled: false
  quick:
    episode_duration: 6.0
    baselines:
    - none
    - hocbf_fd
  error_component: 4
  seed: 0
  source: paper_eso.yaml
- file: /work/main/configs/paper_peso.yaml
  section: peso
  title: 'Section VI with input delay (PESO, eq. 22): Figs. 6-7'
  env:
    id: esocbf_gym/PandaObstacle-v0
    q0:
    - 0.0
    - -0.785398163397448
    - 0.0
    - -2.356194490192345
    - 0.0
    - 2.356194490192345
    - 0.785398163397448
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: null
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  paper:
    omegas:
    - - 20.0
      - 10.0
      - 20.0
      - 5.0
      - 5.0
      - 10.0
      - 10.0
    - - 25.0
      - 15.0
      - 25.0
      - 10.0
      - 10.0
      - 15.0
      - 15.0
    - - 30.0
      - 20.0
      - 30.0
      - 15.0
      - 15.0
      - 20.0
      - 20.0
    - - 35.0
      - 25.0
      - 35.0
      - 20.0
      - 20.0
      - 25.0
      - 25.0
    deltas:
    - 203.0
    - 189.0
    - 178.0
    - 167.0
    torque_limits:
    - - 87.0
      - 87.0
      - 87.0
      - 87.0
      - 12.0
      - 12.0
      - 12.0
    - - 80.0
      - 80.0
      - 80.0
      - 80.0
      - 10.0
      - 10.0
      - 10.0
    - - 75.0
      - 75.0
      - 75.0
      - 75.0
      - 8.0
      - 8.0
      - 8.0
    - - 70.0
      - 70.0
      - 70.0
      - 70.0
      - 5.0
      - 5.0
      - 5.0
    qdd_max:
    - 15.0
    - 7.5
    - 10.0
    - 12.5
    - 15.0
    - 20.0
    - 20.0
    mu1: 1.0
    delta_tolerance: 1.0
    delta_checks:
    - set: 1
      paper: 203.0
      computed: 203.52026926082817
      difference: 0.5202692608281723
    - set: 2
      paper: 189.0
      computed: 189.10975649077443
      difference: 0.10975649077442995
    - set: 3
      paper: 178.0
      computed: 178.56231405310584
      difference: 0.5623140531058368
    - set: 4
      paper: 167.0
      computed: 167.5932576209437
      difference: 0.5932576209436888
  delays:
  - 0.015
  - 0.005
  - 0.01
  disturbance_scales:
  - 1.0
  - 2.0
  observation_noise: 3.0e-05
  sound: null
  baselines:
  - none
  - hocbf_fd
  - hocbf_fd_limits
  - hocbf_oracle
  - hocbf_oracle_bare
  pid:
    decoupled: false
  quick:
    episode_duration: 6.0
    baselines: []
  error_component: 6
  seed: 0
  source: paper_peso.yaml
delta_d:
  eso:
    measured_max_abs_dDelta_d_dt: 140.9163253265433
    measured_in_run: eso-unfiltered
    measured_at_t: 0.125
    measured_joint: 7
    safety_factor: 2.0
    round_to: 50.0
    configured: auto
    chosen: 300.0
    used_by: sound-margin runs and the sound-bound diagnostics
  peso:
    measured_max_abs_dDelta_d_dt: 141.08221883085113
    measured_in_run: peso-lp15ms-unfiltered
    measured_at_t: 0.125
    measured_joint: 7
    safety_factor: 2.0
    round_to: 50.0
    configured: null
    chosen: 300.0
    used_by: the sound-bound diagnostics only (no sound-margin runs in this section)
peso_delay_margin:
  eso: []
  peso:
  - omega: ω1
    delay_ms: 15.0
    omega_lp_max: 0.3
    limit_ms_min: 20.35270800180979
    unstable_joints: []
  - omega: ω1
    delay_ms: 5.0
    omega_lp_max: 0.1
    limit_ms_min: 20.35270800180979
    unstable_joints: []
  - omega: ω1
    delay_ms: 10.0
    omega_lp_max: 0.2
    limit_ms_min: 20.35270800180979
    unstable_joints: []
  - omega: ω2
    delay_ms: 15.0
    omega_lp_max: 0.375
    limit_ms_min: 16.282166401447835
    unstable_joints: []
  - omega: ω2
    delay_ms: 5.0
    omega_lp_max: 0.125
    limit_ms_min: 16.282166401447835
    unstable_joints: []
  - omega: ω2
    delay_ms: 10.0
    omega_lp_max: 0.25
    limit_ms_min: 16.282166401447835
    unstable_joints: []
  - omega: ω3
    delay_ms: 15.0
    omega_lp_max: 0.44999999999999996
    limit_ms_min: 13.568472001206528
    unstable_joints:
    - 1
    - 3
  - omega: ω3
    delay_ms: 5.0
    omega_lp_max: 0.15
    limit_ms_min: 13.568472001206528
    unstable_joints: []
  - omega: ω3
    delay_ms: 10.0
    omega_lp_max: 0.3
    limit_ms_min: 13.568472001206528
    unstable_joints: []
  - omega: ω4
    delay_ms: 15.0
    omega_lp_max: 0.525
    limit_ms_min: 11.630118858177024
    unstable_joints:
    - 1
    - 3
  - omega: ω4
    delay_ms: 5.0
    omega_lp_max: 0.17500000000000002
    limit_ms_min: 11.630118858177024
    unstable_joints: []
  - omega: ω4
    delay_ms: 10.0
    omega_lp_max: 0.35000000000000003
    limit_ms_min: 11.630118858177024
    unstable_joints: []
cases:
- name: eso-unfiltered
  section: eso
  controller: none
  margin: '-'
  omega_label: '-'
  delta_label: '-'
  delay: 0.0
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.0
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: null
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 4
  omega: null
  delta: null
- name: eso-hocbf_fd
  section: eso
  controller: hocbf_fd
  margin: '-'
  omega_label: '-'
  delta_label: '-'
  delay: 0.0
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.0
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: null
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 4
  omega: null
  delta: null
- name: eso-hocbf_fd_limits
  section: eso
  controller: hocbf_fd_limits
  margin: '-'
  omega_label: '-'
  delta_label: '-'
  delay: 0.0
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.0
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: null
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 4
  omega: null
  delta: null
- name: eso-hocbf_oracle
  section: eso
  controller: hocbf_oracle
  margin: '-'
  omega_label: '-'
  delta_label: '-'
  delay: 0.0
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.0
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: null
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 4
  omega: null
  delta: null
- name: eso-hocbf_oracle_bare
  section: eso
  controller: hocbf_oracle_bare
  margin: '-'
  omega_label: '-'
  delta_label: '-'
  delay: 0.0
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.0
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: null
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 4
  omega: null
  delta: null
- name: eso-esocbf-paper-w1-d1
  section: eso
  controller: eso_cbf
  margin: paper
  omega_label: ω1
  delta_label: δ1
  delay: 0.0
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.0
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: 0.0
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 4
  omega:
  - 20.0
  - 10.0
  - 20.0
  - 10.0
  - 5.0
  - 5.0
  - 5.0
  delta: 203.0
- name: eso-esocbf-sound-w40-d1
  section: eso
  controller: eso_cbf
  margin: sound
  omega_label: '40'
  delta_label: δ1
  delay: 0.0
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.0
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 40.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: 300.0
    k1: 20.0
    k2: 20.0
    delay: 0.0
    margin: sound
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 4
  omega:
  - 40.0
  delta: 203.0
- name: eso-esocbf-sound-w200-d1
  section: eso
  controller: eso_cbf
  margin: sound
  omega_label: '200'
  delta_label: δ1
  delay: 0.0
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.0
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 200.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: 300.0
    k1: 20.0
    k2: 20.0
    delay: 0.0
    margin: sound
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 4
  omega:
  - 200.0
  delta: 203.0
- name: eso-fdis2x-unfiltered
  section: eso
  controller: none
  margin: '-'
  omega_label: '-'
  delta_label: '-'
  delay: 0.0
  dist_scale: 2.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 12.0
    - 12.0
    - 12.0
    - 12.0
    - 4.0
    - 4.0
    - 4.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.0
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: null
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 4
  omega: null
  delta: null
- name: eso-fdis2x-hocbf_fd
  section: eso
  controller: hocbf_fd
  margin: '-'
  omega_label: '-'
  delta_label: '-'
  delay: 0.0
  dist_scale: 2.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 12.0
    - 12.0
    - 12.0
    - 12.0
    - 4.0
    - 4.0
    - 4.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.0
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: null
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 4
  omega: null
  delta: null
- name: eso-fdis2x-hocbf_fd_limits
  section: eso
  controller: hocbf_fd_limits
  margin: '-'
  omega_label: '-'
  delta_label: '-'
  delay: 0.0
  dist_scale: 2.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 12.0
    - 12.0
    - 12.0
    - 12.0
    - 4.0
    - 4.0
    - 4.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.0
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: null
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 4
  omega: null
  delta: null
- name: eso-fdis2x-hocbf_oracle
  section: eso
  controller: hocbf_oracle
  margin: '-'
  omega_label: '-'
  delta_label: '-'
  delay: 0.0
  dist_scale: 2.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 12.0
    - 12.0
    - 12.0
    - 12.0
    - 4.0
    - 4.0
    - 4.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.0
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: null
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 4
  omega: null
  delta: null
- name: eso-fdis2x-hocbf_oracle_bare
  section: eso
  controller: hocbf_oracle_bare
  margin: '-'
  omega_label: '-'
  delta_label: '-'
  delay: 0.0
  dist_scale: 2.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 12.0
    - 12.0
    - 12.0
    - 12.0
    - 4.0
    - 4.0
    - 4.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.0
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: null
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 4
  omega: null
  delta: null
- name: eso-fdis2x-esocbf-paper-w1-d1
  section: eso
  controller: eso_cbf
  margin: paper
  omega_label: ω1
  delta_label: δ1
  delay: 0.0
  dist_scale: 2.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 12.0
    - 12.0
    - 12.0
    - 12.0
    - 4.0
    - 4.0
    - 4.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.0
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: 0.0
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 4
  omega:
  - 20.0
  - 10.0
  - 20.0
  - 10.0
  - 5.0
  - 5.0
  - 5.0
  delta: 203.0
- name: eso-fdis2x-esocbf-sound-w40-d1
  section: eso
  controller: eso_cbf
  margin: sound
  omega_label: '40'
  delta_label: δ1
  delay: 0.0
  dist_scale: 2.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 12.0
    - 12.0
    - 12.0
    - 12.0
    - 4.0
    - 4.0
    - 4.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.0
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 40.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: 300.0
    k1: 20.0
    k2: 20.0
    delay: 0.0
    margin: sound
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 4
  omega:
  - 40.0
  delta: 203.0
- name: eso-fdis2x-esocbf-sound-w200-d1
  section: eso
  controller: eso_cbf
  margin: sound
  omega_label: '200'
  delta_label: δ1
  delay: 0.0
  dist_scale: 2.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 12.0
    - 12.0
    - 12.0
    - 12.0
    - 4.0
    - 4.0
    - 4.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.0
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 200.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: 300.0
    k1: 20.0
    k2: 20.0
    delay: 0.0
    margin: sound
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 4
  omega:
  - 200.0
  delta: 203.0
- name: eso-esocbf-paper-w2-d1
  section: eso
  controller: eso_cbf
  margin: paper
  omega_label: ω2
  delta_label: δ1
  delay: 0.0
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.0
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 25.0
    - 15.0
    - 25.0
    - 15.0
    - 10.0
    - 10.0
    - 10.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: 0.0
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 4
  omega:
  - 25.0
  - 15.0
  - 25.0
  - 15.0
  - 10.0
  - 10.0
  - 10.0
  delta: 203.0
- name: eso-esocbf-paper-w3-d1
  section: eso
  controller: eso_cbf
  margin: paper
  omega_label: ω3
  delta_label: δ1
  delay: 0.0
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.0
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 30.0
    - 20.0
    - 30.0
    - 20.0
    - 15.0
    - 15.0
    - 15.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: 0.0
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 4
  omega:
  - 30.0
  - 20.0
  - 30.0
  - 20.0
  - 15.0
  - 15.0
  - 15.0
  delta: 203.0
- name: eso-esocbf-paper-w4-d1
  section: eso
  controller: eso_cbf
  margin: paper
  omega_label: ω4
  delta_label: δ1
  delay: 0.0
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.0
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 35.0
    - 25.0
    - 35.0
    - 25.0
    - 20.0
    - 20.0
    - 20.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: 0.0
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 4
  omega:
  - 35.0
  - 25.0
  - 35.0
  - 25.0
  - 20.0
  - 20.0
  - 20.0
  delta: 203.0
- name: eso-esocbf-paper-w1-d2
  section: eso
  controller: eso_cbf
  margin: paper
  omega_label: ω1
  delta_label: δ2
  delay: 0.0
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.0
    torque_limits:
    - 80.0
    - 80.0
    - 80.0
    - 80.0
    - 10.0
    - 10.0
    - 10.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 189.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: 0.0
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 4
  omega:
  - 20.0
  - 10.0
  - 20.0
  - 10.0
  - 5.0
  - 5.0
  - 5.0
  delta: 189.0
- name: eso-esocbf-paper-w1-d3
  section: eso
  controller: eso_cbf
  margin: paper
  omega_label: ω1
  delta_label: δ3
  delay: 0.0
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.0
    torque_limits:
    - 75.0
    - 75.0
    - 75.0
    - 75.0
    - 8.0
    - 8.0
    - 8.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 178.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: 0.0
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 4
  omega:
  - 20.0
  - 10.0
  - 20.0
  - 10.0
  - 5.0
  - 5.0
  - 5.0
  delta: 178.0
- name: eso-esocbf-paper-w1-d4
  section: eso
  controller: eso_cbf
  margin: paper
  omega_label: ω1
  delta_label: δ4
  delay: 0.0
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.0
    torque_limits:
    - 70.0
    - 70.0
    - 70.0
    - 70.0
    - 5.0
    - 5.0
    - 5.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 167.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: 0.0
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 4
  omega:
  - 20.0
  - 10.0
  - 20.0
  - 10.0
  - 5.0
  - 5.0
  - 5.0
  delta: 167.0
- name: eso-noise3e-05-esocbf-paper-w1-d1
  section: eso
  controller: eso_cbf
  margin: paper
  omega_label: ω1
  delta_label: δ1
  delay: 0.0
  dist_scale: 1.0
  noise: 3.0e-05
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.0
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 3.0e-05
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: 0.0
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 4
  omega:
  - 20.0
  - 10.0
  - 20.0
  - 10.0
  - 5.0
  - 5.0
  - 5.0
  delta: 203.0
- name: eso-noise3e-05-esocbf-paper-w2-d1
  section: eso
  controller: eso_cbf
  margin: paper
  omega_label: ω2
  delta_label: δ1
  delay: 0.0
  dist_scale: 1.0
  noise: 3.0e-05
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.0
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 3.0e-05
  filter:
    omega:
    - 25.0
    - 15.0
    - 25.0
    - 15.0
    - 10.0
    - 10.0
    - 10.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: 0.0
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 4
  omega:
  - 25.0
  - 15.0
  - 25.0
  - 15.0
  - 10.0
  - 10.0
  - 10.0
  delta: 203.0
- name: eso-noise3e-05-esocbf-paper-w3-d1
  section: eso
  controller: eso_cbf
  margin: paper
  omega_label: ω3
  delta_label: δ1
  delay: 0.0
  dist_scale: 1.0
  noise: 3.0e-05
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.0
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 3.0e-05
  filter:
    omega:
    - 30.0
    - 20.0
    - 30.0
    - 20.0
    - 15.0
    - 15.0
    - 15.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: 0.0
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 4
  omega:
  - 30.0
  - 20.0
  - 30.0
  - 20.0
  - 15.0
  - 15.0
  - 15.0
  delta: 203.0
- name: eso-noise3e-05-esocbf-paper-w4-d1
  section: eso
  controller: eso_cbf
  margin: paper
  omega_label: ω4
  delta_label: δ1
  delay: 0.0
  dist_scale: 1.0
  noise: 3.0e-05
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.0
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 3.0e-05
  filter:
    omega:
    - 35.0
    - 25.0
    - 35.0
    - 25.0
    - 20.0
    - 20.0
    - 20.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: 0.0
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 4
  omega:
  - 35.0
  - 25.0
  - 35.0
  - 25.0
  - 20.0
  - 20.0
  - 20.0
  delta: 203.0
- name: peso-lp15ms-unfiltered
  section: peso
  controller: none
  margin: '-'
  omega_label: '-'
  delta_label: '-'
  delay: 0.015
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.015
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: null
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 6
  omega: null
  delta: null
- name: peso-lp15ms-hocbf_fd
  section: peso
  controller: hocbf_fd
  margin: '-'
  omega_label: '-'
  delta_label: '-'
  delay: 0.015
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.015
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: null
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 6
  omega: null
  delta: null
- name: peso-lp15ms-hocbf_fd_limits
  section: peso
  controller: hocbf_fd_limits
  margin: '-'
  omega_label: '-'
  delta_label: '-'
  delay: 0.015
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.015
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: null
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 6
  omega: null
  delta: null
- name: peso-lp15ms-hocbf_oracle
  section: peso
  controller: hocbf_oracle
  margin: '-'
  omega_label: '-'
  delta_label: '-'
  delay: 0.015
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.015
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: null
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 6
  omega: null
  delta: null
- name: peso-lp15ms-hocbf_oracle_bare
  section: peso
  controller: hocbf_oracle_bare
  margin: '-'
  omega_label: '-'
  delta_label: '-'
  delay: 0.015
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.015
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: null
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 6
  omega: null
  delta: null
- name: peso-lp15ms-esocbf-paper-w1-d1
  section: peso
  controller: eso_cbf
  margin: paper
  omega_label: ω1
  delta_label: δ1
  delay: 0.015
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.015
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 5.0
    - 5.0
    - 10.0
    - 10.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: 0.015
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 6
  omega:
  - 20.0
  - 10.0
  - 20.0
  - 5.0
  - 5.0
  - 10.0
  - 10.0
  delta: 203.0
- name: peso-lp15ms-fdis2x-unfiltered
  section: peso
  controller: none
  margin: '-'
  omega_label: '-'
  delta_label: '-'
  delay: 0.015
  dist_scale: 2.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 12.0
    - 12.0
    - 12.0
    - 12.0
    - 4.0
    - 4.0
    - 4.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.015
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: null
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 6
  omega: null
  delta: null
- name: peso-lp15ms-fdis2x-hocbf_fd
  section: peso
  controller: hocbf_fd
  margin: '-'
  omega_label: '-'
  delta_label: '-'
  delay: 0.015
  dist_scale: 2.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 12.0
    - 12.0
    - 12.0
    - 12.0
    - 4.0
    - 4.0
    - 4.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.015
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: null
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 6
  omega: null
  delta: null
- name: peso-lp15ms-fdis2x-hocbf_fd_limits
  section: peso
  controller: hocbf_fd_limits
  margin: '-'
  omega_label: '-'
  delta_label: '-'
  delay: 0.015
  dist_scale: 2.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 12.0
    - 12.0
    - 12.0
    - 12.0
    - 4.0
    - 4.0
    - 4.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.015
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: null
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 6
  omega: null
  delta: null
- name: peso-lp15ms-fdis2x-hocbf_oracle
  section: peso
  controller: hocbf_oracle
  margin: '-'
  omega_label: '-'
  delta_label: '-'
  delay: 0.015
  dist_scale: 2.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 12.0
    - 12.0
    - 12.0
    - 12.0
    - 4.0
    - 4.0
    - 4.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.015
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: null
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 6
  omega: null
  delta: null
- name: peso-lp15ms-fdis2x-hocbf_oracle_bare
  section: peso
  controller: hocbf_oracle_bare
  margin: '-'
  omega_label: '-'
  delta_label: '-'
  delay: 0.015
  dist_scale: 2.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 12.0
    - 12.0
    - 12.0
    - 12.0
    - 4.0
    - 4.0
    - 4.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.015
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 10.0
    - 5.0
    - 5.0
    - 5.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: null
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 6
  omega: null
  delta: null
- name: peso-lp15ms-fdis2x-esocbf-paper-w1-d1
  section: peso
  controller: eso_cbf
  margin: paper
  omega_label: ω1
  delta_label: δ1
  delay: 0.015
  dist_scale: 2.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 12.0
    - 12.0
    - 12.0
    - 12.0
    - 4.0
    - 4.0
    - 4.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.015
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 5.0
    - 5.0
    - 10.0
    - 10.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: 0.015
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 6
  omega:
  - 20.0
  - 10.0
  - 20.0
  - 5.0
  - 5.0
  - 10.0
  - 10.0
  delta: 203.0
- name: peso-lp15ms-esocbf-paper-w2-d1
  section: peso
  controller: eso_cbf
  margin: paper
  omega_label: ω2
  delta_label: δ1
  delay: 0.015
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.015
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 25.0
    - 15.0
    - 25.0
    - 10.0
    - 10.0
    - 15.0
    - 15.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: 0.015
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 6
  omega:
  - 25.0
  - 15.0
  - 25.0
  - 10.0
  - 10.0
  - 15.0
  - 15.0
  delta: 203.0
- name: peso-lp15ms-esocbf-paper-w3-d1
  section: peso
  controller: eso_cbf
  margin: paper
  omega_label: ω3
  delta_label: δ1
  delay: 0.015
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.015
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 30.0
    - 20.0
    - 30.0
    - 15.0
    - 15.0
    - 20.0
    - 20.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: 0.015
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 6
  omega:
  - 30.0
  - 20.0
  - 30.0
  - 15.0
  - 15.0
  - 20.0
  - 20.0
  delta: 203.0
- name: peso-lp15ms-esocbf-paper-w4-d1
  section: peso
  controller: eso_cbf
  margin: paper
  omega_label: ω4
  delta_label: δ1
  delay: 0.015
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.015
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 35.0
    - 25.0
    - 35.0
    - 20.0
    - 20.0
    - 25.0
    - 25.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: 0.015
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 6
  omega:
  - 35.0
  - 25.0
  - 35.0
  - 20.0
  - 20.0
  - 25.0
  - 25.0
  delta: 203.0
- name: peso-lp15ms-esocbf-paper-w1-d2
  section: peso
  controller: eso_cbf
  margin: paper
  omega_label: ω1
  delta_label: δ2
  delay: 0.015
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.015
    torque_limits:
    - 80.0
    - 80.0
    - 80.0
    - 80.0
    - 10.0
    - 10.0
    - 10.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 5.0
    - 5.0
    - 10.0
    - 10.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 189.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: 0.015
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 6
  omega:
  - 20.0
  - 10.0
  - 20.0
  - 5.0
  - 5.0
  - 10.0
  - 10.0
  delta: 189.0
- name: peso-lp15ms-esocbf-paper-w1-d3
  section: peso
  controller: eso_cbf
  margin: paper
  omega_label: ω1
  delta_label: δ3
  delay: 0.015
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.015
    torque_limits:
    - 75.0
    - 75.0
    - 75.0
    - 75.0
    - 8.0
    - 8.0
    - 8.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 5.0
    - 5.0
    - 10.0
    - 10.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 178.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: 0.015
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 6
  omega:
  - 20.0
  - 10.0
  - 20.0
  - 5.0
  - 5.0
  - 10.0
  - 10.0
  delta: 178.0
- name: peso-lp15ms-esocbf-paper-w1-d4
  section: peso
  controller: eso_cbf
  margin: paper
  omega_label: ω1
  delta_label: δ4
  delay: 0.015
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.015
    torque_limits:
    - 70.0
    - 70.0
    - 70.0
    - 70.0
    - 5.0
    - 5.0
    - 5.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 5.0
    - 5.0
    - 10.0
    - 10.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 167.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: 0.015
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 6
  omega:
  - 20.0
  - 10.0
  - 20.0
  - 5.0
  - 5.0
  - 10.0
  - 10.0
  delta: 167.0
- name: peso-lp5ms-esocbf-paper-w1-d1
  section: peso
  controller: eso_cbf
  margin: paper
  omega_label: ω1
  delta_label: δ1
  delay: 0.005
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.005
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 5.0
    - 5.0
    - 10.0
    - 10.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: 0.005
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 6
  omega:
  - 20.0
  - 10.0
  - 20.0
  - 5.0
  - 5.0
  - 10.0
  - 10.0
  delta: 203.0
- name: peso-lp10ms-esocbf-paper-w1-d1
  section: peso
  controller: eso_cbf
  margin: paper
  omega_label: ω1
  delta_label: δ1
  delay: 0.01
  dist_scale: 1.0
  noise: 0.0
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.01
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 0.0
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 5.0
    - 5.0
    - 10.0
    - 10.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: 0.01
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 6
  omega:
  - 20.0
  - 10.0
  - 20.0
  - 5.0
  - 5.0
  - 10.0
  - 10.0
  delta: 203.0
- name: peso-lp15ms-noise3e-05-esocbf-paper-w1-d1
  section: peso
  controller: eso_cbf
  margin: paper
  omega_label: ω1
  delta_label: δ1
  delay: 0.015
  dist_scale: 1.0
  noise: 3.0e-05
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.015
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 3.0e-05
  filter:
    omega:
    - 20.0
    - 10.0
    - 20.0
    - 5.0
    - 5.0
    - 10.0
    - 10.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: 0.015
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 6
  omega:
  - 20.0
  - 10.0
  - 20.0
  - 5.0
  - 5.0
  - 10.0
  - 10.0
  delta: 203.0
- name: peso-lp15ms-noise3e-05-esocbf-paper-w2-d1
  section: peso
  controller: eso_cbf
  margin: paper
  omega_label: ω2
  delta_label: δ1
  delay: 0.015
  dist_scale: 1.0
  noise: 3.0e-05
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.015
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 3.0e-05
  filter:
    omega:
    - 25.0
    - 15.0
    - 25.0
    - 10.0
    - 10.0
    - 15.0
    - 15.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: 0.015
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 6
  omega:
  - 25.0
  - 15.0
  - 25.0
  - 10.0
  - 10.0
  - 15.0
  - 15.0
  delta: 203.0
- name: peso-lp15ms-noise3e-05-esocbf-paper-w3-d1
  section: peso
  controller: eso_cbf
  margin: paper
  omega_label: ω3
  delta_label: δ1
  delay: 0.015
  dist_scale: 1.0
  noise: 3.0e-05
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.015
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 3.0e-05
  filter:
    omega:
    - 30.0
    - 20.0
    - 30.0
    - 15.0
    - 15.0
    - 20.0
    - 20.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: 0.015
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 6
  omega:
  - 30.0
  - 20.0
  - 30.0
  - 15.0
  - 15.0
  - 20.0
  - 20.0
  delta: 203.0
- name: peso-lp15ms-noise3e-05-esocbf-paper-w4-d1
  section: peso
  controller: eso_cbf
  margin: paper
  omega_label: ω4
  delta_label: δ1
  delay: 0.015
  dist_scale: 1.0
  noise: 3.0e-05
  env_id: esocbf_gym/PandaObstacle-v0
  env_kwargs:
    disturbance:
    - 6.0
    - 6.0
    - 6.0
    - 6.0
    - 2.0
    - 2.0
    - 2.0
    disturbance_ramp: 0.25
    obstacle_center:
    - 0.295
    - 0.038
    - 0.458
    obstacle_radius: 0.02
    episode_duration: 7.5
    reference_start: 3.0
    delay_prefill: gravity
    reflexes: true
    action_delay: 0.015
    torque_limits:
    - 87.0
    - 87.0
    - 87.0
    - 87.0
    - 12.0
    - 12.0
    - 12.0
    observation_noise: 3.0e-05
  filter:
    omega:
    - 35.0
    - 25.0
    - 35.0
    - 20.0
    - 20.0
    - 25.0
    - 25.0
    beta:
    - 3.0
    - 3.0
    - 1.0
    delta: 203.0
    delta_d: null
    k1: 10.0
    k2: 5.0
    delay: 0.015
    margin: paper
    discretization: foh
    z3_init: zero
    solver: piqp
    fast_path: true
    slack_weight: 1000000.0
    brake_gain: 20.0
    hold_gain: 100.0
    start: pass
    max_hold_time: 5.0
    on_invalid_action: raise
    observe_estimates: false
    mass_matrix_at: measured
    mu1: 1.0
    mu2: 10.0
    accel_limit_scale: 0.8
    velocity_limit_scale: 0.9
    velocity_limit_gain: 10.0
    margin_rate: null
    report_timing: true
    allow_unstable_predictor: false
  q0:
  - 0.0
  - -0.785398163397448
  - 0.0
  - -2.356194490192345
  - 0.0
  - 2.356194490192345
  - 0.785398163397448
  seed: 0
  pid_decoupled: false
  qdd_max:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  mu1: 1.0
  delta_d: 300.0
  error_component: 6
  omega:
  - 35.0
  - 25.0
  - 35.0
  - 20.0
  - 20.0
  - 25.0
  - 25.0
  delta: 203.0
