"""Gymnasium wrappers that let an RL agent act through the ESO-CBF safety filter.

The filter (`esocbf_gym.ESOCBFSafetyFilter`) works on joint torques (N·m) at the simulator rate
(1 kHz on the project's Panda envs). A policy usually wants a normalised action in [−1, 1], a lower
control rate and, for reaching, joint targets rather than raw torques. The stack used by
`esocbf-gym train` is, from the agent inwards::

    RescaleAction(−1, 1) → ActionRepeat(repeat) → JointTargetPD → ESOCBFSafetyFilter → env

* `gymnasium.wrappers.RescaleAction` maps the agent's [−1, 1] box onto the inner action space;
* `ActionRepeat` holds one agent action for `repeat` simulator steps (repeat 20 at dt = 1 ms is a
  50 Hz policy) and aggregates rewards, costs and the filter's diagnostics over the substeps;
* `JointTargetPD` (optional) turns a joint target into a torque *inside* the repeat, i.e. at 1 kHz,
  with a finite-difference velocity estimate and the controller-side gravity model, so that the
  filter below still sees (and corrects) torques;
* the filter re-solves its QP on every 1 ms substep.

`SafetyEpisodeStats` (outermost, or anywhere above `ActionRepeat`) sums the per-step quantities into
one record per episode (`info["safety_episode"]` on the final step); the training CSV and the
`compare` evaluation both read that record, so they count the same things.

All wrappers are thin: they keep only per-episode state, cleared in `reset`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

__all__ = [
    "QP_STATUS_RANK",
    "worst_qp_status",
    "ActionRepeat",
    "JointTargetPD",
    "EndEffectorTargetOSC",
    "operational_space_acceleration",
    "SafetyEpisodeStats",
    "InterventionPenalty",
    "AppliedAction",
    "normalized_correction",
]

#: Severity order of the filter's `qp_status` values (higher is worse). Statuses not listed rank
#: above all of these: an unknown status is treated as the most severe rather than hidden.
QP_STATUS_RANK: dict[str, int] = {
    "reset": 0,
    "unconstrained": 1,
    "fast_path": 2,
    "optimal": 3,
    "pass": 4,
    "hold": 5,
    "relaxed": 6,
    "invalid_input": 7,
    "fallback_brake": 8,
    "relaxed_limits": 9,
}

#: Statuses that mean the exact QP was not solved (same set as `esocbf_gym.experiments.evaluation`).
FALLBACK_STATUSES = ("relaxed_limits", "relaxed", "fallback_brake", "invalid_input")


def worst_qp_status(statuses: Sequence[str]) -> str:
    """The most severe status of `statuses` according to `QP_STATUS_RANK` ("" if empty)."""
    worst, rank = "", -1
    for s in statuses:
        r = QP_STATUS_RANK.get(s, len(QP_STATUS_RANK))
        if r > rank:
            worst, rank = s, r
    return worst


def _box(space: gym.Space, name: str) -> gym.spaces.Box:
    if not isinstance(space, gym.spaces.Box):
        raise ValueError(f"{name} needs a Box action space, got {type(space).__name__}")
    return space


def _torque_interface(env: gym.Env, name: str) -> tuple[Any, int, np.ndarray, np.ndarray]:
    """(safety_spec, n joints, torque low, torque high (N·m)) of an env whose action is the joint
    torque, for a wrapper `name` that turns another action into it."""
    spec = getattr(env.unwrapped, "safety_spec", None)
    if spec is None:
        raise ValueError(f"{name} needs env.unwrapped.safety_spec (model file, dt, q slice, limits)")
    n = int(spec.n_joints)
    inner = _box(env.action_space, name)
    if inner.shape != (n,):
        raise ValueError(f"inner action space must have shape ({n},), got {inner.shape}")
    return spec, n, np.asarray(inner.low, dtype=np.float64), np.asarray(inner.high, dtype=np.float64)


# ---------------------------------------------------------------------------------------------
class ActionRepeat(gym.Wrapper):
    """Repeat each action for `repeat` inner steps and aggregate what happened.

    With the project's envs (dt = 1 ms) ``repeat=20`` makes the agent act at 50 Hz while the
    filter underneath re-solves on every 1 ms substep. The loop stops early when a substep
    terminates or truncates.

    Aggregation of the substeps' outputs
    ------------------------------------
    | output | aggregated as |
    |---|---|
    | reward | sum |
    | terminated / truncated | of the last substep taken |
    | observation, other info keys | of the last substep |
    | info["cost"] | 1.0 if any substep had cost > 0, else 0.0 |
    | info["cost_sum"] | sum of the substeps' costs (cost·substep, unitless count for 0/1 costs) |
    | info["violation_steps"] | number of substeps with cost > 0 |
    | info["substeps"] | number of inner steps taken (≤ repeat) |
    | info["applied_action"] | mean over the substeps (when the inner layer reports it) |
    | info["safety_filter"] | last substep's dict (h_hat, psi1, z_hat, u_safe, …), plus the fields below |

    Filter fields replaced or added (only if the inner env reports ``info["safety_filter"]``):
    ``intervened`` (any substep, bool), ``interventions`` (substeps with an intervention),
    ``fallback_steps`` (substeps with relaxed / brake / invalid-input status), ``start_steps``
    (substeps in the start phase), ``qp_status`` (worst by `QP_STATUS_RANK`), ``qp_status_last``,
    ``solve_time_s`` (max over substeps, s), ``solve_time_s_sum`` (s).
    """

    def __init__(self, env: gym.Env, repeat: int) -> None:
        super().__init__(env)
        if isinstance(repeat, bool) or not isinstance(repeat, (int, np.integer)) or repeat < 1:
            raise ValueError(f"repeat must be an integer >= 1, got {repeat!r}")
        self.repeat = int(repeat)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        return self.env.reset(seed=seed, options=options)

    def step(self, action: Any):
        total_reward = 0.0
        cost_sum = 0.0
        violation_steps = 0
        interventions = fallback = start = 0
        statuses: list[str] = []
        solve_max = solve_sum = 0.0
        have_filter = False
        terminated = truncated = False
        obs: Any = None
        info: dict[str, Any] = {}
        applied_sum: np.ndarray | None = None
        pen_sum = 0.0
        k = 0
        for k in range(1, self.repeat + 1):
            obs, reward, terminated, truncated, info = self.env.step(action)
            total_reward += float(reward)
            pen_sum += float(info.get("intervention_penalty", 0.0))
            applied = info.get("applied_action")
            if applied is not None:
                applied_sum = np.array(applied, dtype=np.float64) if applied_sum is None else applied_sum + applied
            c = float(info.get("cost", 0.0))
            cost_sum += c
            violation_steps += int(c > 0.0)
            sf = info.get("safety_filter")
            if sf is not None:
                have_filter = True
                interventions += int(bool(sf.get("intervened", False)))
                status = str(sf.get("qp_status", ""))
                statuses.append(status)
                fallback += int(status in FALLBACK_STATUSES)
                start += int(sf.get("phase") == "start")
                t = float(sf.get("solve_time_s", 0.0))
                solve_max = max(solve_max, t)
                solve_sum += t
            if terminated or truncated:
                break
        info = dict(info)
        info["cost"] = 1.0 if violation_steps > 0 else 0.0
        info["cost_sum"] = cost_sum
        info["violation_steps"] = violation_steps
        info["substeps"] = k
        if applied_sum is not None:
            info["applied_action"] = applied_sum / k
        if "intervention_penalty" in info:
            info["intervention_penalty_sum"] = pen_sum
        if have_filter:
            sf = dict(info["safety_filter"])
            sf["qp_status_last"] = sf.get("qp_status", "")
            sf.update(
                intervened=interventions > 0,
                interventions=interventions,
                fallback_steps=fallback,
                start_steps=start,
                qp_status=worst_qp_status(statuses),
                solve_time_s=solve_max,
                solve_time_s_sum=solve_sum,
            )
            info["safety_filter"] = sf
        return obs, total_reward, terminated, truncated, info


# ---------------------------------------------------------------------------------------------
class JointTargetPD(gym.Wrapper):
    """Joint-target action → computed-torque PD, evaluated at the inner (1 kHz) rate.

    The action is a joint target q_target (rad). Inside, every simulator step:

    1. a setpoint generator moves (q_sp, q̇_sp, q̈_sp) towards q_target as a critically damped
       second-order filter of bandwidth `target_bandwidth` (rad/s), with q̈_sp clipped to
       `max_accel`·q̈_max and q̇_sp to `max_speed`·q̇_max of the spec — the Panda's reflexes stop
       the episode above q̈_max (as low as 7.5 rad/s²), so a step in the target must not become a
       step in torque;
    2. u = G(q) + M(q) (q̈_sp + K_p ∘ (q_sp − q) + K_d ∘ (q̇_sp − q̇_est)), clipped to the torque
       box (N·m). Mapping the PD through M(q) decouples the joints: with a diagonal PD the
       shoulder torques alone push the light wrist joints past their acceleration reflex.

    q is the *measured* joint position (rad, ``safety_spec.q_from_obs``); G(q) (N·m) and M(q)
    (kg·m²) come from the controller-side Pinocchio model
    (`esocbf_gym.models.robot_model.PinocchioRobotModel(spec.model_path, spec.ee_frame)`), never from
    the simulator; q̇_est (rad/s) is not the simulator's velocity either: a finite difference of
    consecutive measured q, low-pass filtered with time constant `velocity_tau` (s), or with
    ``velocity="eso"`` the filter's ẑ2 (``info["safety_filter"]["z_hat"][1]``, which needs the
    filter inside this wrapper).

    Gains are in acceleration units: K_p = ω² (1/s²), K_d = 2ω (1/s), a critically damped loop
    per joint with `bandwidth` ω (rad/s; the wrist's high values reject the env's default
    disturbance). Explicit `kp` (1/s²) / `kd` (1/s) override them.

    Anti-windup (`reset_on_intervention`): when the torque actually applied, u_a, differs from the
    PD's, the setpoint is re-initialised so that the PD would have produced u_a (bumpless
    transfer): q̇_sp ← q̇_est, q_sp ← q + K_p⁻¹ M(q)⁻¹(u_a − G(q)). With "start" (default) this
    happens while the filter underneath is in its start phase (``info["safety_filter"]["phase"] ==
    "start"`` and ``intervened``, u_a = ``u_safe``: the arm is held) and when the PD's own output
    saturates; with "any" (or True) on every filter intervention; False disables it.
    Without it the setpoint keeps running towards the target while the filter holds the arm, and
    the accumulated error becomes a saturated torque step — a reflex stop — the moment the filter
    lets go; resetting to q_sp ← q instead drops the part of the error that was holding the arm
    against the (unmodelled) disturbance, which is a torque step as well. "any" is not the default
    because re-initialising on every barrier/limit-row intervention hands the setpoint to the
    filter: in closed loop the two then drove the joint accelerations to the filter's acceleration
    rows (0.8 q̈max) with random targets, against ≤ 0.55 q̈max unfiltered; with "start" the PD keeps
    its own setpoint through short interventions.

    Parameters
    ----------
    target : "offset" (default): the action is an offset (rad) from the episode's initial
        measured posture q(0), in ±`offset_range`; "absolute": the posture itself, in the spec's
        joint range [q_min, q_max].

    Adds ``info["joint_pd"] = {"target", "setpoint" (rad), "torque" (N·m), "qd_est" (rad/s),
    "setpoint_reset" (bool)}``.
    """

    #: PD bandwidths for the Panda (rad/s), the same split as `PIDController.from_env`.
    PANDA_BANDWIDTH = (20.0, 20.0, 20.0, 20.0, 40.0, 40.0, 60.0)

    def __init__(
        self,
        env: gym.Env,
        kp: float | Sequence[float] | None = None,
        kd: float | Sequence[float] | None = None,
        *,
        bandwidth: float | Sequence[float] = PANDA_BANDWIDTH,
        target: str = "offset",
        offset_range: float | Sequence[float] = 0.5,
        target_bandwidth: float = 6.0,
        max_accel: float = 0.3,
        max_speed: float = 0.5,
        velocity: str = "fd",
        velocity_tau: float = 0.003,
        gravity: bool = True,
        reset_on_intervention: bool | str = "start",
    ) -> None:
        super().__init__(env)
        spec, n, self.torque_low, self.torque_high = _torque_interface(env, "JointTargetPD")
        self._spec = spec
        self.n = n
        if target not in ("offset", "absolute"):
            raise ValueError(f"target must be 'offset' or 'absolute', got {target!r}")
        if velocity not in ("fd", "eso"):
            raise ValueError(f"velocity must be 'fd' or 'eso', got {velocity!r}")
        for name, val in (("velocity_tau", velocity_tau), ("target_bandwidth", target_bandwidth),
                          ("max_accel", max_accel), ("max_speed", max_speed)):
            if not (isinstance(val, (int, float)) and math.isfinite(val) and val >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {val!r}")
        if target_bandwidth <= 0 or max_accel <= 0 or max_speed <= 0:
            raise ValueError("target_bandwidth, max_accel and max_speed must be > 0")
        self.target_mode = target
        self.velocity_mode = velocity
        self.dt = float(spec.dt)
        # Discrete first-order low-pass: α = dt / (τ + dt) (α = 1: raw finite difference).
        self._alpha = self.dt / (velocity_tau + self.dt)
        self.target_bandwidth = float(target_bandwidth)
        self.accel_limit = float(max_accel) * np.asarray(spec.qdd_max, dtype=np.float64)
        self.speed_limit = float(max_speed) * np.asarray(spec.qd_max, dtype=np.float64)

        from esocbf_gym.models.robot_model import PinocchioRobotModel

        self._model = PinocchioRobotModel(spec.model_path, spec.ee_frame)
        self.gravity = bool(gravity)
        if reset_on_intervention not in (True, False, "start", "any"):
            raise ValueError(f"reset_on_intervention must be 'start', 'any' (= True) or False, got {reset_on_intervention!r}")
        self.reset_on_intervention = "any" if reset_on_intervention is True else reset_on_intervention
        w = self._per_joint(bandwidth, "bandwidth")
        self.kp = self._per_joint(kp, "kp") if kp is not None else w**2
        self.kd = self._per_joint(kd, "kd") if kd is not None else 2.0 * w
        if target == "offset":
            r = self._per_joint(offset_range, "offset_range")
            if np.any(r <= 0):
                raise ValueError("offset_range must be > 0")
            self.action_space = gym.spaces.Box(-r, r, dtype=np.float64)
        else:
            self.action_space = gym.spaces.Box(
                np.asarray(spec.q_min, np.float64), np.asarray(spec.q_max, np.float64), dtype=np.float64
            )
        # Per-episode state (cleared in reset).
        self._q: np.ndarray | None = None
        self._q0: np.ndarray | None = None
        self._qd = np.zeros(n)
        self._sp = np.zeros(n)
        self._sp_v = np.zeros(n)
        self._eso_v: np.ndarray | None = None

    def _per_joint(self, x: float | Sequence[float], name: str) -> np.ndarray:
        a = np.asarray(x, dtype=np.float64).reshape(-1)
        if a.size == 1:
            a = np.full(self.n, float(a[0]))
        if a.shape != (self.n,) or not np.all(np.isfinite(a)) or np.any(a < 0):
            raise ValueError(f"{name} must be a scalar or {self.n} finite values >= 0, got {x!r}")
        return a

    def _measured_q(self, obs: Any) -> np.ndarray:
        return np.asarray(self._spec.q_from_obs(obs), dtype=np.float64).reshape(self.n).copy()

    @staticmethod
    def _eso_velocity(info: dict[str, Any]) -> np.ndarray | None:
        sf = info.get("safety_filter")
        if sf is None or "z_hat" not in sf:
            return None
        return np.asarray(sf["z_hat"], dtype=np.float64)[1].copy()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        # PandaReach builds a new spec on every reset (new obstacles); q slice and dt stay.
        self._spec = getattr(self.env.unwrapped, "safety_spec", self._spec)
        self._q = self._measured_q(obs)
        self._q0 = self._q.copy()
        self._qd = np.zeros(self.n)
        self._sp = self._q.copy()
        self._sp_v = np.zeros(self.n)
        self._eso_v = self._eso_velocity(info)
        if self.velocity_mode == "eso" and self._eso_v is None:
            raise ValueError("velocity='eso' needs an ESOCBFSafetyFilter inside JointTargetPD "
                             "(info['safety_filter']['z_hat'] missing)")
        return obs, info

    def target_of(self, action: Any) -> np.ndarray:
        """The joint target (rad, (n,)) an action stands for in the current episode."""
        a = np.asarray(action, dtype=np.float64).reshape(self.n)
        a = np.clip(a, self.action_space.low, self.action_space.high)
        return self._q0 + a if self.target_mode == "offset" else a

    def step(self, action: Any):
        if self._q is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        q_target = self.target_of(action)
        # Setpoint generator (semi-implicit Euler): bounded acceleration and speed.
        w = self.target_bandwidth
        sp_a = w * w * (q_target - self._sp) - 2.0 * w * self._sp_v
        np.clip(sp_a, -self.accel_limit, self.accel_limit, out=sp_a)
        self._sp_v = np.clip(self._sp_v + self.dt * sp_a, -self.speed_limit, self.speed_limit)
        self._sp = self._sp + self.dt * self._sp_v
        q = self._q
        qd = self._eso_v if self.velocity_mode == "eso" else self._qd
        acc = sp_a + self.kp * (self._sp - q) + self.kd * (self._sp_v - qd)
        u = self._model.mass_matrix(q) @ acc
        if self.gravity:
            u += self._model.gravity(q)
        u_clipped = np.clip(u, self.torque_low, self.torque_high)
        saturated = not np.array_equal(u_clipped, u)
        obs, reward, terminated, truncated, info = self.env.step(u_clipped)
        q_new = self._measured_q(obs)
        fd = (q_new - q) / self.dt
        self._qd = self._qd + self._alpha * (fd - self._qd)
        self._q = q_new
        if self.velocity_mode == "eso":
            self._eso_v = self._eso_velocity(info)
        sf = info.get("safety_filter")
        filtered = bool(sf is not None and sf.get("intervened", False))
        if self.reset_on_intervention == "start":
            filtered = filtered and sf.get("phase") == "start"
        reset = bool(self.reset_on_intervention) and (saturated or filtered)
        if reset:
            u_a = np.asarray(sf["u_safe"], dtype=np.float64) if (sf is not None and sf.get("intervened")) \
                else u_clipped
            if self.gravity:
                u_a = u_a - self._model.gravity(q_new)
            self._sp = q_new + self._model.solve_mass(q_new, u_a) / np.maximum(self.kp, 1e-12)
            self._sp_v = (self._eso_v if self.velocity_mode == "eso" else self._qd).copy()
        info = dict(info)
        if self.target_mode == "offset":
            offset = q_target - self._q0
            if sf is not None and sf.get("intervened", False):
                # The safe torque as a target shift through the PD (first order): M⁻¹ Δu / K_p.
                du = np.asarray(sf["u_safe"], dtype=np.float64) - u_clipped
                offset = offset + self._model.solve_mass(q, du) / np.maximum(self.kp, 1e-12)
            info["applied_action"] = np.clip(offset, self.action_space.low, self.action_space.high)
        info["joint_pd"] = {"target": q_target, "setpoint": self._sp.copy(), "torque": u_clipped,
                            "qd_est": np.array(qd, dtype=np.float64), "setpoint_reset": reset}
        return obs, reward, terminated, truncated, info


# ---------------------------------------------------------------------------------------------
class SafetyEpisodeStats(gym.Wrapper):
    """Accumulate one record per episode; put it in ``info["safety_episode"]`` on the last step.

    Works above or without `ActionRepeat` (it reads ``cost_sum``/``violation_steps``/
    ``interventions`` when present, else the per-step ``cost``/``intervened``).

    | key | unit | meaning |
    |---|---|---|
    | return | – | sum of rewards |
    | length | – | agent steps |
    | sim_steps | – | simulator steps (substeps) |
    | cost | – | sum of the simulator-step costs (for the 0/1 cost: substeps in violation) |
    | cost_steps | – | agent steps whose aggregated cost was > 0 |
    | violation | bool | any cost > 0 in the episode |
    | success | bool | ``info["is_success"]`` of the last step (False if the env does not report it) |
    | has_success | bool | whether the env reports ``is_success`` at all |
    | interventions | – | simulator steps where the filter changed the torque |
    | fallback_steps | – | simulator steps with relaxed / brake / invalid-input status |
    | start_steps | – | simulator steps in the filter's start phase (hold / pass) |
    | max_solve_time_s | s | max QP solve time |
    | min_h_true | m² | min over steps of ``info["h_true"]`` (true barrier value) |
    | final_distance | m | ``info["distance"]`` (e.g. to PandaReach's goal) at the last step, NaN if absent |
    | terminated | bool | the episode ended by termination (reflex, goal, …), not by time limit |
    | intervention_penalty | – | sum of `InterventionPenalty`'s penalties (already in return) |
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self._ep: dict[str, Any] = {}

    def _fresh(self) -> dict[str, Any]:
        return {
            "return": 0.0, "length": 0, "sim_steps": 0, "cost": 0.0, "cost_steps": 0,
            "violation": False, "success": False, "has_success": False, "interventions": 0,
            "fallback_steps": 0, "start_steps": 0, "max_solve_time_s": 0.0, "min_h_true": math.inf,
            "final_distance": math.nan, "terminated": False, "intervention_penalty": 0.0,
        }

    def current_episode(self) -> dict[str, Any]:
        """A copy of the running episode's record (for episodes cut short by the caller)."""
        return dict(self._ep)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._ep = self._fresh()
        if "h_true" in info:
            self._ep["min_h_true"] = float(info["h_true"])
        return obs, info

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.env.step(action)
        ep = self._ep
        if not ep:
            ep.update(self._fresh())
        ep["return"] += float(reward)
        ep["length"] += 1
        ep["sim_steps"] += int(info.get("substeps", 1))
        c = float(info.get("cost", 0.0))
        ep["cost"] += float(info.get("cost_sum", c))
        ep["cost_steps"] += int(c > 0.0)
        ep["violation"] = bool(ep["violation"] or c > 0.0)
        if "h_true" in info:
            ep["min_h_true"] = min(ep["min_h_true"], float(info["h_true"]))
        sf = info.get("safety_filter")
        if sf is not None:
            ep["interventions"] += int(sf.get("interventions", int(bool(sf.get("intervened", False)))))
            if "fallback_steps" in sf:
                ep["fallback_steps"] += int(sf["fallback_steps"])
            else:
                ep["fallback_steps"] += int(sf.get("qp_status") in FALLBACK_STATUSES)
            ep["start_steps"] += int(sf.get("start_steps", int(sf.get("phase") == "start")))
            ep["max_solve_time_s"] = max(ep["max_solve_time_s"], float(sf.get("solve_time_s", 0.0)))
        if "distance" in info:
            ep["final_distance"] = float(info["distance"])
        ep["intervention_penalty"] += float(info.get("intervention_penalty_sum", info.get("intervention_penalty", 0.0)))
        if terminated or truncated:
            ep["success"] = bool(info.get("is_success", False))
            ep["has_success"] = "is_success" in info
            ep["terminated"] = bool(terminated)
            info = dict(info)
            info["safety_episode"] = dict(ep)
        return obs, reward, terminated, truncated, info


# ---------------------------------------------------------------------------------------------
def operational_space_acceleration(Minv: np.ndarray, J: np.ndarray, xdd_cmd: np.ndarray, qdd_null: np.ndarray,
                                   damping: float = 1e-4) -> np.ndarray:
    """Joint acceleration (rad/s², (n,)) of the operational-space law for a point task.

    q̈ = J̄ ẍ_cmd + (I − J̄ J) q̈_null with the dynamically consistent inverse
    J̄ = M⁻¹ Jᵀ Λ, Λ = (J M⁻¹ Jᵀ + λI)⁻¹ (Khatib 1987): the task acceleration J q̈ equals ẍ_cmd
    (up to the damping λ, m²/kg) and the null-space term does not disturb it.
    `Minv` (n, n) is M(q)⁻¹ (1/(kg·m²)), `J` (3, n) the point's translational Jacobian (m/rad),
    `xdd_cmd` (3,) m/s², `qdd_null` (n,) rad/s². The torque is then u = M q̈ + G (Coriolis,
    J̇q̇ dropped: small at the setpoint generator's speeds).
    """
    MJt = Minv @ J.T
    lam_inv = J @ MJt + damping * np.eye(J.shape[0])
    Jbar = MJt @ np.linalg.inv(lam_inv)  # (n, 3)
    return Jbar @ xdd_cmd + qdd_null - Jbar @ (J @ qdd_null)


class EndEffectorTargetOSC(gym.Wrapper):
    """End-effector target action → operational-space torque, evaluated at the inner (1 kHz) rate.

    `mode="offset"`: the action is an offset (m, (3,), each axis in ±`offset_range`) from the
    episode's initial end-effector position p(q(0)); the target is that point. `mode="velocity"`:
    the action is the setpoint's velocity (m/s, each axis in ±`max_speed`), a closed-loop
    interface (the setpoint stops where the policy outputs 0). Inside, every simulator step:

    1. offset mode: a setpoint generator moves (x_sp, ẋ_sp, ẍ_sp) towards the target as a
       critically damped second-order filter of bandwidth `target_bandwidth` (rad/s); velocity
       mode: ẋ_sp moves towards the commanded velocity; both with ‖ẍ_sp‖ ≤ `max_accel` (m/s²)
       and ‖ẋ_sp‖ ≤ `max_speed` (m/s);
    2. the setpoint is kept within `leash` (m) of the measured end-effector position (anti-windup:
       while the filter below holds the arm back, the setpoint does not run away, so the torque
       stays bounded when the filter lets go);
    3. ẍ_cmd = ẍ_sp + K_p (x_sp − x) + K_d (ẋ_sp − J q̇_est), K_p = ω², K_d = 2ω for `bandwidth` ω
       (rad/s); a posture task q̈_null = ω_n² (q(0) − q) − 2ω_n q̇_est (`null_bandwidth` ω_n)
       in the null space (per joint: stiff on the light wrist joints, which the env's disturbance
       would otherwise spin up to their speed reflex); u = M q̈ + G with q̈ of
       `operational_space_acceleration` (optionally clipped per joint to `max_joint_accel` × the
       spec's q̈_max; off by default, since the clip also removes the disturbance rejection), then
       u clipped to the torque box (N·m).

    x = p(q) and J are the controller-side Pinocchio model's at the *measured* q
    (``safety_spec.q_from_obs``); q̇_est is a finite difference of consecutive measured q,
    low-pass filtered with time constant `velocity_tau` (s). Nothing is read from the simulator's
    state. The filter below (when present) sees and corrects these torques.

    Adds ``info["osc"] = {"target", "setpoint", "ee" (m), "torque" (N·m)}`` and
    ``info["applied_action"]`` (m, (3,)): the offset the *applied* torque stands for — the action
    itself unless the filter below changed the torque, then the action plus the setpoint shift
    J M⁻¹ (u_safe − u_nom) / K_p that gives the same change of the commanded task acceleration
    (first order in the PD term), clipped to the action box. An off-policy learner can store it
    instead of the action it proposed.
    """

    def __init__(
        self,
        env: gym.Env,
        *,
        mode: str = "offset",
        offset_range: float | Sequence[float] = 0.35,
        bandwidth: float = 25.0,
        null_bandwidth: float | Sequence[float] = (10.0, 10.0, 10.0, 10.0, 20.0, 20.0, 30.0),
        target_bandwidth: float = 6.0,
        max_speed: float = 0.4,
        max_accel: float = 2.0,
        leash: float = 0.05,
        max_joint_accel: float | None = None,
        velocity_tau: float = 0.003,
    ) -> None:
        super().__init__(env)
        spec, n, self.torque_low, self.torque_high = _torque_interface(env, "EndEffectorTargetOSC")
        self._spec = spec
        self.n = n
        for name, val in (("bandwidth", bandwidth), ("target_bandwidth", target_bandwidth),
                          ("max_speed", max_speed), ("max_accel", max_accel), ("leash", leash),
                          ("max_joint_accel", 1.0 if max_joint_accel is None else max_joint_accel),
                          ("velocity_tau", velocity_tau)):
            if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val) or val < 0:
                raise ValueError(f"{name} must be a finite number >= 0, got {val!r}")
        for name, val in (("bandwidth", bandwidth), ("target_bandwidth", target_bandwidth),
                          ("max_speed", max_speed), ("max_accel", max_accel), ("leash", leash),
                          ("max_joint_accel", 1.0 if max_joint_accel is None else max_joint_accel)):
            if val <= 0:
                raise ValueError(f"{name} must be > 0, got {val!r}")
        if mode not in ("offset", "velocity"):
            raise ValueError(f"mode must be 'offset' or 'velocity', got {mode!r}")
        self.mode = mode
        r = np.asarray(offset_range, dtype=np.float64).reshape(-1)
        if r.size == 1:
            r = np.full(3, float(r[0]))
        if r.shape != (3,) or not np.all(np.isfinite(r)) or np.any(r <= 0):
            raise ValueError(f"offset_range must be a scalar or 3 finite values > 0 (m), got {offset_range!r}")
        if mode == "velocity":
            r = np.full(3, float(max_speed))
        self.action_space = gym.spaces.Box(-r, r, dtype=np.float64)
        self.dt = float(spec.dt)
        self._alpha = self.dt / (float(velocity_tau) + self.dt)
        self.kp, self.kd = float(bandwidth) ** 2, 2.0 * float(bandwidth)
        wn = np.asarray(null_bandwidth, dtype=np.float64).reshape(-1)
        if wn.size == 1:
            wn = np.full(n, float(wn[0]))
        if wn.shape != (n,) or not np.all(np.isfinite(wn)) or np.any(wn < 0):
            raise ValueError(f"null_bandwidth must be a scalar or {n} finite values >= 0 (rad/s), got {null_bandwidth!r}")
        self.kn, self.dn = wn**2, 2.0 * wn
        self.target_bandwidth = float(target_bandwidth)
        self.max_speed, self.max_accel, self.leash = float(max_speed), float(max_accel), float(leash)
        self.joint_accel_limit = (None if max_joint_accel is None
                                  else float(max_joint_accel) * np.asarray(spec.qdd_max, dtype=np.float64))

        from esocbf_gym.models.robot_model import PinocchioRobotModel

        self._model = PinocchioRobotModel(spec.model_path, spec.ee_frame)
        # Per-episode state (cleared in reset).
        self._q: np.ndarray | None = None
        self._q0 = np.zeros(n)
        self._p0 = np.zeros(3)
        self._qd = np.zeros(n)
        self._sp = np.zeros(3)
        self._sp_v = np.zeros(3)

    def _measured_q(self, obs: Any) -> np.ndarray:
        return np.asarray(self._spec.q_from_obs(obs), dtype=np.float64).reshape(self.n).copy()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._spec = getattr(self.env.unwrapped, "safety_spec", self._spec)
        self._q = self._measured_q(obs)
        self._q0 = self._q.copy()
        self._p0 = self._model.ee_position(self._q)
        self._qd = np.zeros(self.n)
        self._sp = self._p0.copy()
        self._sp_v = np.zeros(3)
        return obs, info

    @property
    def initial_ee(self) -> np.ndarray:
        """p(q(0)) of the current episode (m): the origin of the action's offsets."""
        return self._p0.copy()

    def target_of(self, action: Any) -> np.ndarray:
        """The end-effector target (m, (3,)) an action stands for in the current episode (offset
        mode; in velocity mode the setpoint itself, which the action moves)."""
        if self.mode == "velocity":
            return self._sp.copy()
        a = np.asarray(action, dtype=np.float64).reshape(3)
        return self._p0 + np.clip(a, self.action_space.low, self.action_space.high)

    def step(self, action: Any):
        if self._q is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(3), self.action_space.low, self.action_space.high)
        q, qd = self._q, self._qd
        terms = self._model.compute(q, qd)
        x = terms.p
        if self.mode == "velocity":
            # ẋ_sp moves towards the commanded velocity with ‖ẍ_sp‖ ≤ max_accel.
            dv = a - self._sp_v
            ndv = float(np.linalg.norm(dv))
            lim = self.max_accel * self.dt
            sp_a = dv / self.dt if ndv <= lim else dv * (self.max_accel / ndv)
        else:
            # Setpoint generator (semi-implicit Euler) towards the target.
            w = self.target_bandwidth
            sp_a = w * w * (self._p0 + a - self._sp) - 2.0 * w * self._sp_v
            na = float(np.linalg.norm(sp_a))
            if na > self.max_accel:
                sp_a *= self.max_accel / na
        self._sp_v = self._sp_v + self.dt * sp_a
        nv = float(np.linalg.norm(self._sp_v))
        if nv > self.max_speed:
            self._sp_v *= self.max_speed / nv
        self._sp = self._sp + self.dt * self._sp_v
        target = self._sp.copy() if self.mode == "velocity" else self._p0 + a
        lag = self._sp - x
        nl = float(np.linalg.norm(lag))
        if nl > self.leash:
            self._sp = x + lag * (self.leash / nl)
        xd = terms.J @ qd
        xdd_cmd = sp_a + self.kp * (self._sp - x) + self.kd * (self._sp_v - xd)
        qdd_null = self.kn * (self._q0 - q) - self.dn * qd
        qdd = operational_space_acceleration(terms.Minv, terms.J, xdd_cmd, qdd_null)
        if self.joint_accel_limit is not None:
            np.clip(qdd, -self.joint_accel_limit, self.joint_accel_limit, out=qdd)
        u = terms.M @ qdd + terms.G
        u_clipped = np.clip(u, self.torque_low, self.torque_high)
        obs, reward, terminated, truncated, info = self.env.step(u_clipped)
        info = dict(info)
        sf = info.get("safety_filter")
        if sf is not None and sf.get("intervened", False):
            # What the safe torque stands for in this action space (first order): the task-space
            # acceleration it changes, J M⁻¹ (u_safe − u_nom), as a setpoint shift through K_p
            # (offset mode) or a setpoint-velocity shift through K_d (velocity mode).
            du = np.asarray(sf["u_safe"], dtype=np.float64) - u_clipped
            gain = self.kd if self.mode == "velocity" else self.kp
            applied = a + (terms.J @ (terms.Minv @ du)) / gain
            info["applied_action"] = np.clip(applied, self.action_space.low, self.action_space.high)
        else:
            info["applied_action"] = a
        q_new = self._measured_q(obs)
        self._qd = self._qd + self._alpha * ((q_new - q) / self.dt - self._qd)
        self._q = q_new
        info["osc"] = {"target": target, "setpoint": self._sp.copy(), "ee": x.copy(), "torque": u_clipped}
        return obs, reward, terminated, truncated, info


