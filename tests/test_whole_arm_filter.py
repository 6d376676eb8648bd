"""Whole-arm filtering: the wrapper reads the spec's collision spheres and obstacles, the compiled
certified step agrees with the Python one on the pairs (moving sphere included), the pruning never
drops a row that would be active, copies and the batched paths, and the arm protected where the
end-effector point alone lets a link through."""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import esocbf_gym
from esocbf_gym.agents import PIDController
from esocbf_gym.safety import pair_rows
from esocbf_gym.safety.pair_rows import implied_rows

sys.path.insert(0, str(Path(__file__).resolve().parent))
from helpers import assert_a_copy_steps_as_the_original  # noqa: E402

# a crossing early in a short episode: the pairs are active within 2 s
CROSS = dict(reference_start=0.3, reference_duration=1.8, episode_duration=2.4, crossing_time=1.2,
             crossing_span=0.3, crossing_speed=0.3)
PAPER = dict(margin="paper", start="pass", omega=(20, 10, 20, 10, 5, 5, 5), k1=10.0, k2=5.0)


def _episode(env, steps=None):
    pid = PIDController.from_env(env)
    obs, _ = env.reset(seed=0)
    out = {"u": [], "status": [], "cost": 0.0, "pruned": []}
    k = 0
    while True:
        a, _ = pid.predict(obs)
        obs, _, term, trunc, info = env.step(a)
        out["u"].append(info["safety_filter"]["u_safe"])
        out["status"].append(info["safety_filter"]["qp_status"])
        out["cost"] += info["cost"]
        out["pruned"].append(env.core.pair_barrier.n_pruned)
        k += 1
        if term or trunc or (steps is not None and k >= steps):
            break
    out["u"] = np.array(out["u"])
    return out


def test_the_wrapper_reads_the_spheres_and_obstacles_of_the_spec():
    env = esocbf_gym.ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaShelf-v0"))
    spheres = env.unwrapped.safety_spec.collision_spheres
    pb = env.core.pair_barrier
    assert pb.n_pairs == len(spheres.moving) * 3
    assert pb.links == tuple(spheres.links[i] for i in spheres.moving)
    assert env.kernels  # the certified default runs compiled with the pairs
    # the point only, against the same boxes and plane
    ee = esocbf_gym.ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaShelf-v0"), safety_geometry="ee")
    assert ee.core.pair_barrier.n_pairs == 3 and ee.core.pair_barrier.links == ("ee",)
    # the paper mode covers them on the Python path, and says so
    paper = esocbf_gym.ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaShelf-v0"), kernels=False, **PAPER)
    assert paper.core.pair_barrier.n_pairs == len(spheres.moving) * 3
    with pytest.raises(ValueError, match="paper mode's whole-arm pair rows"):
        esocbf_gym.ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaShelf-v0"), kernels=True, **PAPER)
    with pytest.raises(ValueError, match="safety_geometry"):
        esocbf_gym.ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaObstacle-v0"), safety_geometry="arm")
    with pytest.raises(ValueError, match="sound"):
        esocbf_gym.ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaShelf-v0"), margin="sound", delay=0.0)


def test_compiled_certified_step_agrees_with_the_python_step_on_a_moving_sphere():
    make = lambda kernels: esocbf_gym.ESOCBFSafetyFilter(  # noqa: E731
        gym.make("esocbf_gym/PandaCrossing-v0", **CROSS), k1=20.0, k2=20.0, kernels=kernels)
    fast, slow = make(None), make(False)
    assert fast.kernels and not slow.kernels
    a, b = _episode(fast), _episode(slow)
    assert a["status"] == b["status"]
    assert sum(s != "unconstrained" for s in a["status"]) > 50  # the pairs' rows acted
    np.testing.assert_allclose(a["u"], b["u"], atol=1e-6, rtol=0)
    assert a["pruned"] == b["pruned"]


