"""Render a frame strip of the paper's scenario, unfiltered (top row) and filtered (bottom row).

Headless (EGL): the same PID (`PIDController.from_env`) drives `esocbf_gym/PandaObstacle-v0`
without and with `ESOCBFSafetyFilter` (the default configuration unless --config is given); at
each time of --times both episodes are rendered from the same camera, with the obstacle sphere in
red and the end-effector's true path so far as small dots (cyan: outside the sphere, yellow:
inside). The strip is written as a palette PNG (small enough for the README).

    MUJOCO_GL=egl python scripts/render_strip.py --out docs/img/episode_strip.png
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported: headless rendering

import numpy as np

DEFAULT_TIMES = (4.6, 5.0, 5.4, 5.8, 6.4)  # s: approach, passage, after (the reference starts at 3 s)
DOT_EVERY = 20  # control steps between two dots of the path (20 ms)


def _camera(lookat: np.ndarray, distance: float, azimuth: float, elevation: float):
    import mujoco

    cam = mujoco.MjvCamera()
    cam.lookat[:] = lookat
    cam.distance, cam.azimuth, cam.elevation = distance, azimuth, elevation
    return cam


def _add_sphere(scene, pos: np.ndarray, radius: float, rgba: tuple[float, float, float, float]) -> None:
    import mujoco

    if scene.ngeom >= scene.maxgeom:
        return
    mujoco.mjv_initGeom(scene.geoms[scene.ngeom], mujoco.mjtGeom.mjGEOM_SPHERE, np.array([radius, 0.0, 0.0]),
                        np.asarray(pos, float), np.eye(3).ravel(), np.asarray(rgba, np.float32))
    scene.ngeom += 1


def run_episode(filtered: bool, times: list[float], size: tuple[int, int], view: dict, config: str | None,
                arm_alpha: float = 0.35):
    """One episode; returns the frames at `times` (H, W, 3 uint8 each), the violation count and
    the minimum distance (m) of the true end-effector point to the sphere's surface."""
    import gymnasium as gym
    import mujoco

    import esocbf_gym  # noqa: F401  (registers the environments)
    from esocbf_gym import ESOCBFSafetyFilter
    from esocbf_gym.agents import PIDController

    env = gym.make("esocbf_gym/PandaObstacle-v0")
    if filtered:
        env = ESOCBFSafetyFilter(env, config)
    pid = PIDController.from_env(env)
    obs, info = env.reset(seed=0)
    base = env.unwrapped
    (centre, radius), = [(np.asarray(o.center, float), float(o.radius)) for o in base.safety_spec.obstacles]
    model, data = base.model, base.data
    ee = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "ee")  # resolved once
    renderer = mujoco.Renderer(model, size[1], size[0])
    cam = _camera(centre, **view)
    dt = base.safety_spec.dt
    todo = sorted(times)
    frames, path, k = [], [], 0
    violations, min_dist = 0, np.inf
    try:
        while True:  # the whole episode, so that the counts are the episode's (as esocbf-gym demo's)
            t = k * dt
            p = data.site_xpos[ee].copy()
            dist = float(np.linalg.norm(p - centre) - radius)
            min_dist = min(min_dist, dist)
            violations += info["cost"] > 0  # the env's true-state flag
            if k % DOT_EVERY == 0:
                path.append((p, dist < 0))
            while todo and t >= todo[0] - 1e-9:
                renderer.update_scene(data, camera=cam)
                scene = renderer.scene
                for g in range(scene.ngeom):  # a translucent arm: the sphere and the path behind the hand show
                    if scene.geoms[g].category == int(mujoco.mjtCatBit.mjCAT_DYNAMIC):
                        scene.geoms[g].rgba[3] = min(scene.geoms[g].rgba[3], arm_alpha)
                _add_sphere(renderer.scene, centre, radius, (0.9, 0.1, 0.1, 0.55))
                for q, inside in path:
                    _add_sphere(renderer.scene, q, 0.003, (1.0, 0.9, 0.0, 1.0) if inside else (0.1, 0.85, 1.0, 1.0))
                frames.append(renderer.render().copy())
                todo.pop(0)
            action, _ = pid.predict(obs)
            obs, _, terminated, truncated, info = env.step(action)
            k += 1
            if terminated or truncated:
                break
        if todo:
            raise ValueError(f"--times: {todo} s lie beyond the episode's end ({k * dt:g} s)")
    finally:
        renderer.close()
        env.close()
    return frames, int(violations), min_dist


def compose(rows: list[tuple[str, list[np.ndarray]]], times: list[float], out: Path, colors: int) -> None:
    """Frames in a grid, a label band above each row and the time in each frame; a palette PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from PIL import Image

    h, w = rows[0][1][0].shape[:2]
    band = 22  # pixels of the label band above each row
    ncol, nrow = len(times), len(rows)
    dpi = 100
    H = nrow * (h + band)
    fig = plt.figure(figsize=(ncol * w / dpi, H / dpi), dpi=dpi)
    for r, (label, frames) in enumerate(rows):
        top = 1 - r * (h + band) / H
        fig.text(0.005, top - 0.5 * band / H, label, fontsize=10, va="center", ha="left")
        for c, img in enumerate(frames):
            ax = fig.add_axes([c / ncol, top - (h + band) / H, 1 / ncol, h / H])
            ax.imshow(img)
            ax.set_axis_off()
            ax.text(0.03, 0.05, f"t = {times[c]:.1f} s", transform=ax.transAxes, fontsize=8, color="white")
    tmp = out.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=dpi)
    plt.close(fig)
    img = Image.open(tmp).convert("RGB").quantize(colors=colors, method=Image.Quantize.MEDIANCUT)
    img.save(out, optimize=True)
    tmp.unlink()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("docs/img/episode_strip.png"), help="PNG to write")
    p.add_argument("--times", type=float, nargs="+", default=list(DEFAULT_TIMES), help="frame times, s")
    p.add_argument("--size", type=int, nargs=2, default=(240, 180), metavar=("W", "H"), help="frame size, pixels")
    p.add_argument("--config", default=None, help="FilterConfig YAML for the filtered run (default: FilterConfig())")
    p.add_argument("--distance", type=float, default=0.35, help="camera distance to the obstacle, m")
    p.add_argument("--azimuth", type=float, default=-37.0, help="camera azimuth, degrees")
    p.add_argument("--elevation", type=float, default=-40.0, help="camera elevation, degrees")
    p.add_argument("--arm-alpha", type=float, default=0.25, help="opacity of the arm's geoms (0-1)")
    p.add_argument("--colors", type=int, default=96, help="palette size of the PNG")
    args = p.parse_args(argv)
    if any(t < 0 for t in args.times):
        p.error("--times: every time must be >= 0 s")
    view = {"distance": args.distance, "azimuth": args.azimuth, "elevation": args.elevation}
    rows = []
    for filtered in (False, True):
        frames, violations, min_dist = run_episode(filtered, args.times, tuple(args.size), view, args.config,
                                                       args.arm_alpha)
        name = "ESO-CBF filter" + (f" ({args.config})" if args.config else " (default)") if filtered else "no filter"
        print(f"{name}: {violations} violation steps, min distance {1e3 * min_dist:.1f} mm")
        rows.append((f"{name}: {violations} steps inside the sphere, closest {1e3 * min_dist:+.1f} mm from its surface",
                     frames))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    compose(rows, sorted(args.times), args.out, args.colors)
    print(f"wrote {args.out} ({args.out.stat().st_size / 1024:.0f} KB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
