algo: ppo
filter: eso-cbf
env: esocbf_gym/PandaReach-v0
timesteps: 100000
seed: 0
repeat: 20
joint_pd: true
n_envs: 1
vec_env: dummy
normalize: obs+reward
checkpoint_every: 20000
pd:
  target: offset
  offset_range: 0.5
  velocity: fd
  velocity_tau: 0.003
env_kwargs: {}
algo_kwargs:
  n_steps: 1024
  batch_size: 128
  n_epochs: 10
  learning_rate: 0.0003
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs:
    net_arch:
    - 64
    - 64
filter_config_file: /work/main/configs/train_reach_filter.yaml
filter_config:
  omega:
  - 150.0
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
  start: hold
  max_hold_time: 5.0
  on_invalid_action: raise
  observe_estimates: false
  mass_matrix_at: measured
  mu1: 1.0
  mu2: 10.0
  accel_limit_scale: 0.8
  velocity_limit_scale: 0.9
  velocity_limit_gain: 10.0
  margin_rate: 40.0
  report_timing: true
device: cpu
torch_threads: 1
out: /work/runs/learning2/ppo_eso-cbf_s0
cli_args:
  algo: ppo
  algo_kwarg: null
  checkpoint_every: 20000
  device: cpu
  env: PandaReach-v0
  env_kwarg: null
  filter: eso-cbf
  filter_config: /work/main/configs/train_reach_filter.yaml
  joint_pd: null
  n_envs: null
  no_progress: true
  normalize: null
  out: /work/runs/learning2/ppo_eso-cbf_s0
  pd_offset_range: null
  repeat: null
  resume: false
  seed: 0
  stop_at_timesteps: null
  throughput: false
  timesteps: 100000
  torch_threads: 1
  vec_env: null
versions:
  esocbf_gym: 0.1.0
  gymnasium: 1.4.0
  python: 3.11.7
  git_commit: 4d633780f1bde50b7af61ded55b94dd6e93692fe
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