def test_the_pruning_never_drops_a_row_that_would_be_active(monkeypatch):
    """Python path with every row kept: at every step the rows `implied_rows` would drop hold strictly
    at the QP's solution, and the QP on the kept rows alone has the same solution."""
    from esocbf_gym.safety.qp import SafetyQP

    seen = {"steps": 0, "dropped": 0, "kept_active": 0, "compared": 0}
    stash = {}

    def record(self, A, b, w, lo, hi, scale=None):
        R = w.shape[0] * (1 if scale is None else len(scale))
        stash["mask"] = implied_rows(w, b[:R], lo, hi, scale)
        stash["A"], stash["b"] = A.copy(), b.copy()
        self.n_pruned = 0
        return np.zeros(R, dtype=bool)

    monkeypatch.setattr(pair_rows.PairBarrier, "drop_implied", record)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        env = esocbf_gym.ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaCrossing-v0", **CROSS), k1=20.0, k2=20.0,
                                            kernels=False)
    tau = env.core.torque_limits
    pid = PIDController.from_env(env)
    obs, _ = env.reset(seed=0)
    while True:
        a, _ = pid.predict(obs)
        obs, _, term, trunc, info = env.step(a)
        sf = info["safety_filter"]
        u = sf["u_safe"]
        if "mask" in stash:
            m = stash.pop("mask")
            A, b = stash["A"], stash["b"]
            R = m.size
            slack = A[:R] @ u - b[:R]
            assert np.all(slack[m] > 0.0)
            seen["steps"] += 1
            seen["dropped"] += int(m.sum())
            seen["kept_active"] += int(np.sum(np.abs(slack[~m]) < 1e-6))
            if sf["qp_status"] in ("fast_path", "optimal"):
                keep = np.ones(A.shape[0], dtype=bool)
                keep[:R] = ~m
                res = SafetyQP(env.core.n, int(keep.sum()), -tau, tau).solve(sf["u_nom"], A[keep], b[keep])
                np.testing.assert_allclose(res.u, u, atol=1e-6 * (1.0 + np.max(np.abs(u))), rtol=0)
                seen["compared"] += 1
        if term or trunc:
            break
    assert seen["dropped"] > 0.9 * seen["steps"] * 2  # most rows are dropped ...
    assert seen["kept_active"] > 0 and seen["compared"] > 100  # ... and some kept ones were active


def test_arm_filter_keeps_every_link_out_where_the_point_filter_lets_one_through():
    """The campaign's gains (k1 = k2 = 20, docs/whole_arm.md); with the default 60 this faster shelf
    leaves the QP infeasible near the lower board and link7 goes 0.1 mm in (50 steps)."""
    kw = dict(reference_start=0.5, reference_duration=3.0, episode_duration=4.0)
    ee = _episode(esocbf_gym.ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaShelf-v0", **kw), safety_geometry="ee",
                                                k1=20.0, k2=20.0))
    arm = _episode(esocbf_gym.ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaShelf-v0", **kw), k1=20.0, k2=20.0))
    assert ee["cost"] > 100
    assert arm["cost"] == 0.0


def test_a_copy_of_a_whole_arm_filter_steps_as_the_original():
    env = esocbf_gym.ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaCrossing-v0", **CROSS), k1=20.0, k2=20.0)
    assert_a_copy_steps_as_the_original(env, warm=900, compare=200)


def test_the_fused_batched_filter_refuses_pairs_and_the_certified_batch_runs_them():
    from esocbf_gym.filter.batched import BatchedSafetyFilter
    from esocbf_gym.filter.certified_batch import CertifiedBatch

    paper = esocbf_gym.ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaShelf-v0"), kernels=False, **PAPER)
    with pytest.raises(ValueError, match="compiled path"):
        BatchedSafetyFilter(paper, 2)
    cert = esocbf_gym.ESOCBFSafetyFilter(gym.make("esocbf_gym/PandaShelf-v0"))
    batch = CertifiedBatch(cert, 2)
    assert all(c.pair_barrier is not None and c.pair_barrier.n_pairs == cert.core.pair_barrier.n_pairs
               for c in batch.cores)
