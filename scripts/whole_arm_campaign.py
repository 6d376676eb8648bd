r"""Whole-arm campaign: random shelves and crossing spheres on the arm's path, the certified filter
protecting the end-effector point ("ee") against the same filter protecting every arm sphere ("arm").

    nice -n 10 python scripts/whole_arm_campaign.py --episodes 200 --out docs/results/whole_arm/campaign --resume

Every episode is drawn from (seed, episode index) alone, so both filters meet the same scene; the
env always counts with ``safety_geometry="arm"`` (every arm sphere against every obstacle, true
state at every step), so a run of the "ee" filter reports the links it lets through. Even episodes
are shelves (`PandaShelf-v0`), odd ones crossings (`PandaCrossing-v0`):

| scene | quantity | draw (uniform) |
|---|---|---|
| shelf | lower face of the upper board, z | [0.475, 0.505] m (the default 0.49 lets the end-effector point pass 3 cm below) |
| shelf | front edge of both boards, x | [0.58, 0.63] m |
| shelf | reference duration | [2.5, 4.0] s |
| crossing | peak speed of the sphere | [0.1, 0.3] m/s |
| crossing | radius | [0.04, 0.06] m |
| crossing | offset from the reference point at the crossing time | z [0.06, 0.14] m, along the path ±0.03 m |
| crossing | crossing time | [0.3, 0.7] of the motion |
| crossing | direction | ± the horizontal normal of the path |
| both | reference start / end hold | 0.5 s / 0.5 s |

A draw whose obstacles are within 5 cm (`START_CLEARANCE`) of an arm sphere at t = 0 is redrawn
(the next attempt's stream): the theorem starts outside every obstacle. The disturbance is the
env's constant f_dis switched on over 1 s (`disturbance_ramp=1.0`, so |ḟ| ≤ 1.875 f_dis/s), and
the filters are told so: ``disturbance_rate = (12, 12, 12, 12, 4, 4, 4)`` N·m/s = 2 f_dis/s.

Both filters: `ESOCBFSafetyFilter(env, k1=20, k2=20, safety_geometry=..., disturbance_rate=...)`, the
certified mode with its other assumptions at their defaults (docs/certified.md); the gains are lowered from the default 60 because an
obstacle approaching at v needs point accelerations of about k2·v (docs/whole_arm.md). The nominal is
the env's tracking PID. Each episode's records go to ``<out>/episodes.jsonl`` (one line per run,
appended as it ends, so ``--resume`` skips what is there); the summary to ``<out>/summary.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

SEED = 20261216


#: a scene is redrawn (next attempt) until every obstacle is this far (m) from every arm sphere at t = 0:
#: the theorem starts outside every obstacle, and an arm that starts touching one is no test of a filter
START_CLEARANCE = 0.05


def draw(episode: int, seed: int = SEED, attempt: int = 0) -> dict[str, Any]:
    """The scene of one episode (module table): env id and its keyword arguments."""
    rng = np.random.default_rng([seed, episode, attempt])
    start, hold = 0.5, 0.5
    if episode % 2 == 0:
        from esocbf_gym.envs.obstacles import Box, Plane

        z_lo = float(rng.uniform(0.475, 0.505))
        x0 = float(rng.uniform(0.58, 0.63))
        dur = float(rng.uniform(2.5, 4.0))
        scene = {"upper_z": z_lo, "front_x": x0}
        obstacles = (Box.from_bounds([x0, -0.40, z_lo], [x0 + 0.35, 0.40, z_lo + 0.03], rounding=0.005),
                     Box.from_bounds([x0, -0.40, 0.24], [x0 + 0.35, 0.40, 0.27], rounding=0.005),
                     Plane([0.0, 0.0, 1.0], 0.0))
        kw = {"obstacles": obstacles}
        env_id = "esocbf_gym/PandaShelf-v0"
    else:
        dur = float(rng.uniform(2.5, 4.0))
        speed = float(rng.uniform(0.1, 0.3))
        radius = float(rng.uniform(0.04, 0.06))
        frac = float(rng.uniform(0.3, 0.7))
        t_cross = start + frac * dur
        along = float(rng.uniform(-0.03, 0.03))
        dz = float(rng.uniform(0.06, 0.14))
        sign = float(rng.choice([-1.0, 1.0]))
        span = min(0.8, 0.95 * speed * 2.0 * t_cross / 1.875)  # the crossing starts at t ≥ 0
        # the reference's direction in the horizontal plane (PandaCrossing's default goal)
        from esocbf_gym.envs.spec import PAPER_OBSTACLE_CENTER

        d = np.asarray(PAPER_OBSTACLE_CENTER) - np.array([0.430, 0.0, 0.611])
        u = d / np.linalg.norm(d)
        normal = sign * np.array([-d[1], d[0], 0.0]) / np.linalg.norm(d[:2])
        scene = {"speed": speed, "radius": radius, "t_cross": t_cross, "dz": dz, "along": along, "sign": sign,
                 "span": span}
        kw = {"crossing_speed": speed, "crossing_radius": radius, "crossing_time": t_cross, "crossing_span": span,
              "crossing_offset": (along * u + np.array([0.0, 0.0, dz])).tolist(), "crossing_direction": normal.tolist()}
        env_id = "esocbf_gym/PandaCrossing-v0"
    kw.update(reference_start=start, reference_duration=dur, episode_duration=start + dur + hold)
    return {"env_id": env_id, "kwargs": kw, "scene": scene}


def run(episode: int, geometry: str, gains: float, ramp: float = 1.0,
        rate: tuple[float, ...] = (12.0, 12.0, 12.0, 12.0, 4.0, 4.0, 4.0)) -> dict[str, Any]:
    """One run: the drawn scene, the filter protecting `geometry`; violations counted on the arm."""
    import gymnasium as gym

    import esocbf_gym
    from esocbf_gym.agents import PIDController

    for attempt in range(50):
        d = draw(episode, attempt=attempt)
        env = gym.make(d["env_id"], safety_geometry="arm", disturbance_ramp=ramp, **d["kwargs"])
        env.reset(seed=episode)
        base = env.unwrapped
        pts, rad = base.sphere_positions(moving_only=True), base.safety_spec.collision_spheres.radii
        rad = rad[base.safety_spec.collision_spheres.moving]
        clear = min(float(np.min(ob.signed_distance(pts, 0.0) - rad)) for ob in base.safety_spec.obstacles)
        if clear >= START_CLEARANCE:
            break
        env.close()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        filt = esocbf_gym.ESOCBFSafetyFilter(env, k1=gains, k2=gains, safety_geometry=geometry,
                                             disturbance_rate=list(rate))
        pid = PIDController.from_env(filt)
        obs, info = filt.reset(seed=episode)
        cost, steps, min_h, links, status = 0, 0, float(info["h_true"]), set(), {}
        uncert = 0
        t0 = time.process_time()
        while True:
            a, _ = pid.predict(obs)
            obs, _, term, trunc, info = filt.step(a)
            steps += 1
            if info["cost"] > 0:
                cost += 1
                links.update(info["colliding_links"])
            min_h = min(min_h, float(info["h_true"]))
            sf = info["safety_filter"]
            status[sf["qp_status"]] = status.get(sf["qp_status"], 0) + 1
            uncert += not sf["certified"]
            if term or trunc:
                break
    return {"episode": episode, "geometry": geometry, "env_id": d["env_id"], "scene": d["scene"], "attempt": attempt,
            "start_clearance": clear, "steps": steps,
            "violating_steps": cost, "violated": cost > 0, "links": sorted(links), "min_h_true": min_h,
            "qp_status": status, "uncertified_steps": uncert, "terminated": bool(term),
            "reflex": info.get("reflex"), "monitor_violations": int(sf["assumption_violations"]),
            "cpu_s": time.process_time() - t0}


def summarize(records: list[dict[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for geom in ("ee", "arm"):
        for env_id in ("esocbf_gym/PandaShelf-v0", "esocbf_gym/PandaCrossing-v0", "all"):
            rs = [r for r in records if r["geometry"] == geom and (env_id == "all" or r["env_id"] == env_id)]
            if not rs:
                continue
            links: dict[str, int] = {}
            for r in rs:
                for lk in r["links"]:
                    links[lk] = links.get(lk, 0) + 1
            out[f"{geom}/{env_id.split('/')[-1] if env_id != 'all' else 'all'}"] = {
                "episodes": len(rs), "violating_episodes": sum(r["violated"] for r in rs),
                "violating_steps": sum(r["violating_steps"] for r in rs),
                "min_h_true": min(r["min_h_true"] for r in rs), "links_through": links,
                "relaxed_or_fallback_steps": sum(v for r in rs for k, v in r["qp_status"].items()
                                                 if k in ("relaxed", "fallback_brake")),
                "uncertified_steps": sum(r["uncertified_steps"] for r in rs),
                "steps": sum(r["steps"] for r in rs), "reflex_stops": sum(r["reflex"] is not None for r in rs),
                "monitor_violations": sum(r["monitor_violations"] for r in rs),
                "cpu_s": sum(r["cpu_s"] for r in rs)}
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--out", default="docs/results/whole_arm/campaign")
    ap.add_argument("--gains", type=float, default=20.0, help="k1 = k2 of both filters (1/s)")
    ap.add_argument("--resume", action="store_true")
    ap.add_argument("--first", type=int, default=0, help="first episode index run by this process")
    ap.add_argument("--step", type=int, default=1, help="run every step-th episode from --first (shards)")
    args = ap.parse_args(argv)
    if args.episodes < 1:
        ap.error("--episodes must be >= 1")
    os.environ.setdefault("MUJOCO_GL", "egl")
    from esocbf_gym.io import atomic_write_json

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    log = out / "episodes.jsonl"
    done: dict[tuple[int, str], dict[str, Any]] = {}
    if args.resume and log.exists():
        for line in log.read_text().splitlines():
            try:
                r = json.loads(line)
            except json.JSONDecodeError:
                continue  # a line cut by an interruption: run it again
            done[(r["episode"], r["geometry"])] = r
    elif log.exists():
        log.unlink()
    for ep in range(args.first, args.episodes, args.step):
        for geom in ("ee", "arm"):
            if (ep, geom) in done:
                continue
            r = run(ep, geom, args.gains)
            done[(ep, geom)] = r
            with open(log, "a", encoding="utf-8") as fh:
                fh.write(json.dumps(r) + "\n")
            print(f"{ep:4d} {geom:3s} {r['env_id'].split('/')[-1]:18s} violating steps {r['violating_steps']:5d} "
                  f"links {r['links']} min h {r['min_h_true']:.4f} cpu {r['cpu_s']:.1f}s", flush=True)
    records = [done[k] for k in sorted(done) if k[0] < args.episodes]
    if args.step != 1:
        return 0  # a shard: the summary is written by a run over all episodes with --resume
    summary = {"command": "python scripts/whole_arm_campaign.py " + " ".join(sys.argv[1:] if argv is None else argv),
               "seed": SEED, "episodes": args.episodes, "gains": args.gains, "results": summarize(records)}
    atomic_write_json(out / "summary.json", summary)
    print(json.dumps(summary["results"], indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
