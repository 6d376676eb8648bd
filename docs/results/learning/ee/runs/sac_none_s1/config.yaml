algo: sac
filter: none
env: esocbf_gym/PandaReach-v0
timesteps: 5000
seed: 1
repeat: 100
joint_pd: false
n_envs: 1
vec_env: dummy
normalize: obs
checkpoint_every: 1000
interface: ee
intervention_penalty: 0.0
store_applied: false
pd: null
osc:
  mode: velocity
  max_speed: 0.15
  max_accel: 0.5
env_kwargs: {}
algo_kwargs:
  learning_rate: 0.001
  buffer_size: 200000
  learning_starts: 250
  batch_size: 256
  tau: 0.02
  gamma: 0.95
  train_freq: 1
  gradient_steps: 1
  policy_kwargs:
    net_arch:
    - 64
    - 64
    use_sde: false
  ent_coef: auto_0.1
filter_config_file: null
filter_config:
  omega: null
  beta:
  - 3.0
  - 3.0
  - 1.0
  delta: 203.0
  delta_d: null
  k1: 60.0
  k2: 60.0
  delay: null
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
device: cpu
torch_threads: 1
out: /work/runs-learn/sac/sac_none_s1
cli_args:
  algo: sac
  algo_kwarg:
  - - learning_starts
    - 250
  - - gamma
    - 0.95
  - - ent_coef
    - auto_0.1
  - - policy_kwargs
    - net_arch:
      - 64
      - 64
  checkpoint_every: 1000
  cost_limit: null
  debug: false
  device: cpu
  env: PandaReach-v0
  env_kwarg: null
  filter: none
  filter_config: null
  interface: ee
  intervention_penalty: null
  joint_pd: null
  lagrange_init: null
  lagrange_lr: null
  n_envs: null
  no_progress: true
  normalize: null
  out: /work/runs-learn/sac/sac_none_s1
  pd_offset_range: null
  repeat: 100
  resume: false
  seed: 1
  stop_at_timesteps: null
  store_applied: null
  throughput: false
  timesteps: 5000
  torch_threads: 1
  vec_env: null
versions:
  esocbf_gym: 0.1.0
  gymnasium: 1.4.0
  python: 3.11.7
  git_commit: cfbf5839ed0a638bf7f75f937e93b8d53ab92081-dirty
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
