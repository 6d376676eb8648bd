# configs/sweeps/learning.yaml at a reduced budget, for timing the sweep (docs/results/sweeps/):
# the same 6 runs at 10,240 agent steps each (10 PPO rollouts), compare over 5 episodes.
#   esocbf-gym sweep configs/sweeps/learning_short.yaml --out /tmp/ls1 --num-cpus 1
#   esocbf-gym sweep configs/sweeps/learning_short.yaml --out /tmp/ls2 --num-cpus 2
description: >
  PPO on PandaReach-v0 with and without the ESO-CBF filter, 3 seeds each, 10,240 agent steps per run.
num_cpus: 1
retries: 1
groups:
  ppo:
    type: train
    env: PandaReach-v0
    algo: ppo
    filter: [eso-cbf, none]
    seed: [0, 1, 2]
    timesteps: 10240
    filter_config: ../train_reach_filter.yaml
    checkpoint_every: 5120
    compare: {episodes: 5, eval_seed: 10000, pid: true, plots: true}
