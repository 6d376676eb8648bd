"""Baseline safety filters for the paper's experiment: what the ESO-CBF is compared with.

The paper's claim (section VI) is that the observer — estimates of q̇ and Δd plus the margin of
its error bound — is what makes the HOCBF-QP safe on a robot with an uncertain model and no
velocity sensor. The two wrappers here build the *same* HOCBF-QP (eq. 21 with ĥ of eq. 27,
`esocbf_gym.safety.barriers.SphereBarrier`, solved by `esocbf_gym.safety.qp.SafetyQP`, model terms from
`esocbf_gym.models.robot_model.PinocchioRobotModel`) from other state information:

| wrapper | q | q̇ | Δd (in q̈ = M⁻¹u + Δd) | margin |
|---|---|---|---|---|
| `FiniteDifferenceHOCBF` | measured | backward difference (q_k − q_{k−1})/dt | −M(q)⁻¹G(q): gravity known, Coriolis and f_dis ignored | none |
| `OracleHOCBF` | simulator's true q | true q̇ | true M⁻¹(−C q̇ − G − f_dis) | none |

`FiniteDifferenceHOCBF` is what a user would build without the paper; `OracleHOCBF` reads
``info["q_true"]``, ``info["qd_true"]`` and ``info["f_dis"]`` after every step (a reference
only: no real controller has them; f_dis is the one that acted during the previous step). Neither
knows about an input delay: with ``action_delay`` > 0 both apply the QP as if the torque acted at
once — exactly what an unaware user would do.

By default both add the same joint acceleration / velocity limit rows as `ESOCBFSafetyFilter`
(beyond the paper; `FilterConfig.accel_limit_scale`, `velocity_limit_scale`,
`velocity_limit_gain`) on their own acceleration estimate q̈̂ = M⁻¹u + Δd, so that a comparison can
isolate the state/uncertainty information from the reflex protection; ``accel_limit_scale=0``
gives the bare HOCBF. `BASELINES` names the four variants used by ``esocbf-gym reproduce``:
"hocbf_fd" (bare: what a user would write), "hocbf_fd_limits", "hocbf_oracle" (with the rows, the
same QP as the ESO-CBF) and "hocbf_oracle_bare".

Both report ``info["safety_filter"]`` with the keys of `ESOCBFSafetyFilter` (u_nom, u_safe,
intervened, h_hat, psi1, gamma (always 0), qp_status, solve_time_s, z_hat, phase ("active"),
hold_expired, t) so `esocbf_gym.experiments.evaluation.rollout` treats them alike; ``z_hat`` holds the
state the QP used: rows q (rad), q̇ (rad/s), Δd (rad/s²).

>>> import gymnasium as gym, esocbf_gym
>>> from esocbf_gym.experiments.baselines import FiniteDifferenceHOCBF
>>> env = FiniteDifferenceHOCBF(gym.make("esocbf_gym/PandaObstacle-v0"))
>>> obs, info = env.reset(seed=0)
>>> {"u_nom", "u_safe", "intervened", "qp_status", "z_hat"} <= set(info["safety_filter"])
True
"""

from __future__ import annotations

import time
from typing import Any

import gymnasium as gym
import numpy as np

from esocbf_gym.safety.barriers import SphereBarrier
from esocbf_gym.filter.config import FilterConfig
from esocbf_gym.safety.qp import FALLBACK_STATUSES, SafetyQP
from esocbf_gym.models.robot_model import PinocchioRobotModel

__all__ = ["FiniteDifferenceHOCBF", "OracleHOCBF", "BASELINES", "BASELINE_LABELS", "make_baseline"]


