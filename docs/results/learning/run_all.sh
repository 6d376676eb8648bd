#!/bin/bash
# Learning experiment: PPO on PandaReach-v0, 3 seeds x {no filter, ESO-CBF filter}, 2 lanes.
# Every run imports a frozen snapshot of commit 9639ed6 (other engineers commit to /work/main meanwhile).
export PYTHONPATH=/work/frozen
T=100000
CFG=/work/frozen/train_reach_filter.yaml
train() { # filter seed
  nice -n 5 /work/venv/bin/python -m esocbf_gym.cli train --algo ppo --filter $1 --env PandaReach-v0 --timesteps $T \
    --seed $2 --filter-config $CFG --checkpoint-every 20000 --out /work/runs/learning/ppo_${1}_s$2 \
    --no-progress > /work/runs/learning/ppo_${1}_s$2.log 2>&1
}
( train eso-cbf 0; train none 1; train eso-cbf 2 ) &
( train none 0; train eso-cbf 1; train none 2 ) &
wait
