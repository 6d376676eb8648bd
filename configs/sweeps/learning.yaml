# The learning experiment of docs/results/learning/ as one sweep (what run_all.sh did by hand):
# PPO on PandaReach-v0, 3 seeds x {no filter, ESO-CBF filter}, 100,352 agent steps per run
# (100,000 rounded up to whole 1024-step rollouts), checkpoints every 20,000 steps, then
# `esocbf-gym compare` over the six runs (20 episodes, seeds 10000-10019, PID rows).
#   esocbf-gym sweep configs/sweeps/learning.yaml --out results/learning --num-cpus 2
#   esocbf-gym sweep configs/sweeps/learning.yaml --out results/learning --address auto   # on a Ray cluster
# Each run reserves 1 CPU (it trains with 1 torch thread).
description: >
  PPO on PandaReach-v0 with and without the ESO-CBF filter (configs/train_reach_filter.yaml, given to
  both conditions so that every agent is deployed with the same filter), 3 seeds each.
num_cpus: 1
retries: 1
groups:
  ppo:
    type: train
    env: PandaReach-v0
    algo: ppo
    filter: [eso-cbf, none]
    seed: [0, 1, 2]
    timesteps: 100000
    filter_config: ../train_reach_filter.yaml
    checkpoint_every: 20000
    compare: {episodes: 20, eval_seed: 10000, pid: true, plots: true}
