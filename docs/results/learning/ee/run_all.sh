#!/bin/bash
# Learning on PandaReach-v0 through the end-effector interface (EndEffectorTargetOSC, velocity mode:
# the policy commands the setpoint velocity), default (certified) filter. SAC, 5000 agent steps of
# 0.1 s (200 episodes of 2.5 s) per run; PPO-Lagrangian 7500 steps (300 episodes).
# LANE=filtered|unfiltered picks the runs; RUNS=/path/to/runs (default ./runs).
set -u
RUNS=${RUNS:-runs}
BASE=(--env PandaReach-v0 --interface ee --repeat 100 --checkpoint-every 1000 --no-progress)
SAC=(--algo sac --timesteps 5000 --algo-kwarg learning_starts=250 --algo-kwarg gamma=0.95
     --algo-kwarg ent_coef=auto_0.1 --algo-kwarg "policy_kwargs={net_arch: [64, 64]}")
PPO=(--timesteps 7500 --algo-kwarg learning_rate=0.001 --algo-kwarg n_steps=250 --algo-kwarg batch_size=50
     --algo-kwarg gamma=0.95 --algo-kwarg "policy_kwargs={net_arch: [64, 64], log_std_init: -1.0}")
run() { # nice, name, then train options
  local nice=$1 name=$2; shift 2
  [ -f "$RUNS/$name/model.zip" ] && return 0
  local resume=(); [ -d "$RUNS/$name/checkpoints" ] && resume=(--resume)
  nice -n "$nice" esocbf-gym train "${BASE[@]}" "$@" "${resume[@]}" --out "$RUNS/$name" > "$RUNS/$name.log" 2>&1
}
mkdir -p "$RUNS"
if [ "${LANE:-filtered}" = filtered ]; then
  for s in 0 1 2; do run 10 sac_filter_s$s "${SAC[@]}" --filter eso-cbf --seed $s; done
else
  run 19 sac_none_s0 "${SAC[@]}" --filter none --seed 0
  run 19 sac_none_s1 "${SAC[@]}" --filter none --seed 1
  run 19 ppolag_none_s0 --algo ppo-lag "${PPO[@]}" --filter none --cost-limit 10 --lagrange-lr 0.005 --seed 0
  run 19 sac_none_s2 "${SAC[@]}" --filter none --seed 2
fi
