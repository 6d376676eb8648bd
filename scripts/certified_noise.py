"""The certified default under position noise, on the paper scenario (PandaObstacle-v0 with its
own settings): which noise bounds ε the default's construction accepts, and episodes with Gaussian
noise of std σ, the filter told ε = 5σ (the default's own rule) or left at its default ε.

    python scripts/certified_noise.py [--out results.json]

Prints one row per run: violations, min clearance, reflex, tracking RMSE, fallback steps and the
monitor's assumption violations. Results are written atomically as JSON with --out.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings


def run(sigma: float, eps: float | None, seed: int = 0) -> dict:
    import gymnasium as gym

    import esocbf_gym  # noqa: F401  (registers the envs)
    from esocbf_gym import ESOCBFSafetyFilter
    from esocbf_gym.agents import PIDController
    from esocbf_gym.experiments.evaluation import rollout

    env = gym.make("esocbf_gym/PandaObstacle-v0", observation_noise=sigma)
    kw = {} if eps is None else {"noise_bound": eps}
    rec: dict = {"sigma": sigma, "noise_bound": eps}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            filt = ESOCBFSafetyFilter(env, **kw)
        except ValueError as exc:
            rec.update(outcome="rejected", message=str(exc)[:300])
            return rec
        stats, arrays = rollout(filt, PIDController.from_env(filt), seed=seed)
    rec.update(outcome="ok", violations=stats.violations, min_clearance_m=stats.min_distance,
               reflex=stats.reflex, rmse_m=stats.tracking_rmse, fallback_steps=stats.fallback_steps,
               steps=stats.steps, warnings=sorted({str(w.message)[:160] for w in caught}))
    del arrays
    return rec


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=None, help="write the rows as JSON here")
    ap.add_argument("--sigmas", default="0,1e-6,5e-6,1e-5,2e-5",
                    help="comma-separated noise std values (rad)")
    ap.add_argument("--eps", default="5e-5,1e-4,2e-4,5e-4,1e-3",
                    help="comma-separated noise bounds to try at construction (rad)")
    a = ap.parse_args(argv)
    rows = []
    for s in (float(x) for x in a.sigmas.split(",")):
        rows.append(run(s, None))
        print(json.dumps({k: v for k, v in rows[-1].items() if k != "warnings"}), flush=True)
    for e in (float(x) for x in a.eps.split(",")):
        rows.append(run(e / 5.0, e))
        print(json.dumps({k: v for k, v in rows[-1].items() if k != "warnings"}), flush=True)
    if a.out:
        from esocbf_gym.io import atomic_write_json

        atomic_write_json(a.out, rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
