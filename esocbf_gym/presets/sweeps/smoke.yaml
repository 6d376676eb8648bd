# A tiny sweep for the tests (`tests/test_sweep.py`): 4 trials, a few seconds each.
#   esocbf-gym sweep configs/sweeps/smoke.yaml --out /tmp/smoke --num-cpus 2
# Read strictly (esocbf_gym.experiments.sweep.spec): an unknown key anywhere is an error naming it.
description: >
  Smoke sweep: PPO on PandaReach-v0 unfiltered and filtered for 64 agent steps, and two one-episode
  shards of the randomized campaign (0.4 s episodes, PID nominal, unfiltered and the default filter).
num_cpus: 1
retries: 1
groups:
  ppo:
    type: train
    env: PandaReach-v0
    algo: ppo
    filter: [none, eso-cbf]
    seed: 0
    timesteps: 64
    filter_config: ../train_reach_filter.yaml
    options:
      algo_kwargs: {n_steps: 64, batch_size: 32, n_epochs: 1}
    compare: {episodes: 1, pid: false, plots: true, max_steps: 10}
  campaign:
    type: campaign
    spec: ../campaigns/default.yaml
    overrides:
      episode_duration: 0.4
    episodes: [0, 2]
    shard_size: 1
    sets: [envelope]
    filters: [none, default]
    nominals: [pid]