class _HOCBFBaseline(gym.Wrapper):
    """HOCBF-QP of eq. 21 (no margin) on a state (q, q̇, Δd) supplied by a subclass.

    Parameters
    ----------
    env : an esocbf_gym Panda env (or any env with ``unwrapped.safety_spec``).
    config : FilterConfig (or None = defaults) for the shared QP settings: k1, k2, solver,
        fast_path, slack_weight, brake_gain, accel_limit_scale, velocity_limit_scale,
        velocity_limit_gain. Observer and margin fields (omega, beta, delta, margin, ...) are
        ignored.
    **overrides : FilterConfig fields.
    """

    label = "hocbf"

    def __init__(self, env: gym.Env, config: FilterConfig | None = None, **overrides: Any) -> None:
        super().__init__(env)
        cfg = config if config is not None else FilterConfig()
        if overrides:
            cfg = cfg.replace(**overrides)
        self.config = cfg
        spec = getattr(env.unwrapped, "safety_spec", None)
        if spec is None:
            raise ValueError(f"{type(self).__name__} needs an environment with a safety_spec")
        self.safety_spec = spec
        self.model = PinocchioRobotModel.from_mjcf(spec.model_path, spec.ee_frame)
        n = self.n = int(self.model.n)
        self.dt = float(spec.dt)
        self.torque_limits = np.asarray(spec.torque_limits, float).copy()
        self._q_from_obs = spec.q_from_obs
        centers = np.array([o.center for o in spec.obstacles], float).reshape(-1, 3)
        radii = np.array([o.radius for o in spec.obstacles], float)
        self.barrier = SphereBarrier(centers, radii, cfg.k1, cfg.k2, n=n)
        self.centers = centers
        self._K = len(radii)
        self._limits = cfg.accel_limit_scale > 0
        rows = self._K + (2 * n if self._limits else 0)
        if self._limits:
            self._qdd_lim = cfg.accel_limit_scale * np.asarray(spec.qdd_max, float)
            self._qd_lim = (cfg.velocity_limit_scale * np.asarray(spec.qd_max, float)
                            if cfg.velocity_limit_scale > 0 else None)
        self._A = np.zeros((rows, n))
        self._b = np.zeros(rows)
        # the obstacle rows first, relaxed last (as the filter's)
        self.qp = SafetyQP(n, rows, -self.torque_limits, self.torque_limits, solver=cfg.solver,
                           fast_path=cfg.fast_path, slack_weight=cfg.slack_weight, priority_rows=self._K)
        self._fallbacks = dict.fromkeys(FALLBACK_STATUSES, 0)
        self._state = np.zeros((3, n))  # q, q̇, Δd used by the next QP
        self._k = 0
        self._ready = False

    # ------------------------------------------------------------------ state hooks
    def _reset_state(self, obs: Any, info: dict[str, Any]) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _step_state(self, obs: Any, info: dict[str, Any]) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _uncertainty(self, terms: Any, q: np.ndarray, v: np.ndarray) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def _measured_q(self, obs: Any) -> np.ndarray:
        q = np.asarray(self._q_from_obs(obs), float).reshape(-1)
        if q.shape != (self.n,) or not np.all(np.isfinite(q)):
            raise ValueError(f"observation: joint positions must be {self.n} finite values")
        return q

    # ------------------------------------------------------------------ Gymnasium API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._k = 0
        self._reset_state(obs, info)
        self._fallbacks = dict.fromkeys(FALLBACK_STATUSES, 0)
        self._ready = True
        info = dict(info)
        z = np.zeros(self.n)
        info["safety_filter"] = self._diag(z, z, None, "reset", 0.0)
        return obs, info

    def step(self, action: Any):
        if not self._ready:
            raise gym.error.ResetNeeded("call reset() before step()")
        u_nom = np.asarray(action, dtype=float).reshape(-1)
        if u_nom.shape != (self.n,) or not np.all(np.isfinite(u_nom)):
            raise ValueError(f"action must be {self.n} finite joint torques (N·m), got {action!r}")
        q, v = self._state[0], self._state[1]
        terms = self.model.compute(q, v)
        dd = self._uncertainty(terms, q, v)
        self._state[2] = dd
        rows = self.barrier.rows(terms.p, terms.J, terms.JMinv, terms.Jdot_v, v, dd, 0.0, 0.0, 0.0)
        A, b = self._stack(rows, terms, v, dd)
        brake = np.clip(terms.G - terms.M @ (self.config.brake_gain * v), -self.torque_limits, self.torque_limits)
        t0 = time.perf_counter()
        res = self.qp.solve(u_nom, A, b, brake=brake)
        solve_time = time.perf_counter() - t0
        obs, reward, terminated, truncated, info = self.env.step(res.u)
        diag = self._diag(u_nom, res.u, rows, res.status, solve_time)
        self._k += 1
        self._step_state(obs, info)
        info["safety_filter"] = diag
        return obs, reward, terminated, truncated, info

    # ------------------------------------------------------------------ helpers
    def _stack(self, rows: Any, terms: Any, v: np.ndarray, drift: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Barrier rows, then lo ≤ M⁻¹u + drift ≤ hi (the filter's joint-limit rows)."""
        if not self._limits:
            return rows.A, rows.b
        K, n = self._K, self.n
        A, b = self._A, self._b
        A[:K] = rows.A
        b[:K] = rows.b
        lo, hi = -self._qdd_lim, self._qdd_lim.copy()
        if self._qd_lim is not None:
            kv = self.config.velocity_limit_gain
            lo = np.maximum(lo, -kv * (self._qd_lim + v))
            hi = np.minimum(hi, kv * (self._qd_lim - v))
        A[K:K + n] = terms.Minv
        A[K + n:] = -terms.Minv
        b[K:K + n] = lo - drift
        b[K + n:] = drift - hi
        return A, b

    def _diag(self, u_nom: np.ndarray, u: np.ndarray, rows: Any, status: str, solve_time: float) -> dict[str, Any]:
        K = self._K
        if status in self._fallbacks:
            self._fallbacks[status] += 1
        return {
            "u_nom": np.array(u_nom, float),
            "u_safe": np.array(u, float),
            "intervened": bool(np.max(np.abs(np.asarray(u) - u_nom)) > 1e-9),
            "h_hat": rows.h_hat.copy() if rows is not None else np.full(K, np.nan),
            "psi1": rows.psi1.copy() if rows is not None else np.full(K, np.nan),
            "gamma": 0.0,
            "qp_status": status,
            "solve_time_s": float(solve_time),
            "z_hat": self._state.copy(),
            "phase": "active",
            "hold_expired": False,
            "t": self._k * self.dt,
            "fallbacks": dict(self._fallbacks),
            # the true state is read from the simulator: no measurement to refuse
            "fault": "",
            "faults": 0,
        }


class FiniteDifferenceHOCBF(_HOCBFBaseline):
    """The HOCBF-QP a user would build without the paper: q̇ by finite differences of the
    measured q, nominal model with gravity only (Δd := −M⁻¹G), no margin, no delay handling."""

    label = "HOCBF (finite differences, nominal model)"

    def _reset_state(self, obs: Any, info: dict[str, Any]) -> None:
        q = self._measured_q(obs)
        self._state[0] = q
        self._state[1] = 0.0  # first sample: no difference yet (the robot starts at rest)

    def _step_state(self, obs: Any, info: dict[str, Any]) -> None:
        q = self._measured_q(obs)
        self._state[1] = (q - self._state[0]) / self.dt
        self._state[0] = q

    def _uncertainty(self, terms: Any, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return -terms.solve(terms.G)


class OracleHOCBF(_HOCBFBaseline):
    """The same HOCBF-QP fed the simulator's true q, q̇ and Δd = M⁻¹(−C q̇ − G − f_dis)
    (reads info["q_true"], info["qd_true"], info["f_dis"]; a reference, not a controller)."""

    label = "HOCBF (oracle: true state and Δd)"

    def __init__(self, env: gym.Env, config: FilterConfig | None = None, **overrides: Any) -> None:
        super().__init__(env, config, **overrides)
        import pinocchio as pin

        self._pin = pin
        self._pm = self.model.pinocchio_model
        self._pd = self._pm.createData()
        self._f = np.zeros(self.n)

    def _take(self, info: dict[str, Any]) -> None:
        for key in ("q_true", "qd_true", "f_dis"):
            if key not in info:
                raise ValueError(f"OracleHOCBF needs info[{key!r}] from the environment")
        self._state[0] = np.asarray(info["q_true"], float)
        self._state[1] = np.asarray(info["qd_true"], float)
        self._f = np.asarray(info["f_dis"], float).copy()

    def _reset_state(self, obs: Any, info: dict[str, Any]) -> None:
        self._take(info)

    def _step_state(self, obs: Any, info: dict[str, Any]) -> None:
        self._take(info)

    def _uncertainty(self, terms: Any, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        nle = self._pin.nonLinearEffects(self._pm, self._pd, q, v)  # C q̇ + G
        return terms.solve(-(np.asarray(nle) + self._f))


#: baseline name (as used in configs/paper_*.yaml) → (wrapper class or None for no filter,
#: FilterConfig overrides). "hocbf_fd" is the bare HOCBF-QP a user would write (no joint-limit
#: rows); "hocbf_oracle" uses the same QP as ESOCBFSafetyFilter (with its joint-limit rows).
BASELINES: dict[str, tuple[type[_HOCBFBaseline] | None, dict[str, Any]]] = {
    "none": (None, {}),
    "hocbf_fd": (FiniteDifferenceHOCBF, {"accel_limit_scale": 0.0}),
    "hocbf_fd_limits": (FiniteDifferenceHOCBF, {}),
    "hocbf_oracle": (OracleHOCBF, {}),
    "hocbf_oracle_bare": (OracleHOCBF, {"accel_limit_scale": 0.0}),
}

#: short human-readable description of every baseline
BASELINE_LABELS: dict[str, str] = {
    "none": "no filter",
    "hocbf_fd": "HOCBF-QP, finite-difference q̇, Δd := −M⁻¹G, no margin",
    "hocbf_fd_limits": "as hocbf_fd + the filter's joint-limit rows",
    "hocbf_oracle": "HOCBF-QP on the true q, q̇, Δd (oracle) + joint-limit rows",
    "hocbf_oracle_bare": "oracle HOCBF-QP without joint-limit rows",
}


def make_baseline(name: str, env: gym.Env, config: FilterConfig | None = None) -> gym.Env:
    """Wrap `env` in the baseline called `name` (a key of `BASELINES`); "none" returns `env`.

    `config` supplies the shared QP settings (k1, k2, solver, ...); the baseline's own
    overrides (e.g. no joint-limit rows) are applied on top."""
    if name not in BASELINES:
        raise ValueError(f"unknown baseline {name!r}; known: {sorted(BASELINES)}")
    cls, overrides = BASELINES[name]
    if cls is None:
        return env
    cfg = config if config is not None else FilterConfig()
    return cls(env, cfg.replace(**overrides) if overrides else cfg)
