"""Numeric singularity model for any MultibodyPlant arm (SVD of the Jacobian blocks).

:class:`GenericSingularities` finds the singular directions of the task Jacobian of a
point Ep of a frame E without knowing the arm's kinematics, in the block-wise form the
controller uses (see :mod:`drake_singular.singularities`):

- **translational** directions are left singular vectors of the translational block
  ``J_v`` with small singular values; the measure is the singular value (m, i.e. m/s of
  the point per rad/s of the best joint motion);
- **rotational** directions are left singular vectors of the rotational block
  restricted to the motions that hold the point, ``J_ω P_v``; the measure is the
  singular value (dimensionless, rad/s per rad/s).

A fixed number of each is reported, smallest first, named ``trans0, trans1, …`` and
``rot0, …``, so a controller gets a measure vector of fixed size.

The hold space P_v
    ``P_v`` projects onto the null space of ``J_v`` *at its generic rank* (the number of
    translational task rows): exactly at a translational singularity ``J_v`` loses rank
    and its exact null space gains the motion that is singular there (for the PUMA at
    the elbow lock: the elbow null motion), which holds the point only at that one
    configuration. Counting it would make the rotational measure jump at every exact
    translational singularity (PUMA elbow+wrist lock at q4 = 0.7: the exact-null
    rotational block has full rank, so the wrist measure would read ≠ 0 *at* the elbow
    lock and ≈ 0 next to it). There, the lost row direction is replaced by its limit
    from the neighbouring regular configurations, found from ∂J_v/∂q: the direction of
    the enlarged null space on which the singular rows start to act at first order.
    Where that limit depends on the direction of approach (the 3R arm fully stretched,
    q2 = q3 = 0) the rotational measure has no continuous extension.

Derivatives
    Everything is evaluated at q and at q ± h·e_j (central differences on the plant,
    h = 1e-5 rad; 2n + 1 Jacobians). ``gradient`` is the central difference of the
    singular value *continued through zero* (the sign follows the right singular
    vector, so exactly at a singularity it is ± the gradient of the smooth signed
    branch, with the sign made deterministic: largest component positive);
    ``direction_jacobian`` is the central difference of the sign-aligned direction;
    ``measure_bias`` = vᵀ∇²σ v is a second difference along v (step 1e-4 rad).
    Agreement with the standard formula ∂σ/∂q_j = uᵀ(∂J/∂q_j)w is tested.

Signs (deterministic, no memory between calls)
    translational: u·(p_Ep − o) ≥ 0, outward from the shoulder point o (the point of
    the first joint's axis closest to the second joint's axis, or the first joint's
    origin if they are parallel) — for the PUMA exactly the analytic elbow sign
    (shoulder → wrist) and overhead sign (z1). Rotational: u·(m_a × m_b) ≥ 0 for the
    first pair of columns (joint order) of ``J_ω P_v`` whose cross product is at least
    half the largest — for the PUMA wrist (z3, z4), the analytic unit(z3 × z4). A
    rotational task with one row (planar arms) has u = +row axis. Within a block the
    names follow the sorted singular values, so two of them swap names where their
    singular values cross; exactly at a double singularity (both zero) the first is
    the outward one (PUMA elbow + overhead: trans0 = the elbow direction).

Type (what the controller may do, paper section 4)
    Let N be an orthonormal basis of the null space of the reduced Jacobian J_r (task
    rows ⟂ this direction and every other active one deleted). ``turn`` = ‖(∂u/∂q) N‖
    (rad of the direction per rad of null motion) and ``c2`` = the largest |eigenvalue|
    of the second derivative of the coordinate along u over null-space curves that hold
    the J_r coordinates, x'' = (I − J J_r⁺ Eᵀ)·(∂J/∂q[n])n (m/rad² or rad/rad²; for a
    translational u at the singularity it equals u·(x(q+hn) + x(q−hn) − 2x(q))/h²
    because uᵀJ_v = 0; for a rotation, orientation is no vector function of q, so the
    curve is needed: the 3R tip angle q1+q2+q3 is linear in q). With the dimensionless
    c̃2 = c2/L (translational) or c2 (rotational): **Type 1** if c̃2 > max(turn, 1e-6)
    (null motion moves the point along the direction at second order), else **Type 2**
    (it turns the direction at first order, or does nothing). Measured at exact locks:

    ==========================  =====  =========  =====  ====
    singularity                 turn   c2         c̃2     type
    ==========================  =====  =========  =====  ====
    PUMA elbow (trans0)         0.077  0.128 m    0.205  1
    PUMA overhead (trans0)      0.494  0.0393 m   0.063  2
    PUMA wrist (rot0)           0.707  0          0      2
    3R q2 = 0, q3 = 0.7 (rot0)  0      0.704      0.704  1
    3R stretched (trans0)       0.062  0.181 m    0.121  1
    ==========================  =====  =========  =====  ====

    (per rad of a unit null motion n; L = 0.625 m for the PUMA, 1.5 m for the 3R). At
    the overhead lock the null motion also moves the point outward along z1 at second
    order, c2 = d3·n1² (the lock is the inner cylinder of radius d3 about axis 1), but
    turning z1 (0.49 rad/rad) dominates c̃2 = 0.063 by 8×. The generic elbow direction turns
    a little (0.077) where the analytic one does not, because the null motion leaves
    the lock at first order and the least-reachable direction off the lock is not the
    shoulder→wrist line. For a redundant arm N also holds its self-motion, which may
    turn u; the test then leans to Type 2.

Measures are singular values, ≥ 0 (not signed like the analytic s_e); the neighbourhood
σ < ε is what they are for. ``analyze`` costs ≈ 1.5 ms on the PUMA (the analytic model
≈ 0.15 ms): benchmarks/bench_analysis.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable, RevoluteJoint

from drake_singular.opspace import check_operational_point
from drake_singular.singularities.base import (
    ROTATIONAL,
    TRANSLATIONAL,
    Singularity,
    SingularityModel,
)

#: Spatial-velocity rows, Drake order ``[ω; v]``.
ROW_NAMES = ("wx", "wy", "wz", "vx", "vy", "vz")
#: Relative tolerance for rank(J) and for J_r's rank (σ > RANK_RTOL · σ_max).
RANK_RTOL = 1e-9
#: A singular value below DEGENERATE_RTOL · σ_max of its block is treated as exactly 0.
DEGENERATE_RTOL = 1e-8
#: Below this (per rad, dimensionless) neither the turn nor c2 counts: Type 2 (the point
#: cannot be moved along the direction through the null space).
TYPE_TOL = 1e-6
FD_STEP = 1e-5  # rad, central differences for gradients and direction Jacobians
FD_STEP_BIAS = 1e-4  # rad, second difference along v for measure_bias


@dataclass
class _Block:
    """SVD data of one block (translational or rotational) at the K configurations."""

    U: np.ndarray  # K × m_b × m_b left singular vectors (block-row coordinates)
    S: np.ndarray  # K × r singular values, descending (r = structural rank)
    A: np.ndarray  # K × m_b × n: the block on its motions (J_v, or J_ω P_v)
    degenerate: np.ndarray  # K: number of singular values treated as exactly 0
    ambiguous: np.ndarray | None = None  # K: hold-space limit depends on the approach


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b along axis 0 (np.cross costs ~10 µs per call in this loop)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


class GenericSingularities(SingularityModel):
    """Singularities of the task Jacobian of point Ep of ``frame_E``, found by SVD.

    Args:
        plant: a finalized MultibodyPlant of the arm (every position is a joint
            coordinate with q̇ = v).
        frame_E: the operational frame, a frame of ``plant``.
        p_EoEp_E: the operational point Ep in E (m).
        task_rows: indices into ``[ωx, ωy, ωz, vx, vy, vz]`` (W) of the controlled
            task; default all 6. A planar arm in the x-y plane uses ``(2, 3, 4)``.
            At most ``plant.num_velocities()`` rows.
        characteristic_length: L (m) scaling the rotational rows in
            :meth:`singular_values` (rows ``[L·ω; v]``, both in m/s per rad/s) and the
            Type test. Default: the largest lever arm at the default configuration,
            max_j distance(Ep, axis of revolute joint j) over the joints between the
            world and E (PUMA wrist centre: 0.625 m, the shoulder axis; 3R tip: 1.5 m).
            It is not the distance from the first joint's origin: for the PUMA that
            counts the 0.67 m pedestal, which no joint swings.
        epsilon_translational: ε of the translational measures (m), > 0. Default
            0.04 m. On the PUMA σ ≈ s_o at the overhead lock (same neighbourhood as the
            analytic ε = 0.04 m) and σ ≈ 0.44 s_e at the elbow (|s_e| < 0.09 m).
        epsilon_rotational: ε of the rotational measures (dimensionless), > 0. Default
            0.07: at the PUMA wrist σ ≈ sin(q5)/√2, so |q5| < 5.7° as the analytic
            ε = 0.10 on s_w = sin q5.
        num_translational, num_rotational: how many of the smallest singular values
            of each block to report; default (rows of the block − 1), at least 1 if
            the block has rows (PUMA: 2 and 2; 3R with rows (2, 3, 4): 1 and 1).

    Raises:
        ValueError: on any invalid argument, naming it and its value.
    """

    DEFAULT_EPSILON_TRANSLATIONAL = 0.04
    DEFAULT_EPSILON_ROTATIONAL = 0.07

    def __init__(
        self,
        plant: MultibodyPlant,
        frame_E: Frame,
        *,
        p_EoEp_E=(0.0, 0.0, 0.0),
        task_rows=None,
        characteristic_length: float | None = None,
        epsilon_translational: float = DEFAULT_EPSILON_TRANSLATIONAL,
        epsilon_rotational: float = DEFAULT_EPSILON_ROTATIONAL,
        num_translational: int | None = None,
        num_rotational: int | None = None,
    ):
        if not isinstance(plant, MultibodyPlant):
            raise ValueError(f"plant must be a MultibodyPlant, got {type(plant).__name__}")
        if not plant.is_finalized():
            raise ValueError("GenericSingularities: the plant must be finalized")
        if plant.num_positions() != plant.num_velocities():
            raise ValueError(
                "GenericSingularities needs q̇ = v (revolute/prismatic joints only); the plant "
                f"has {plant.num_positions()} positions and {plant.num_velocities()} velocities"
            )
        p = check_operational_point(plant, frame_E, p_EoEp_E)
        n = plant.num_velocities()
        rows = self._validate_rows(task_rows, n)
        self._eps = {}
        for label, val in (
            ("epsilon_translational", epsilon_translational),
            ("epsilon_rotational", epsilon_rotational),
        ):
            try:
                x = float(val)
            except (TypeError, ValueError):
                raise ValueError(f"{label} must be a number > 0, got {val!r}") from None
            if not (math.isfinite(x) and x > 0):
                raise ValueError(f"{label} must be finite and > 0, got {val!r}")
            self._eps[label] = x

        self._plant = plant
        self._frame_E = frame_E
        self._p = p
        self._n = n
        self._rows = rows
        self._rot = [i for i, r in enumerate(rows) if r < 3]  # positions in the task rows
        self._trans = [i for i, r in enumerate(rows) if r >= 3]
        self._ctx = plant.CreateDefaultContext()  # scratch context for the FD stack
        self._maps = self._make_maps()
        self._pairs = np.triu_indices(n, 1)
        self._chain = self._joint_chain(plant, frame_E)
        o_ref, L_default = self._geometry_at_default()
        self._o_ref = o_ref
        if characteristic_length is None:
            if not L_default > 1e-6:
                raise ValueError(
                    "cannot infer characteristic_length (no revolute joint with a lever arm "
                    "to Ep); pass characteristic_length in m"
                )
            L = L_default
        else:
            try:
                L = float(characteristic_length)
            except (TypeError, ValueError):
                raise ValueError(
                    "characteristic_length must be a length in m > 0, "
                    f"got {characteristic_length!r}"
                ) from None
            if not (math.isfinite(L) and L > 0):
                raise ValueError(
                    "characteristic_length must be finite and > 0 (m), "
                    f"got {characteristic_length!r}"
                )
        self.characteristic_length = L

        m_t, m_r = len(self._trans), len(self._rot)
        self._r_t = m_t  # generic rank of J_v (m ≤ n is enforced)
        self._r_r = m_r  # generic rank of J_ω P_v (n − m_t ≥ m_r)
        k_t = self._validate_count("num_translational", num_translational, m_t)
        k_r = self._validate_count("num_rotational", num_rotational, m_r)
        self._k = {TRANSLATIONAL: k_t, ROTATIONAL: k_r}
        self.names = tuple(f"trans{i}" for i in range(k_t)) + tuple(f"rot{i}" for i in range(k_r))
        self.epsilons = {
            name: (
                self._eps["epsilon_translational"]
                if name.startswith("trans")
                else self._eps["epsilon_rotational"]
            )
            for name in self.names
        }

    # ----------------------------------------------------------------- construction
    @staticmethod
    def _validate_rows(task_rows, n: int) -> tuple[int, ...]:
        if task_rows is None:
            rows = tuple(range(6))
        else:
            try:
                rows = tuple(int(r) for r in task_rows)
                ok = all(float(r) == int(r) for r in task_rows)
            except (TypeError, ValueError):
                raise ValueError(
                    f"task_rows must be indices into [ωx, ωy, ωz, vx, vy, vz] (0…5), "
                    f"got {task_rows!r}"
                ) from None
            if (
                not ok
                or not rows
                or any(r < 0 or r > 5 for r in rows)
                or len(set(rows)) != len(rows)
            ):
                raise ValueError(
                    "task_rows must be distinct indices into [ωx, ωy, ωz, vx, vy, vz] (0…5), "
                    f"got {task_rows!r}"
                )
            rows = tuple(sorted(rows))
        if len(rows) > n:
            raise ValueError(
                f"the task has {len(rows)} rows {rows} but the plant only {n} velocities, so it "
                "is singular everywhere; choose task_rows with at most that many rows "
                "(a planar arm in the x-y plane: (2, 3, 4))"
            )
        return rows

    @staticmethod
    def _validate_count(label, value, rows: int) -> int:
        if value is None:
            return max(1, rows - 1) if rows > 0 else 0
        if not isinstance(value, (int, np.integer)) or isinstance(value, bool):
            raise ValueError(f"{label} must be an integer, got {value!r}")
        if not 0 <= value <= rows:
            raise ValueError(
                f"{label} must be between 0 and {rows} (rows of the block), got {value}"
            )
        return int(value)

    @staticmethod
    def _joint_chain(plant: MultibodyPlant, frame_E: Frame) -> list:
        """The movable joints from the world to frame_E's body, base first."""
        inboard = {}
        for ji in plant.GetJointIndices():
            j = plant.get_joint(ji)
            inboard[int(j.child_body().index())] = j
        world = int(plant.world_body().index())
        chain, b = [], int(frame_E.body().index())
        while b != world and b in inboard:
            j = inboard[b]
            if j.num_velocities() > 0:
                chain.append(j)
            b = int(j.parent_body().index())
        return chain[::-1]

    def _geometry_at_default(self) -> tuple[np.ndarray, float]:
        """(shoulder point o in W, largest lever arm to Ep in m) at the default q."""
        plant, ctx = self._plant, self._plant.CreateDefaultContext()
        W = plant.world_frame()
        p = plant.CalcPointsPositions(ctx, self._frame_E, self._p.reshape(3, 1), W).ravel()
        axes = []
        for j in self._chain:
            if isinstance(j, RevoluteJoint):
                X = plant.CalcRelativeTransform(ctx, W, j.frame_on_child())
                axes.append((X.translation(), X.rotation().multiply(j.revolute_axis())))
        if not axes:
            o = np.zeros(3)
            if self._chain:
                o = plant.CalcRelativeTransform(
                    ctx, W, self._chain[0].frame_on_child()
                ).translation()
            return o, 0.0
        lever = max(np.linalg.norm((p - o) - a * (a @ (p - o))) for o, a in axes)
        o1, a1 = axes[0]
        o_ref = o1
        if len(axes) > 1:
            o2, a2 = axes[1]
            c = np.cross(a1, a2)
            if np.linalg.norm(c) > 1e-9:
                # foot on axis 1 of the common normal: t such that (o1 + t a1 − o2) ⟂ a2, c
                b = o2 - o1
                t = np.dot(np.cross(b, a2), c) / np.dot(c, c)
                o_ref = o1 + t * a1
        return np.asarray(o_ref, float).copy(), float(lever)

    # --------------------------------------------------------------- evaluation core
    def _check_plant(self, plant):
        if plant is not self._plant:
            raise ValueError("GenericSingularities: analyze() needs the plant it was built with")

    def _jacobians(self, Q: np.ndarray) -> np.ndarray:
        """Task Jacobians (K × m × n) at the configurations Q (K × n)."""
        plant, ctx, W = self._plant, self._ctx, self._plant.world_frame()
        out = np.empty((len(Q), len(self._rows), self._n))
        rows = list(self._rows)
        for k, q in enumerate(Q):
            plant.SetPositions(ctx, q)
            J = plant.CalcJacobianSpatialVelocity(
                ctx, JacobianWrtVariable.kV, self._frame_E, self._p, W, W
            )
            out[k] = J[rows]
        return out

    def _scaled(self, J: np.ndarray) -> np.ndarray:
        Js = np.array(J, dtype=float, copy=True)
        Js[..., self._rot, :] *= self.characteristic_length
        return Js

    def _blocks(self, J: np.ndarray, dJ: np.ndarray | None):
        """(translational, rotational) block SVDs over the stack J (K × m × n)."""
        K, n = J.shape[0], self._n
        r_t, r_r = self._r_t, self._r_r
        trans = rot = None
        Z = np.broadcast_to(np.eye(n), (K, n, n))
        if self._trans:
            Jv = J[:, self._trans, :]
            U, S, Vt = np.linalg.svd(Jv)
            Z = np.transpose(Vt[:, r_t:, :], (0, 2, 1)).copy()  # hold space, K × n × (n − r_t)
            rank = np.sum(S > DEGENERATE_RTOL * np.maximum(S[:, :1], 1e-300), axis=1)
            deg = r_t - rank
            ambiguous = np.zeros(K, dtype=bool)
            for k in np.flatnonzero(deg):
                if dJ is not None:
                    Z[k], ambiguous[k] = self._hold_space_limit(
                        U[k], Vt[k], int(rank[k]), int(deg[k]), dJ
                    )
            trans = _Block(U=U, S=S, A=Jv, degenerate=deg, ambiguous=ambiguous)
        if self._rot:
            MZ = J[:, self._rot, :] @ Z  # K × m_r × (n − r_t)
            U, S, _ = np.linalg.svd(MZ)
            S = S[:, :r_r]
            deg = r_r - np.sum(S > DEGENERATE_RTOL * np.maximum(S[:, :1], 1e-300), axis=1)
            rot = _Block(U=U, S=S, A=MZ @ np.transpose(Z, (0, 2, 1)), degenerate=deg)
        return trans, rot

    def _hold_space_limit(self, U, Vt, rank, deg, dJ) -> np.ndarray:
        """Hold space at an exact translational singularity: the enlarged null space of
        J_v minus the ``deg`` directions on which the singular rows start to act at first
        order (∂J_v/∂q_j, j = 1…n, from ``dJ`` (n × m × n))."""
        U0 = U[:, rank : self._r_t]  # m_t × deg
        N = Vt[rank:].T  # n × (n − rank)
        dJv = dJ[:, self._trans, :]  # n × m_t × n
        G = np.einsum("ad,jan,nk->jdk", U0, dJv, N).reshape(-1, N.shape[1])
        _, Sg, Yt = np.linalg.svd(G)
        # ambiguous: more than ``deg`` directions of the null space are acted on, so the
        # limit depends on the direction of approach (3R arm fully stretched)
        ambiguous = len(Sg) > deg and Sg[deg] > 1e-6 * max(Sg[0], 1e-300)
        return N @ Yt[deg:].T, bool(ambiguous)

    # ----------------------------------------------------------------- directions
    def _embedding(self, kind: str) -> np.ndarray:
        """6 × m_b matrix taking block coordinates to [ω; v] in W."""
        return self._maps[kind][0]

    def _axis_map(self, kind: str) -> np.ndarray:
        """3 × m_b: block coordinates → the 3-D axis of the direction."""
        return self._maps[kind][1]

    def _make_maps(self) -> dict:
        maps = {}
        for kind, idx in ((TRANSLATIONAL, self._trans), (ROTATIONAL, self._rot)):
            B = np.zeros((6, len(idx)))
            for col, i in enumerate(idx):
                B[self._rows[i], col] = 1.0
            maps[kind] = (B, B[3:] if kind == TRANSLATIONAL else B[:3])
        return maps

    def _base_vectors(self, kind: str, blk: _Block, p_Ep: np.ndarray) -> list[np.ndarray]:
        """The k smallest left singular vectors of a block at q (stack index 0), with
        the sign convention and the outward-first basis inside an exactly degenerate
        cluster."""
        k = self._k[kind]
        U, r, deg = blk.U[0], blk.S.shape[1], int(blk.degenerate[0])
        cols = [U[:, r - 1 - i].copy() for i in range(k)]
        T = self._axis_map(kind)
        if kind == TRANSLATIONAL:
            ref = T.T @ (p_Ep - self._o_ref)  # outward, in block coordinates
            scale = max(float(np.linalg.norm(ref)), 1e-300)
            if deg > 1:
                C = U[:, r - deg : r]  # the exactly singular cluster
                pr = C @ (C.T @ ref)
                if np.linalg.norm(pr) > 1e-9 * scale:
                    Qc, _ = np.linalg.qr(np.column_stack([pr, C]))
                    for i in range(min(k, deg)):
                        cols[i] = Qc[:, i]
        else:
            # u·(m_a × m_b) ≥ 0 for the first strong column pair of J_ω P_v
            M3 = T @ blk.A[0]
            a, b = self._pairs
            crosses = _cross(M3[:, a], M3[:, b]).T
            norms = np.linalg.norm(crosses, axis=1) if len(a) else np.zeros(0)
            ref, scale = None, 1.0
            if len(norms) and norms.max() > 1e-9:
                ref = T.T @ crosses[int(np.argmax(norms >= 0.5 * norms.max()))]
        out = []
        for u in cols:
            s = float(u @ ref) if ref is not None else 0.0
            if abs(s) <= 1e-9 * scale:
                s = u[np.argmax(np.abs(u))]
            out.append(u if s >= 0 else -u)
        return out

    @staticmethod
    def _continue(blk: _Block, u0: np.ndarray, cluster: int):
        """Over the stack: the left singular vector continuing ``u0`` (sign-aligned,
        K × m_b), its σ = ‖uᵀA‖ (K) and the right vector Aᵀu/σ (K × n)."""
        r = blk.S.shape[1]
        if cluster > 1:
            C = blk.U[:, :, r - cluster : r]
            u = np.einsum("kmc,kc->km", C, np.einsum("kmc,m->kc", C, u0))
            u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-300)
        else:
            C = blk.U[:, :, :r]
            cos = np.einsum("kmr,m->kr", C, u0)
            idx = np.argmax(np.abs(cos), axis=1)
            ks = np.arange(len(idx))
            u = C[ks, :, idx] * np.where(cos[ks, idx] < 0, -1.0, 1.0)[:, None]
        g = np.einsum("kmn,km->kn", blk.A, u)
        sigma = np.linalg.norm(g, axis=1)
        w = g / np.where(sigma > 0, sigma, 1.0)[:, None]
        return u, sigma, w

    # ------------------------------------------------------------------ public API
    def singular_values(self, plant: MultibodyPlant, context) -> np.ndarray:
        """Singular values (descending) of the scaled task Jacobian, rows ``[L·ω; v]``
        (task rows only), in m/s per rad/s."""
        self._check_plant(plant)
        J = self._jacobians(plant.GetPositions(context)[None, :])[0]
        return np.linalg.svd(self._scaled(J), compute_uv=False)

    def rank(self, plant: MultibodyPlant, context) -> int:
        """rank of the task Jacobian (σ > 1e-9 σ_max of the scaled Jacobian)."""
        s = self.singular_values(plant, context)
        return int(np.sum(s > RANK_RTOL * max(s[0], 1e-300))) if len(s) else 0

    def analyze(self, plant, context, v=None) -> list[Singularity]:
        """All reported singularities at the context's q (active or not), in ``names`` order.

        ``v``: joint velocities for ``measure_bias``; None takes the context's, as
        :class:`~drake_singular.singularities.Puma560Singularities` does (v = 0 skips
        the second difference).
        """
        return [r["singularity"] for r in self._evaluate(plant, context, v)]

    def type_coefficients(self, plant: MultibodyPlant, context) -> dict:
        """name → the numbers of the Type test: ``turn`` (rad/rad), ``c2`` (m/rad² or
        rad/rad²), ``c2_dimensionless`` (c2/L or c2) and ``type``."""
        out = {}
        for r in self._evaluate(plant, context, np.zeros(self._n)):
            s = r["singularity"]
            out[s.name] = {
                "turn": r["turn"],
                "c2": r["c2"],
                "c2_dimensionless": r["c2_dimensionless"],
                "type": s.type,
                "measure": s.measure,
                "kind": s.kind,
            }
        return out

    # ------------------------------------------------------------------ internals
    def _evaluate(self, plant, context, v) -> list[dict]:
        self._check_plant(plant)
        n, h = self._n, FD_STEP
        q = np.asarray(plant.GetPositions(context), float)
        if v is None:
            v = plant.GetVelocities(context)
        v = np.asarray(v, float).reshape(n)
        vnorm = float(np.linalg.norm(v))
        steps = np.repeat(np.eye(n), 2, axis=0) * np.tile([h, -h], n)[:, None]
        Q = [q[None, :], q + steps]  # q, q + h e_1, q − h e_1, …
        if vnorm > 0:
            Q.append(q + np.outer([FD_STEP_BIAS, -FD_STEP_BIAS], v / vnorm))
        J = self._jacobians(np.vstack(Q))
        plus, minus = slice(1, 2 * n + 1, 2), slice(2, 2 * n + 2, 2)
        dJ = (J[plus] - J[minus]) / (2 * h)  # n × m × n
        blocks = dict(zip((TRANSLATIONAL, ROTATIONAL), self._blocks(J, dJ), strict=True))
        self._plant.SetPositions(self._ctx, q)
        p_Ep = self._plant.CalcPointsPositions(
            self._ctx, self._frame_E, self._p.reshape(3, 1), self._plant.world_frame()
        ).ravel()

        found = []
        for kind, prefix in ((TRANSLATIONAL, "trans"), (ROTATIONAL, "rot")):
            if not self._k[kind]:
                continue
            blk = blocks[kind]
            T = self._axis_map(kind)
            deg0 = int(blk.degenerate[0])
            for i, u in enumerate(self._base_vectors(kind, blk, p_Ep)):
                degenerate = i < deg0
                uk, sk, wk = self._continue(blk, u, deg0 if degenerate else 1)
                # σ continued through zero: its sign follows the right singular vector,
                # referred to q's (or, exactly at σ = 0, to the + side of each pair)
                if degenerate:
                    ref = np.empty_like(wk)
                    ref[plus], ref[minus] = wk[plus], wk[plus]
                    if vnorm > 0:
                        ref[-2:] = wk[-2]
                else:
                    ref = np.broadcast_to(wk[0], wk.shape)
                s_signed = sk * np.where(np.sum(wk * ref, axis=1) < 0, -1.0, 1.0)
                grad = (s_signed[plus] - s_signed[minus]) / (2 * h)
                if degenerate and np.any(grad):
                    grad = grad * np.sign(grad[np.argmax(np.abs(grad))])
                axes = uk @ T.T
                du = (axes[plus] - axes[minus]).T / (2 * h)
                bias = 0.0
                # no second difference across a discontinuous hold space (see module doc)
                undefined = (
                    kind == ROTATIONAL
                    and blocks[TRANSLATIONAL] is not None
                    and bool(blocks[TRANSLATIONAL].ambiguous[0])
                )
                if vnorm > 0 and not undefined:
                    s0 = 0.0 if degenerate else sk[0]
                    bias = vnorm**2 * (s_signed[-2] + s_signed[-1] - 2 * s0) / FD_STEP_BIAS**2
                found.append(
                    dict(
                        kind=kind,
                        name=f"{prefix}{i}",
                        u=u,
                        axis=T @ u,
                        sigma=float(sk[0]),
                        grad=grad,
                        du=du,
                        bias=float(bias),
                        B=self._embedding(kind),
                    )
                )

        results, cache = [], {}
        for f in found:
            others = [g for g in found if g is not f and g["sigma"] < self.epsilons[g["name"]]]
            turn, c2, axis_turn = self._type_numbers(J[0], dJ, f, others, cache)
            c2d = c2 / self.characteristic_length if f["kind"] == TRANSLATIONAL else c2
            typ = 1 if c2d > max(turn, TYPE_TOL) else 2
            results.append(
                {
                    "singularity": Singularity(
                        name=f["name"],
                        type=typ,
                        measure=f["sigma"],
                        gradient=f["grad"],
                        epsilon=self.epsilons[f["name"]],
                        direction=f["B"] @ f["u"],
                        kind=f["kind"],
                        direction_jacobian=f["du"],
                        measure_bias=f["bias"],
                        turn_axis=axis_turn if typ == 2 else None,
                        reach_sign=f.get("reach_sign", 0.0) if typ == 1 else 0.0,
                    ),
                    "turn": turn,
                    "c2": c2,
                    "c2_dimensionless": c2d,
                }
            )
        return results

    def _task_vector(self, f) -> np.ndarray:
        """A singular direction in task-row coordinates (m)."""
        t = np.zeros(len(self._rows))
        idx = self._trans if f["kind"] == TRANSLATIONAL else self._rot
        t[idx] = f["u"]
        return t

    def _type_numbers(self, J, dJ, f, others, cache):
        """(turn, c2, turn axis) of singularity ``f`` (see the module docstring)."""
        key = tuple(sorted([f["name"]] + [g["name"] for g in others]))
        if key not in cache:
            # J_r's row space = that of P J, P the projector onto the task directions ⟂
            # the deleted ones (block-wise, as the singular frame), so (Eᵀ J)⁺ Eᵀ = (P J)⁺
            D = np.column_stack([self._task_vector(g) for g in [f] + others])
            Qd = D / np.linalg.norm(D) if D.shape[1] == 1 else np.linalg.qr(D)[0]
            P = np.eye(J.shape[0]) - Qd @ Qd.T
            PJ = P @ J
            r = J.shape[0] - D.shape[1]
            Ur, Sr, Vt = np.linalg.svd(PJ)
            N = Vt[r:].T  # structural null space of J_r (J_r has full row rank)
            inv = np.where(
                Sr[:r] > RANK_RTOL * max(Sr[0], 1e-300), 1.0 / np.maximum(Sr[:r], 1e-300), 0.0
            )
            PJ_pinv = (Vt[:r].T * inv) @ Ur[:, :r].T
            H = np.einsum("ja,jmk,kb->mab", N, dJ, N)
            cache[key] = (N, PJ_pinv, H)
        N, PJ_pinv, H = cache[key]
        if N.shape[1] == 0:
            return 0.0, 0.0, None
        DN = f["du"] @ N
        if DN.shape[1] == 1:
            turn, Ydt = float(np.linalg.norm(DN)), np.ones((1, 1))
        else:
            _, Sd, Ydt = np.linalg.svd(DN)
            turn = float(Sd[0])
        # second derivative of the u-coordinate along curves q(t) that hold J_r's
        # coordinates: x'' = (I − J J_r⁺ Eᵀ) T(n, n), T(a, b) = Σ_j a_j (∂J/∂q_j) b
        u_t = self._task_vector(f)
        rho = u_t - (u_t @ J) @ PJ_pinv
        Hu = np.tensordot(rho, H, axes=1)
        if Hu.shape == (1, 1):
            c2 = abs(float(Hu[0, 0]))
            f["reach_sign"] = float(np.sign(Hu[0, 0]))
        else:
            w = np.linalg.eigvalsh(0.5 * (Hu + Hu.T))
            c2 = float(np.max(np.abs(w)))
            f["reach_sign"] = float(np.sign(w[np.argmax(np.abs(w))]))
        axis_turn = None
        if turn > 0:
            a = _cross(f["axis"], DN @ Ydt[0])
            if np.linalg.norm(a) > 0:
                axis_turn = a / np.linalg.norm(a)
        return turn, c2, axis_turn
