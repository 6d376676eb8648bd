"""Scripted policies through the training stack (no learning): how far the interface and the filter
get on PandaReach-v0 without a policy to learn. Used for the tables of docs/learning.md.

    python docs/results/learning/ee/scripted_baseline.py velocity eso-cbf 6      # v = 2 (goal - x)
    python docs/results/learning/ee/scripted_baseline.py offset eso-cbf 8 '{"max_speed": 0.15, "max_accel": 0.5}'

`velocity`: the setpoint velocity 2·(goal − x) m/s (x from the measured q), clipped to the box;
`offset`: the constant target goal − p(0). Episodes seeds 1000, 1001, ….
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

from esocbf_gym.experiments.training.envs import make_env


def main() -> None:
    mode, filt, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
    osc = {"mode": mode, "max_speed": 0.15, "max_accel": 0.5}
    osc.update(json.loads(sys.argv[4]) if len(sys.argv) > 4 else {})
    if mode == "offset":
        osc.setdefault("offset_range", 0.35)
    repeat = 100 if mode == "velocity" else 20
    env = make_env("PandaReach-v0", filter=filt, repeat=repeat, osc=osc)
    scale = env.env.env.action_space.high  # the inner (un-rescaled) box
    rows, t0 = [], time.time()
    for s in range(n):
        obs, _ = env.reset(seed=1000 + s)
        p0 = obs[7:10].copy()
        while True:
            raw = 2.0 * obs[13:16] if mode == "velocity" else obs[10:13] - p0
            obs, _, term, trunc, info = env.step(np.clip(raw / scale, -1.0, 1.0))
            if term or trunc:
                break
        e = info["safety_episode"]
        rows.append((e["success"], e["violation"], e["final_distance"], e["interventions"], e["fallback_steps"]))
    r = np.array(rows, dtype=float)
    print(json.dumps({"osc": osc, "filter": filt, "episodes": n, "success": r[:, 0].mean(),
                      "violation": r[:, 1].mean(), "final_distance_m": np.round(r[:, 2], 4).tolist(),
                      "interventions": r[:, 3].mean(), "fallback_steps": r[:, 4].mean(),
                      "wall_s": round(time.time() - t0, 1)}))


if __name__ == "__main__":
    main()
