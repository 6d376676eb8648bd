"""PPO-Lagrangian's multiplier, the cost-penalised reward, SAC learning from the applied action, and
tiny-budget training runs of every new option (end-effector interface, intervention penalty,
ppo-lag, applied actions in SAC's buffer)."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

from esocbf_gym.cli import main  # noqa: E402
from esocbf_gym.experiments.training.lagrangian import (VecCostPenalty, applied_action_sac,  # noqa: E402
                                                        lagrange_update)

PPO_TINY = ["--algo-kwarg", "n_steps=64", "--algo-kwarg", "batch_size=32", "--algo-kwarg", "n_epochs=2"]
SAC_TINY = ["--algo-kwarg", "learning_starts=32", "--algo-kwarg", "batch_size=32",
            "--algo-kwarg", "buffer_size=2000"]


def test_lagrange_update_is_projected_gradient_ascent():
    assert lagrange_update(1.0, 30.0, 10.0, 0.05) == pytest.approx(2.0)  # 1 + 0.05 (30 − 10)
    assert lagrange_update(1.0, 0.0, 10.0, 0.05) == pytest.approx(0.5)   # below the limit: decays
    assert lagrange_update(0.2, 0.0, 10.0, 0.05) == 0.0                  # projected onto λ ≥ 0
    assert lagrange_update(0.7, math.nan, 10.0, 0.05) == 0.7             # no episode ended: unchanged
    with pytest.raises(ValueError, match="lr"):
        lagrange_update(0.0, 1.0, 0.0, -1.0)


def test_lagrange_multiplier_converges_where_the_cost_meets_the_limit():
    # A policy whose episode cost falls as 100 / (1 + λ): the constraint J_c = 20 binds at λ* = 4.
    lam = 0.0
    for _ in range(3000):
        lam = lagrange_update(lam, 100.0 / (1.0 + lam), 20.0, 0.01)
    assert lam == pytest.approx(4.0, abs=1e-3)
    # A cost already under the limit keeps the multiplier at 0 (the constraint is inactive).
    lam = 3.0
    for _ in range(100):
        lam = lagrange_update(lam, 5.0, 20.0, 0.01)
    assert lam == 0.0


class _CostEnv(gym.Env):
    """Reward 1 per step, info cost_sum scripted (3 on odd steps)."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (1,))
    action_space = gym.spaces.Box(-1.0, 1.0, (1,))

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.k = 0
        return np.zeros(1, np.float32), {}

    def step(self, action):
        self.k += 1
        info = {"cost_sum": 3.0 if self.k % 2 else 0.0, "cost": 1.0 if self.k % 2 else 0.0,
                "applied_action": np.array([0.25])}
        return np.zeros(1, np.float32), 1.0, False, self.k >= 10, info


def test_vec_cost_penalty_subtracts_multiplier_times_cost():
    from stable_baselines3.common.vec_env import DummyVecEnv

    venv = VecCostPenalty(DummyVecEnv([_CostEnv, _CostEnv]), multiplier=0.5)
    venv.reset()
    rewards = []
    for _ in range(4):
        _, r, _, _ = venv.step(np.zeros((2, 1), np.float32))
        rewards.append(r.copy())
    np.testing.assert_allclose(np.array(rewards)[:, 0], [1 - 0.5 * 3, 1, 1 - 0.5 * 3, 1])
    venv.multiplier = 2.0
    _, r, _, _ = venv.step(np.zeros((2, 1), np.float32))
    np.testing.assert_allclose(r, [1 - 2.0 * 3] * 2)


def test_sac_stores_the_applied_action():
    from stable_baselines3.common.vec_env import DummyVecEnv

    cls = applied_action_sac()
    model = cls("MlpPolicy", DummyVecEnv([_CostEnv]), learning_starts=1000, buffer_size=100, seed=0)
    model.store_applied = True
    model.learn(40)
    stored = model.replay_buffer.actions[: model.replay_buffer.pos]
    np.testing.assert_allclose(stored, 0.25, atol=1e-7)
    plain = cls("MlpPolicy", DummyVecEnv([_CostEnv]), learning_starts=1000, buffer_size=100, seed=0)
    plain.learn(40)
    assert not np.allclose(plain.replay_buffer.actions[: plain.replay_buffer.pos], 0.25)


