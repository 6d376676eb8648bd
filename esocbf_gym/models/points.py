"""Kinematics of many body-fixed points: p_s(q), J_s(q) and J̇_s(q, v) v (layer 0).

The barrier rows of whole-arm safety need, for every collision sphere s (`collision.SphereSet`)
riding on body b at the body-frame offset c_s, the same three terms the paper's rows need for
the end-effector point (eq. 21, 27):

* ``p`` (S, 3), m: world position p_s = x_b + R_b c_s;
* ``J`` (S, 3, n), m/rad: translational Jacobian, ṗ_s = J_s q̇;
* ``Jdot_v`` (S, 3), m/s²: J̇_s(q, v) v, the classical acceleration of the point at q̈ = 0.

With w = R_b c_s, ω = J_ω v and α₀ = J̇_ω v (angular acceleration at q̈ = 0):
``J_s = J_b - [w]× J_ω`` and ``J̇_s v = J̇_b v + α₀ × w + ω × (ω × w)``, where J_b is the
Jacobian of the body origin. Two implementations of one interface, tested against each other
and against finite differences (tests/test_collision.py):

| class | computation |
|---|---|
| `PinocchioPointSet` | one ``computeJointJacobiansTimeVariation(q, v)`` (world-frame J and J̇ of all joints, ``data.oMi``); per point the columns of its joint's support: ``J_s = J_lin - [p_s]× J_ang``, ``J̇_s v = J̇_lin v - p_s × (J̇_ang v) + ω × ṗ_s``, vectorised over the points |
| `MuJoCoPointSet` | ``mj_kinematics``/``mj_comPos``/``mj_comVel`` on a private model copy; per body ``mj_jacBody`` and ``mj_jacDot`` at the body origin, then the formulas above; a joint subset as `MuJoCoRobotModel` (other joints held) |

Both own their data (Pinocchio ``Data`` / ``MjData``), so they never disturb a robot model's,
and both write into buffers allocated once: the `PointTerms` returned by ``compute`` is
overwritten by the next call (``.copy()`` keeps it).
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["PointTerms", "PinocchioPointSet", "MuJoCoPointSet", "skew_batch"]

FloatArray = NDArray[np.float64]


@dataclass(slots=True)
class PointTerms:
    """p (S, 3) m, J (S, 3, n) m/rad, Jdot_v (S, 3) m/s² of S body-fixed points (world frame)."""

    p: FloatArray
    J: FloatArray
    Jdot_v: FloatArray

    def copy(self) -> PointTerms:
        return PointTerms(self.p.copy(), self.J.copy(), self.Jdot_v.copy())


def skew_batch(w: FloatArray) -> FloatArray:
    """(S, 3, 3) cross-product matrices [w]× of (S, 3) vectors ([w]× x = w × x)."""
    S = np.zeros(w.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2] = -w[..., 2], w[..., 1]
    S[..., 1, 0], S[..., 1, 2] = w[..., 2], -w[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -w[..., 1], w[..., 0]
    return S


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """a × b over the last axis (broadcasting); numpy's cross costs ~20 µs of axis handling."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _offsets(offsets: ArrayLike, count: int) -> FloatArray:
    c = np.asarray(offsets, dtype=np.float64)
    if c.shape != (count, 3) or not np.all(np.isfinite(c)):
        raise ValueError(f"offsets must be finite with shape ({count}, 3) (one body-frame point per body), got {c.shape}")
    return c.copy()


def _spheres_args(spheres: Any) -> tuple[list[str], FloatArray]:
    from esocbf_gym.models.collision import SphereSet

    s = SphereSet.coerce(spheres)
    return list(s.bodies), np.array(s.centers)


