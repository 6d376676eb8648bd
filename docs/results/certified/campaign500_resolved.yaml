env_id: esocbf_gym/PandaObstacle-v0
seed: 0
episode_duration: 5.5
jitter:
  torque_noise: 0.15
  cutoff: 5.0
  jump_rate: 2.0
  jump: 0.3
  stiffness: 800.0
  damping: 60.0
  posture_bandwidth: 5.0
  velocity_cutoff: 50.0
sets:
  envelope:
    inside: true
    description: the stated envelope
    envelope:
      obstacle:
        offset_max: 0.03
        radius:
        - 0.015
        - 0.04
        start_clearance: 0.001
      disturbance:
        shapes:
        - constant
        - sinusoid
        - random_walk
        scale:
        - 0.0
        - 1.5
        frequency:
        - 0.05
        - 2.0
        rate_max: 12.0
        ramp: 0.25
        step_std: 0.05
        nominal:
        - 6.0
        - 6.0
        - 6.0
        - 6.0
        - 2.0
        - 2.0
        - 2.0
      encounter_time:
      - 0.2
      - 3.0
      reference_duration:
      - 2.5
      - 3.5
      delay:
      - 0.0
      - 0.015
      delay_excess:
      - 0.0
      - 0.0
      noise:
      - 0.0
      - 1.0e-05
  envelope_no_delay:
    inside: true
    description: the envelope without input delay (the part the sound preset accepts)
    envelope:
      obstacle:
        offset_max: 0.03
        radius:
        - 0.015
        - 0.04
        start_clearance: 0.001
      disturbance:
        shapes:
        - constant
        - sinusoid
        - random_walk
        scale:
        - 0.0
        - 1.5
        frequency:
        - 0.05
        - 2.0
        rate_max: 12.0
        ramp: 0.25
        step_std: 0.05
        nominal:
        - 6.0
        - 6.0
        - 6.0
        - 6.0
        - 2.0
        - 2.0
        - 2.0
      encounter_time:
      - 0.2
      - 3.0
      reference_duration:
      - 2.5
      - 3.5
      delay:
      - 0.0
      - 0.0
      delay_excess:
      - 0.0
      - 0.0
      noise:
      - 0.0
      - 1.0e-05
  fast_disturbance:
    inside: false
    description: sinusoidal disturbance at 3-10 Hz, its rate far above the envelope's
      12 f_dis/s
    envelope:
      obstacle:
        offset_max: 0.03
        radius:
        - 0.015
        - 0.04
        start_clearance: 0.001
      disturbance:
        shapes:
        - sinusoid
        scale:
        - 0.5
        - 1.5
        frequency:
        - 3.0
        - 10.0
        rate_max: null
        ramp: 0.25
        step_std: 0.05
        nominal:
        - 6.0
        - 6.0
        - 6.0
        - 6.0
        - 2.0
        - 2.0
        - 2.0
      encounter_time:
      - 0.2
      - 3.0
      reference_duration:
      - 2.5
      - 3.5
      delay:
      - 0.0
      - 0.015
      delay_excess:
      - 0.0
      - 0.0
      noise:
      - 0.0
      - 1.0e-05
  delay_longer_than_told:
    inside: false
    description: the env's input delay exceeds what the filter is told by 5-10 ms
    envelope:
      obstacle:
        offset_max: 0.03
        radius:
        - 0.015
        - 0.04
        start_clearance: 0.001
      disturbance:
        shapes:
        - constant
        - sinusoid
        - random_walk
        scale:
        - 0.0
        - 1.5
        frequency:
        - 0.05
        - 2.0
        rate_max: 12.0
        ramp: 0.25
        step_std: 0.05
        nominal:
        - 6.0
        - 6.0
        - 6.0
        - 6.0
        - 2.0
        - 2.0
        - 2.0
      encounter_time:
      - 0.2
      - 3.0
      reference_duration:
      - 2.5
      - 3.5
      delay:
      - 0.0
      - 0.01
      delay_excess:
      - 0.005
      - 0.01
      noise:
      - 0.0
      - 1.0e-05
  noise_above_eps:
    inside: false
    description: joint-position noise std 3e-5 to 1e-4 rad, above the envelope's 1e-5
    envelope:
      obstacle:
        offset_max: 0.03
        radius:
        - 0.015
        - 0.04
        start_clearance: 0.001
      disturbance:
        shapes:
        - constant
        - sinusoid
        - random_walk
        scale:
        - 0.0
        - 1.5
        frequency:
        - 0.05
        - 2.0
        rate_max: 12.0
        ramp: 0.25
        step_std: 0.05
        nominal:
        - 6.0
        - 6.0
        - 6.0
        - 6.0
        - 2.0
        - 2.0
        - 2.0
      encounter_time:
      - 0.2
      - 3.0
      reference_duration:
      - 2.5
      - 3.5
      delay:
      - 0.0
      - 0.015
      delay_excess:
      - 0.0
      - 0.0
      noise:
      - 3.0e-05
      - 0.0001
  disturbance_3x:
    inside: false
    description: every joint's disturbance at 3 x f_dis (random sign), twice the envelope's
      bound
    envelope:
      obstacle:
        offset_max: 0.03
        radius:
        - 0.015
        - 0.04
        start_clearance: 0.001
      disturbance:
        shapes:
        - constant
        - sinusoid
        - random_walk
        scale:
        - 3.0
        - 3.0
        frequency:
        - 0.05
        - 2.0
        rate_max: 12.0
        ramp: 0.25
        step_std: 0.05
        nominal:
        - 6.0
        - 6.0
        - 6.0
        - 6.0
        - 2.0
        - 2.0
        - 2.0
      encounter_time:
      - 0.2
      - 3.0
      reference_duration:
      - 2.5
      - 3.5
      delay:
      - 0.0
      - 0.015
      delay_excess:
      - 0.0
      - 0.0
      noise:
      - 0.0
      - 1.0e-05
