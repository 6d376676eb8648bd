r"""The certified mode on N environments: one `SafetyFilterCore` per environment (each with its
compiled step when available), behind the interface of `filter.batched.BatchedSafetyFilter`
(``reset_env``, ``filter``, ``advance``, ``info``), which `filter.vector.ESOCBFVectorFilter` uses.
`BatchedSafetyFilter` fuses the paper, sound and none margins into one compiled call for all
environments; the certified step (its local model terms, monitor and rings) runs per
environment.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np

__all__ = ["CertifiedBatch"]


class CertifiedBatch:
    """N certified filter cores copied from a template (an `ESOCBFSafetyFilter` or its core)."""

    def __init__(self, template: Any, n_envs: int) -> None:
        core = getattr(template, "core", template)
        if not getattr(core, "_certified", False):
            raise ValueError("CertifiedBatch filters with the certified mode (margin='certified')")
        if int(n_envs) != n_envs or n_envs < 1:
            raise ValueError(f"n_envs must be a positive integer, got {n_envs!r}")
        self.template = core
        self.N = N = int(n_envs)
        self.n = n = core.n
        self.cores = [copy.deepcopy(core) for _ in range(N)]
        self.q = np.zeros((N, n))
        self.u = np.zeros((N, n))
        self._ready = np.zeros(N, dtype=bool)
        self._diag: list[dict[str, Any] | None] = [None] * N

    def reset_env(self, i: int, q0: np.ndarray, obstacles: Any = None) -> None:
        """Start a new episode of environment i at the measurement q0 (rad); obstacles as for
        `ESOCBFSafetyFilter` (default: unchanged)."""
        q0 = np.asarray(q0, dtype=float).reshape(-1)
        if q0.shape != (self.n,) or not np.all(np.isfinite(q0)):
            raise ValueError(f"q0 of environment {i} must be {self.n} finite joint positions, got {q0!r}")
        c = self.cores[i]
        if obstacles is not None:
            c.set_obstacles(obstacles)
        self._diag[i] = c.reset(q0)
        self.q[i] = q0
        self._ready[i] = True

    def filter(self, u_nom: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """Safe torques (N, n) for the nominal torques (N, n) at the current measurements; the
        environments outside ``mask`` are left untouched. Each core's observer period runs here
        (with the torque it returns, which must be the one applied)."""
        u_nom = np.asarray(u_nom, dtype=float)
        if u_nom.shape != (self.N, self.n):
            raise ValueError(f"u_nom must have shape ({self.N}, {self.n}), got {u_nom.shape}")
        bad = ~np.isfinite(u_nom).all(axis=1)
        if bad.any():  # after a NaN reading a core brakes on a NaN nominal itself (filter/faults.py)
            bad &= np.array([c._faults is None or not c._faults.nonfinite for c in self.cores])
        if bad.any():
            raise ValueError(f"u_nom of environments {np.flatnonzero(bad).tolist()} is not finite")
        if not self._ready.all():
            raise RuntimeError(f"reset_env() first for environments {np.flatnonzero(~self._ready).tolist()}")
        mask = np.ones(self.N, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
        for i in np.flatnonzero(mask).tolist():
            self.u[i], self._diag[i] = self.cores[i].step(self.q[i], u_nom[i])
        return self.u

    def advance(self, q_next: np.ndarray, mask: np.ndarray | None = None) -> None:
        """The new measurements q_next (N, n) (rad) of the environments in ``mask``."""
        q_next = np.asarray(q_next, dtype=float)
        mask = np.ones(self.N, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
        if not self.template.config.fault_detection and not np.isfinite(q_next[mask]).all():
            raise ValueError("observation: joint positions are not finite")
        self.q[mask] = q_next[mask]  # each core's step tests its reading (filter/faults.py)

    def z_hat(self) -> np.ndarray:
        return np.stack([c._z_report() for c in self.cores])

    def info(self) -> dict[str, Any]:
        """`info["safety_filter"]` of the last step as arrays over environments."""
        diags = [d for d in self._diag]
        out: dict[str, Any] = {}
        for key in diags[0]:
            vals = [d[key] for d in diags]
            if isinstance(vals[0], dict):
                out[key] = {k: np.stack([v[k] for v in vals]) for k in vals[0]}
            elif isinstance(vals[0], str):
                out[key] = np.array(vals, dtype=object)
            else:
                out[key] = np.stack([np.asarray(v) for v in vals])
        return out
