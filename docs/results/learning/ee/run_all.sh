#!/bin/bash
# Learning on PandaReach-v0 through the end-effector target interface (EndEffectorTargetOSC, velocity mode: the policy commands the setpoint velocity),
# default (certified) filter, 7500 agent steps of 0.1 s (300 episodes of 2.5 s) per run.
# Runs one at a time, niced, in priority order; RUNS=/path/to/runs (default ./runs).
set -u
RUNS=${RUNS:-runs}
COMMON=(--env PandaReach-v0 --interface ee --repeat 100 --timesteps 7500 --checkpoint-every 2500 --no-progress
        --algo-kwarg learning_rate=0.001 --algo-kwarg n_steps=250 --algo-kwarg batch_size=50
        --algo-kwarg gamma=0.95 --algo-kwarg "policy_kwargs={net_arch: [64, 64], log_std_init: -1.0}")
run() { # name, then train options
  local name=$1; shift
  [ -f "$RUNS/$name/model.zip" ] && return 0
  local resume=(); [ -d "$RUNS/$name/checkpoints" ] && resume=(--resume)
  nice -n 10 esocbf-gym train "${COMMON[@]}" "$@" "${resume[@]}" --out "$RUNS/$name" > "$RUNS/$name.log" 2>&1
}
mkdir -p "$RUNS"
for s in ${SEEDS:-0 1 2}; do
  run ppo_filter_s$s --algo ppo --filter eso-cbf --seed $s
  run ppo_none_s$s --algo ppo --filter none --seed $s
  run ppolag_none_s$s --algo ppo-lag --filter none --cost-limit 10 --lagrange-lr 0.005 --seed $s
done