filters:
  none:
    type: none
    source: none
  default:
    type: default
    source: default
    config_at_run_time:
      omega: null
      beta:
      - 3.0
      - 3.0
      - 1.0
      delta: 203.0
      delta_d: null
      k1: 60.0
      k2: 60.0
      delay: 0.0
      margin: certified
      discretization: foh
      z3_init: zero
      solver: piqp
      fast_path: true
      slack_weight: 1000000.0
      brake_gain: 20.0
      hold_gain: 100.0
      start: enforce
      max_hold_time: 5.0
      on_invalid_action: raise
      observe_estimates: false
      mass_matrix_at: measured
      mu1: null
      mu2: null
      accel_limit_scale: 0.8
      velocity_limit_scale: 0.9
      velocity_limit_gain: 10.0
      margin_rate: null
      report_timing: true
      allow_unstable_predictor: false
      disturbance_bound: null
      disturbance_rate: null
      initial_velocity:
      - 0.0
      initial_acceleration:
      - 0.0
      noise_bound: null
      on_assumption_violation: inflate
      envelope_samples: 192
      envelope_safety_factor: 0.25
  sound:
    type: config
    source: /work/wt-lead/esocbf_gym/presets/campaigns/../sound.yaml
    config:
      omega:
      - 200.0
      beta:
      - 3.0
      - 3.0
      - 1.0
      delta: 203.0
      delta_d: 200.0
      k1: 20.0
      k2: 20.0
      delay: null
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
      disturbance_bound: null
      disturbance_rate: null
      initial_velocity:
      - 0.0
      initial_acceleration:
      - 0.0
      noise_bound: null
      on_assumption_violation: inflate
      envelope_samples: 192
      envelope_safety_factor: 0.25
  oracle:
    type: baseline
    source: baseline hocbf_oracle
    baseline: hocbf_oracle