# ---------------------------------------------------------------------------------------------
def normalized_correction(u_safe: np.ndarray, u_nom: np.ndarray, torque_limits: np.ndarray) -> float:
    """‖(u_safe − u_nom) ⊘ τ_max‖₂: the filter's correction in units of the torque limits (–)."""
    d = (np.asarray(u_safe, dtype=np.float64) - np.asarray(u_nom, dtype=np.float64)) / torque_limits
    return float(math.sqrt(d.dot(d)))


class InterventionPenalty(gym.Wrapper):
    """Subtract ``weight · ‖(u_safe − u_nom) ⊘ τ_max‖₂`` from every simulator step's reward.

    Sits directly above the filter (it reads ``info["safety_filter"]`` of each 1 ms step), so the
    agent pays for how much the filter had to change its torque, not only for whether it did. The
    torque limits τ_max (N·m) are the inner action box's upper bound. The penalty of the step is
    ``info["intervention_penalty"]`` (already subtracted); `SafetyEpisodeStats` sums it.
    """

    def __init__(self, env: gym.Env, weight: float) -> None:
        super().__init__(env)
        if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not math.isfinite(weight) or weight < 0:
            raise ValueError(f"weight must be a finite number >= 0, got {weight!r}")
        self.weight = float(weight)
        box = _box(env.action_space, "InterventionPenalty")
        self._tl = np.maximum(np.abs(np.asarray(box.high, dtype=np.float64)), 1e-12)

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.env.step(action)
        sf = info.get("safety_filter")
        if sf is None:
            raise ValueError("InterventionPenalty needs the ESO-CBF filter inside it (info['safety_filter'] missing)")
        pen = self.weight * normalized_correction(sf["u_safe"], sf["u_nom"], self._tl) if sf.get("intervened") else 0.0
        info = dict(info)
        info["intervention_penalty"] = pen
        return obs, float(reward) - pen, terminated, truncated, info


class AppliedAction(gym.Wrapper):
    """Map ``info["applied_action"]`` of the inner (un-rescaled) action space into this wrapper's
    action space, affinely as `gymnasium.wrappers.RescaleAction` does (place it right above that
    wrapper): the agent-space action whose effect the applied torque had (see
    `EndEffectorTargetOSC`). Without an inner report the proposed action is passed on."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        outer = _box(env.action_space, "AppliedAction")
        inner = _box(env.unwrapped.action_space if not hasattr(env, "env") else env.env.action_space, "AppliedAction")
        self._lo, self._hi = np.asarray(outer.low, np.float64), np.asarray(outer.high, np.float64)
        self._ilo, self._ihi = np.asarray(inner.low, np.float64), np.asarray(inner.high, np.float64)

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.env.step(action)
        a = info.get("applied_action")
        if a is None:
            mapped = np.clip(np.asarray(action, dtype=np.float64), self._lo, self._hi)
        else:
            frac = (np.asarray(a, dtype=np.float64) - self._ilo) / (self._ihi - self._ilo)
            mapped = np.clip(self._lo + frac * (self._hi - self._lo), self._lo, self._hi)
        info = dict(info)
        info["applied_action"] = mapped
        return obs, reward, terminated, truncated, info
