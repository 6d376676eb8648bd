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
      fault_detection: true
      derivation:
      - "disturbance_bound: [9.0, 9.0, 9.0, 9.0, 3.0, 3.0, 3.0] N\xB7m: min(0.25 \xD7\
        \ the torque limits [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0] N\xB7m, 9 N\xB7\
        m)"
      - "disturbance_rate: [72.0, 72.0, 72.0, 72.0, 24.0, 24.0, 24.0] N\xB7m/s: 8/s\
        \ \xD7 the disturbance bound (it may switch on within 0.125 s)"
      - "noise_bound: [5e-05, 5e-05, 5e-05, 5e-05, 5e-05, 5e-05, 5e-05] rad: the default\
        \ 5e-05 rad (5\u03C3 of 1e-5 rad Gaussian position noise)"
      - "enforced joint limits: |q\u0307| \u2264 [1.9575, 1.9575, 1.9575, 1.9575,\
        \ 2.349, 2.349, 2.349] rad/s (velocity_limit_scale \xD7 the velocity limits),\
        \ |q\u0308| \u2264 [12.0, 6.2379, 11.349, 10.0, 12.0, 16.0, 16.0] rad/s\xB2\
        \ (accel_limit_scale \xD7 the acceleration limits, raised where the uncertainty\
        \ of q\u0308 at rest leaves less room)"
      - "omega: [217.51, 200.14, 256.91, 217.51, 217.51, 217.51, 217.51] rad/s: estimation.certified.derive_omega\
        \ for dt = 0.001 s, the rate of \u0394d at rest [302.74, 205.28, 494.59, 293.94,\
        \ 298.28, 288.56, 246.74] rad/s\xB3 (the disturbance rate through M\u207B\xB9\
        , median over the joint box), the enforced accelerations and the noise bound,\
        \ |q\u0307 \u2212 \u1E912| weighted by k1 + k2 = 120 s"
  sound:
    type: config
    source: /work/main/esocbf_gym/presets/campaigns/../sound.yaml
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
      fault_detection: true
      derivation: null
  oracle:
    type: baseline
    source: baseline hocbf_oracle
    baseline: hocbf_oracle