def _train(out: Path, *extra: str) -> int:
    return main(["train", "--env", "PandaReach-v0", "--out", str(out), "--seed", "0", "--no-progress", *extra])


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_tiny_ppo_lagrangian_run_updates_and_resumes_the_multiplier(tmp_path):
    out = tmp_path / "lag"
    args = ["--algo", "ppo-lag", "--filter", "none", "--interface", "ee", "--cost-limit", "0",
            "--lagrange-lr", "0.01", "--lagrange-init", "0.5", "--checkpoint-every", "128", *PPO_TINY]
    # The straight path always runs through the obstacle here: costs are certain.
    args += ["--env-kwarg", "goal_distance=[0.25, 0.3]"]
    assert _train(out, "--timesteps", "256", *args) == 0
    cfg = yaml.safe_load((out / "config.yaml").read_text())
    assert cfg["algo"] == "ppo-lag" and cfg["interface"] == "ee" and cfg["osc"]["max_speed"] > 0
    assert cfg["cost_limit"] == 0.0 and cfg["lagrange_init"] == 0.5
    rows = _rows(out / "episodes.csv")
    lams = [float(r["lagrange_multiplier"]) for r in rows]
    saved = json.loads((out / "lagrange.json").read_text())
    costs = [float(r["cost"]) for r in rows]
    # λ moves only by η·(Ĵ_c − 0) ≥ 0 per rollout: it never falls below its initial value, and
    # rises exactly when an episode had a cost.
    assert all(lam >= 0.5 for lam in lams) and saved["multiplier"] >= 0.5
    if any(c > 0 for c in costs):
        assert saved["multiplier"] > 0.5
    assert _train(out, "--timesteps", "384", "--resume", *args) == 0
    again = json.loads((out / "lagrange.json").read_text())
    assert again["num_timesteps"] >= 384 and again["multiplier"] >= saved["multiplier"]


def test_tiny_filtered_ee_run_with_intervention_penalty_and_compare(tmp_path, capsys):
    out = tmp_path / "ee_f"
    assert _train(out, "--algo", "ppo", "--filter", "eso-cbf", "--interface", "ee", "--intervention-penalty", "1.0",
                  "--timesteps", "128", *PPO_TINY) == 0
    rows = _rows(out / "episodes.csv")
    assert rows and {"intervention_penalty", "fallback_steps", "start_steps", "interventions"} <= set(rows[0])
    assert any(float(r["intervention_penalty"]) > 0 for r in rows) == any(int(r["interventions"]) > 0 for r in rows)
    assert main(["compare", str(out), "--episodes", "1", "--no-pid", "--no-plots", "--out", str(tmp_path / "cmp"),
                 "--max-steps", "10"]) == 0
    table = capsys.readouterr().out
    assert "EE target, intervention penalty 1" in table and "trained with filter" in table
    cmp_rows = _rows(tmp_path / "cmp" / "compare.csv")
    need = {"controller", "deployed", "success", "violation", "J_r", "J_c", "success_rate", "train_cost_rate",
            "train_violation_share", "J_r_ci95"}
    assert need <= set(cmp_rows[0])
    train_cost = sum(float(r["cost"]) for r in rows) / sum(float(r["sim_steps"]) for r in rows)
    assert float(cmp_rows[0]["train_cost_rate"]) == pytest.approx(train_cost)


def test_tiny_sac_run_with_applied_actions(tmp_path):
    out = tmp_path / "sac"
    assert _train(out, "--algo", "sac", "--filter", "eso-cbf", "--interface", "ee", "--store-applied",
                  "--timesteps", "64", *SAC_TINY) == 0
    from stable_baselines3 import SAC  # noqa: F401  (the run's class is SB3's SAC underneath)

    model = applied_action_sac().load(str(out / "model.zip"))
    assert model.store_applied is True


def test_bad_safe_rl_options_are_usage_errors(tmp_path, capsys):
    assert main(["train", "--out", str(tmp_path / "x"), "--intervention-penalty", "-1"]) == 2
    assert "--intervention-penalty" in capsys.readouterr().err
    assert main(["train", "--out", str(tmp_path / "y"), "--algo", "ppo", "--store-applied", "--timesteps", "10"]) == 2
    assert "--store-applied" in capsys.readouterr().err
    assert main(["train", "--out", str(tmp_path / "z"), "--interface", "ee", "--joint-pd", "on",
                 "--timesteps", "10"]) == 2
