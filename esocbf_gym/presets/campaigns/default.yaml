# Randomized safety campaign on esocbf_gym/PandaObstacle-v0 (`esocbf-gym campaign`).
# Read strictly by esocbf_gym.experiments.campaign.load_spec: an unknown key anywhere, or a range
# with lo > hi, is an error naming it. Units: m, s, rad, N*m. The resolved spec (every set's full
# envelope, every filter's config as it ran) is written next to the results.
description: >
  The envelope a filter for the paper's scenario is meant to cover, and four sets outside it.
episodes: 100                     # per set (--episodes overrides)
seed: 0                           # scenario of episode i = f(seed, i): every filter and nominal meets the same ones
episode_duration: 5.5             # s; the latest encounter (3 s) plus the rest of the motion (<= 1.4 s) fits
nominals: [pid, jitter]           # pid: PIDController.from_env; jitter: random torques pulled into the obstacle
filters:
  none: {type: none}              # unfiltered
  default: {type: default}        # ESOCBFSafetyFilter(env, delay=told): the library's default when it runs
  sound: {type: config, config: ../sound.yaml}   # the certified preset (refuses an input delay at construction)
  oracle: {type: baseline, baseline: hocbf_oracle}   # HOCBF-QP on the true q, q', Delta_d (not told the delay)
run_filters: [none, default, sound, oracle]
envelope:                         # the stated envelope (the set "envelope"; the other sets override parts of it)
  obstacle:
    offset_max: 0.03              # m: centre within 3 cm of its place on the reference path
    radius: [0.015, 0.04]         # m
    start_clearance: 0.001        # m: surface at least 1 mm from the start point p(q0)
  encounter_time: [0.2, 3.0]      # s after reset: the reference reaches the obstacle (enters it, or passes closest)
  reference_duration: [2.5, 3.5]  # s: min-jerk motion of the reference (the paper's: 3.5 s)
  disturbance:
    shapes: [constant, sinusoid, random_walk]
    scale: [0.0, 1.5]             # x f_dis per joint, random sign
    nominal: [6.0, 6.0, 6.0, 6.0, 2.0, 2.0, 2.0]   # f_dis, N*m (the paper's)
    frequency: [0.05, 2.0]        # Hz (sinusoid), lowered where the rate bound needs it
    rate_max: 12.0                # 1/s: |d f_j/dt| <= 12 f_dis_j of the varying part (the 0.25 s switch-on of 1.5 f_dis peaks at 11.25)
    ramp: 0.25                    # s: the env's quintic switch-on of f_dis
    step_std: 0.05                # random walk increment per step, fraction of its bound
  delay: [0.0, 0.015]             # s: input delay, whole ms, told to the filter as delay=
  delay_excess: [0.0, 0.0]        # s: the env's delay beyond what the filter is told
  noise: [0.0, 1.0e-5]            # rad: std of the Gaussian joint-position noise
jitter:                           # the jittery nominal; torques in units of a_j = qdd_max_j * m_eff_j(q0), the torque that
                                  # alone accelerates joint j at its reflex limit (~6-9 N*m big joints, ~2 N*m wrist)
  torque_noise: 0.15              # std of the smoothed random torque, x a_j
  cutoff: 5.0                     # Hz
  jump_rate: 2.0                  # 1/s: random jumps of a held offset torque
  jump: 0.3                       # offset uniform in +-0.3 a_j
  stiffness: 800.0                # N/m: pull of the end-effector point into the obstacle, arriving at the encounter time
  damping: 60.0                   # N*s/m
  posture_bandwidth: 5.0          # rad/s: null-space PD towards q0
  velocity_cutoff: 50.0           # Hz
sets:
  envelope:
    inside: true
    description: the stated envelope
  envelope_no_delay:
    inside: true
    description: the envelope without input delay (the part the sound preset accepts)
    envelope:
      delay: [0.0, 0.0]
  fast_disturbance:
    inside: false
    description: sinusoidal disturbance at 3-10 Hz, its rate far above the envelope's 12 f_dis/s
    envelope:
      disturbance: {shapes: [sinusoid], scale: [0.5, 1.5], frequency: [3.0, 10.0], rate_max: null}
  delay_longer_than_told:
    inside: false
    description: the env's input delay exceeds what the filter is told by 5-10 ms
    envelope:
      delay: [0.0, 0.010]
      delay_excess: [0.005, 0.010]
  noise_above_eps:
    inside: false
    description: joint-position noise std 3e-5 to 1e-4 rad, above the envelope's 1e-5
    envelope:
      noise: [3.0e-5, 1.0e-4]
  disturbance_3x:
    inside: false
    description: every joint's disturbance at 3 x f_dis (random sign), twice the envelope's bound
    envelope:
      disturbance: {scale: [3.0, 3.0]}
run_sets: [envelope, envelope_no_delay, fast_disturbance, delay_longer_than_told, noise_above_eps, disturbance_3x]
