"""Safety rows and the QP (layer 2): barrier rows, certified rows, margins, the safety QP.

| module | contents | paper |
|---|---|---|
| `barriers` | `SphereBarrier`: the ESO-based HOCBF rows on the estimate | eqs. 15, 21, 28 |
| `robust` | `RobustSphereBarrier`: rows on the measured q with worst-case observer terms | – |
| `margins` | margin tables m(t), ṁ, m̈ tabulated once per episode | eq. 28 |
| `qp` | `SafetyQP`: min ‖u − u_nom‖² s.t. rows and the torque box, with its fallbacks | eq. 28 |
| `projection` | the exact projections behind it: one row and the box, least-distance (NNLS), active-set polish | eq. 21, Remark 1 |
| `qp_backends` | its backends behind `make_backend`: built-in exact solver, PIQP's dense API, qpsolvers | – |
| `pair_rows` | `PairBarrier`: paper and certified rows for every (arm sphere, obstacle) pair — spheres, moving spheres, planes, boxes — and their pruning | eqs. 21, 28 |
| `self_rows` | `SelfCollisionRows`: the same rows for self-collision pairs, h = ‖p_a − p_b‖² − (r_a + r_b)² with both spheres moved by q | eqs. 21, 28 |
| `_row_kernels`, `_qp_kernels` | the paper and sound rows and the exact QP, compiled (numba) | eqs. 21, 28 |
| `_certified_row_kernels`, `_pair_row_kernels` | the certified point rows and the certified pair rows, compiled (numba) | – |

Imports `esocbf_gym.models` and `esocbf_gym.estimation`; knows nothing of Gymnasium.
"""