class PinocchioPointSet:
    """Body-fixed points on a Pinocchio model (see module docs).

    Parameters
    ----------
    model : ``pinocchio.Model``, or a `PinocchioRobotModel` (its ``pinocchio_model``).
    bodies : (S,) names of the BODY frames the points ride on (Pinocchio names an MJCF body's
        frame after the body), or of any frame.
    offsets : (S, 3) points in those frames (m).
    """

    def __init__(self, model: Any, bodies: Sequence[str], offsets: ArrayLike) -> None:
        import pinocchio as pin

        pm = getattr(model, "pinocchio_model", model)
        if not isinstance(pm, pin.Model):
            raise ValueError(f"model must be a pinocchio.Model or a PinocchioRobotModel, got {type(model).__name__}")
        self._pin = pin
        self._model = pm
        self._data = pm.createData()
        bodies = [str(b) for b in bodies]
        S = len(bodies)
        c = _offsets(offsets, S)
        names = [f.name for f in pm.frames]
        joints, local = [], []
        for b, off in zip(bodies, c):
            if not pm.existFrame(b):
                raise ValueError(f"frame {b!r} not found in the Pinocchio model; frames: {names}")
            f = pm.frames[pm.getFrameId(b)]
            joints.append(int(f.parentJoint))
            local.append(f.placement.act(off))  # the point in its joint's frame
        self.bodies = tuple(bodies)
        self.n: int = int(pm.nv)
        self._joint = np.asarray(joints, dtype=np.int64)
        self._r = np.asarray(local, dtype=np.float64).reshape(S, 3)
        self._ujoints = sorted({j for j in joints if j > 0})
        nj = pm.njoints
        # support[j, k]: dof k moves joint j's frame (the columns of data.J that belong to it)
        support = np.zeros((nj, self.n))
        for j in range(1, nj):
            for k in pm.supports[j]:
                if k > 0:
                    support[j, pm.idx_vs[k] : pm.idx_vs[k] + pm.nvs[k]] = 1.0
        self._mask = support[self._joint]  # (S, n)
        self._R = np.tile(np.eye(3), (nj, 1, 1))
        self._o = np.zeros((nj, 3))
        self._out = PointTerms(np.zeros((S, 3)), np.zeros((S, 3, self.n)), np.zeros((S, 3)))
        self._shape = (self.n,)
        self._zero = np.zeros(self.n)

    @property
    def joints(self) -> NDArray[np.int64]:
        """(S,) Pinocchio joint index each point rides on (0: the universe, a fixed point)."""
        return self._joint.copy()

    @property
    def joint_offsets(self) -> FloatArray:
        """(S, 3) the points in their joint's frame (m): p_s = oMi[joint_s] * joint_offsets[s]."""
        return self._r.copy()

    def chain_lipschitz(self) -> FloatArray:
        """(S, n) ρ_s,a ≥ ‖∂p_s/∂q_a‖ in every configuration of a serial revolute chain (m): for the
        joints a up to the point's own joint, the summed lengths of the fixed segments joint a →
        joint a+1 → … → the point's joint → the point (each segment is fixed in one link's frame, so
        its length is the same in every configuration; `safety.margins.joint_lipschitz` applied to
        the chain up to the point's link), 0 for the joints after it (they do not move it).
        ValueError when the model is not a serial chain of 1-dof joints in dof order."""
        pin, pm = self._pin, self._model
        for j in range(1, pm.njoints):
            if pm.parents[j] != j - 1 or pm.nvs[j] != 1 or pm.idx_vs[j] != j - 1:
                raise ValueError("chain_lipschitz needs a serial chain of 1-dof joints in dof order")
        data = pm.createData()
        pin.forwardKinematics(pm, data, pin.neutral(pm))
        origins = np.array([data.oMi[j].translation for j in range(1, pm.njoints)]).reshape(-1, 3)
        out = np.zeros((len(self.bodies), self.n))
        for s, (j, r) in enumerate(zip(self._joint, self._r)):
            if j == 0:
                continue
            j = int(j)
            pts = np.vstack([origins[:j], data.oMi[j].act(np.asarray(r, float))[None, :]])
            seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
            out[s, :j] = np.cumsum(seg[::-1])[::-1]
        return out

    @classmethod
    def from_spheres(cls, model: Any, spheres: Any) -> PinocchioPointSet:
        """The centres of a `SphereSet` (or any object with ``bodies``/``centers``)."""
        bodies, centers = _spheres_args(spheres)
        return cls(model, bodies, centers)

    def __len__(self) -> int:
        return len(self.bodies)

    def _vec(self, x: ArrayLike, name: str) -> FloatArray:
        a = np.asarray(x, dtype=np.float64)
        if a.shape != self._shape:
            raise ValueError(f"{name} must have shape ({self.n},), got {a.shape}")
        return a

    def compute(self, q: ArrayLike, v: ArrayLike) -> PointTerms:
        """p, J, J̇v of every point at (q, v) (rad, rad/s); the result's buffers are reused."""
        pin, model, data = self._pin, self._model, self._data
        q = self._vec(q, "q")
        v = self._vec(v, "v")
        # data.J, data.dJ: world-frame spatial Jacobian and its time derivative (columns of all
        # dofs; a point uses those of its joint's support)
        pin.computeJointJacobiansTimeVariation(model, data, q, v)
        for j in self._ujoints:
            M = data.oMi[j]
            self._R[j] = M.rotation
            self._o[j] = M.translation
        jj = self._joint
        out = self._out
        p = out.p
        np.add(self._o[jj], np.einsum("sij,sj->si", self._R[jj], self._r), out=p)
        J, dJ = data.J, data.dJ
        mask = self._mask
        # velocity of a world-fixed point: v0 + w x p, so J_s = (J_lin - [p]x J_ang) on the support
        Jl = mask[:, None, :] * J[None, :3, :]
        Ja = mask[:, None, :] * J[None, 3:, :]
        np.subtract(Jl, _cross(p[:, None, :], np.swapaxes(Ja, 1, 2)).swapaxes(1, 2), out=out.J)
        vm = mask * v  # (S, n)
        omega = vm @ J[3:].T
        v_pt = vm @ J[:3].T - _cross(p, omega)
        # classical acceleration at q̈ = 0: spatial a0 + alpha x p, plus omega x v_pt
        a0 = vm @ dJ[:3].T
        alpha = vm @ dJ[3:].T
        out.Jdot_v[:] = a0 - _cross(p, alpha) + _cross(omega, v_pt)
        return out

    def positions(self, q: ArrayLike) -> FloatArray:
        """(S, 3) world positions at q (m); a new array."""
        return self.compute(q, self._zero).p.copy()

    def jacobians(self, q: ArrayLike) -> FloatArray:
        """(S, 3, n) translational Jacobians at q (m/rad); a new array."""
        return self.compute(q, self._zero).J.copy()

    def drifts(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """(S, 3) J̇(q, v) v (m/s²); a new array."""
        return self.compute(q, v).Jdot_v.copy()


class MuJoCoPointSet:
    """Body-fixed points computed by MuJoCo on a private copy of a model (see module docs).

    Parameters
    ----------
    model : ``mujoco.MjModel``, an MJCF path, or a `MuJoCoRobotModel` (its joints, held
        configuration and model copy are used).
    bodies : (S,) body names.
    offsets : (S, 3) points in the body frames (m).
    joints : joint names/ids that form q (default: every joint; ignored for a `MuJoCoRobotModel`).
    held_qpos : (nq,) values of the other qpos entries (default ``qpos0``).
    """

    def __init__(self, model: Any, bodies: Sequence[str], offsets: ArrayLike, *,
                 joints: Sequence[str | int] | None = None, held_qpos: ArrayLike | None = None) -> None:
        import mujoco as mj

        from esocbf_gym.models.mujoco_model import MuJoCoRobotModel, resolve_joints

        held = None
        if isinstance(model, MuJoCoRobotModel):
            joints = model.joint_names
            held = np.array(model._d.qpos, dtype=np.float64)  # the robot model's held configuration
            model = model.mj_model
        elif isinstance(model, (str, Path)):
            path = Path(model)
            if not path.is_file():
                raise ValueError(f"model file not found: {str(path)!r}")
            model = mj.MjModel.from_xml_path(str(path))
        elif not isinstance(model, mj.MjModel):
            raise ValueError(f"model must be a mujoco.MjModel, an MJCF path or a MuJoCoRobotModel, got {type(model).__name__}")
        self._mj = mj
        self._m = m = copy.deepcopy(model)
        self._d = mj.MjData(m)
        jids = resolve_joints(m, joints)
        self.qpos_adr = np.asarray(m.jnt_qposadr[jids], dtype=np.int64)
        self.dof_adr = np.asarray(m.jnt_dofadr[jids], dtype=np.int64)
        self.n: int = int(len(jids))
        if held_qpos is not None:
            held = np.asarray(held_qpos, dtype=np.float64).reshape(-1)
            if held.shape != (m.nq,):
                raise ValueError(f"held_qpos must have shape ({m.nq},), got {held.shape}")
        self._d.qpos[:] = m.qpos0 if held is None else held
        bodies = [str(b) for b in bodies]
        S = len(bodies)
        c = _offsets(offsets, S)
        bid = []
        for b in bodies:
            i = mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, b)
            if i < 0:
                names = [mj.mj_id2name(m, mj.mjtObj.mjOBJ_BODY, k) for k in range(m.nbody)]
                raise ValueError(f"body {b!r} not found; bodies: {names}")
            bid.append(i)
        self.bodies = tuple(bodies)
        self.body_ids = np.asarray(bid, dtype=np.int64)
        self._c = c
        self._ubodies = sorted(set(bid))
        nb, nv = m.nbody, m.nv
        self._jp = np.zeros((3, nv))
        self._jr = np.zeros((3, nv))
        self._Jp = np.zeros((nb, 3, self.n))
        self._Jr = np.zeros((nb, 3, self.n))
        self._dp = np.zeros((nb, 3))  # J̇_b v
        self._dr = np.zeros((nb, 3))  # J̇_ω v
        self._out = PointTerms(np.zeros((S, 3)), np.zeros((S, 3, self.n)), np.zeros((S, 3)))
        self._shape = (self.n,)

    @classmethod
    def from_spheres(cls, model: Any, spheres: Any, **kwargs: Any) -> MuJoCoPointSet:
        """The centres of a `SphereSet` (or any object with ``bodies``/``centers``)."""
        bodies, centers = _spheres_args(spheres)
        return cls(model, bodies, centers, **kwargs)

    def __len__(self) -> int:
        return len(self.bodies)

    def _vec(self, x: ArrayLike, name: str) -> FloatArray:
        a = np.asarray(x, dtype=np.float64)
        if a.shape != self._shape:
            raise ValueError(f"{name} must have shape ({self.n},), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name} must be finite")
        return a

    def compute(self, q: ArrayLike, v: ArrayLike) -> PointTerms:
        """p, J, J̇v of every point at (q, v) (rad, rad/s); the result's buffers are reused."""
        mj, m, d = self._mj, self._m, self._d
        q = self._vec(q, "q")
        v = self._vec(v, "v")
        d.qpos[self.qpos_adr] = q
        d.qvel[:] = 0.0
        d.qvel[self.dof_adr] = v
        mj.mj_kinematics(m, d)
        mj.mj_comPos(m, d)
        mj.mj_comVel(m, d)
        dof = self.dof_adr
        for b in self._ubodies:
            mj.mj_jacBody(m, d, self._jp, self._jr, b)
            self._Jp[b] = self._jp[:, dof]
            self._Jr[b] = self._jr[:, dof]
            mj.mj_jacDot(m, d, self._jp, self._jr, d.xpos[b], b)
            self._dp[b] = self._jp[:, dof] @ v
            self._dr[b] = self._jr[:, dof] @ v
        bb = self.body_ids
        R = d.xmat[bb].reshape(-1, 3, 3)
        w = np.einsum("sij,sj->si", R, self._c)
        out = self._out
        np.add(d.xpos[bb], w, out=out.p)
        Jr = self._Jr[bb]
        np.subtract(self._Jp[bb], skew_batch(w) @ Jr, out=out.J)
        omega = Jr @ v
        out.Jdot_v[:] = self._dp[bb] + _cross(self._dr[bb], w) + _cross(omega, _cross(omega, w))
        d.qvel[:] = 0.0
        return out

    def positions(self, q: ArrayLike) -> FloatArray:
        """(S, 3) world positions at q (m); a new array."""
        return self.compute(q, np.zeros(self.n)).p.copy()

    def jacobians(self, q: ArrayLike) -> FloatArray:
        """(S, 3, n) translational Jacobians at q (m/rad); a new array."""
        return self.compute(q, np.zeros(self.n)).J.copy()

    def drifts(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """(S, 3) J̇(q, v) v (m/s²); a new array."""
        return self.compute(q, v).Jdot_v.copy()
