"""Numeric singularity model for any MultibodyPlant arm (SVD of the Jacobian blocks).

:class:`GenericSingularities` finds the singular directions of the task Jacobian of a
point Ep of a frame E without knowing the arm's kinematics, block-wise as the
controller uses them (:mod:`drake_singular.singularities.frame`):

- **translational**: left singular vectors of ``J_v`` with small singular values; the
  measure is the singular value (m: m/s of the point per rad/s of the best joint motion);
- **rotational**: left singular vectors of ``J_ω P_v`` (the rotational block on the
  motions that hold the point, P_v the null space of J_v at its generic rank; at an exact
  translational singularity its limit from the regular neighbours); the measure is the
  singular value (dimensionless, rad/s per rad/s).

A fixed number of each is reported, smallest first, named ``trans0, …`` and ``rot0, …``.
Measures are ≥ 0 and continued through zero for the gradient (central differences,
:data:`FD_STEP` rad; ``measure_bias`` a second difference along v, :data:`FD_STEP_BIAS`
rad). Signs are deterministic: translational outward from the shoulder point,
rotational along the cross product of the first strong column pair.

Type (paper section 4): with N the null space of the reduced Jacobian, ``turn`` =
‖(∂u/∂q) N‖ (rad/rad) and ``c2`` = the largest |eigenvalue| of the second derivative of
the coordinate along u over null-space curves that hold the other task coordinates
(m/rad² or rad/rad²); Type 1 if c2/L (translational; L the characteristic length, m)
or c2 (rotational) exceeds max(turn, :data:`TYPE_TOL`), else Type 2. The derivation,
the measured table and the costs are in BUILD_NOTES.md ("The numeric singularity model").
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable

from drake_singular.errors import ConfigurationError
from drake_singular.opspace import check_operational_point
from drake_singular.singularities.base import (
    ROTATIONAL,
    TRANSLATIONAL,
    Kind,
    Singularity,
    SingularityModel,
)
from drake_singular.singularities.blocks import (
    DEGENERATE_RTOL,
    RANK_RTOL,
    Block,
    Candidate,
    block_svds,
    continue_vector,
    oriented_base_vectors,
    reduced_null_space,
    type_numbers,
)
from drake_singular.singularities.chain import (
    check_count,
    check_epsilon,
    check_length,
    check_task_rows,
    joint_chain,
    shoulder_and_lever,
)

__all__ = [
    "DEGENERATE_RTOL",
    "FD_STEP",
    "FD_STEP_BIAS",
    "RANK_RTOL",
    "ROW_NAMES",
    "TYPE_TOL",
    "GenericSingularities",
    "TypeCoefficients",
]

#: Spatial-velocity rows, Drake order ``[ω; v]``.
ROW_NAMES = ("wx", "wy", "wz", "vx", "vy", "vz")
#: Below this (per rad, dimensionless) neither the turn nor c2 counts: Type 2 (the point
#: cannot be moved along the direction through the null space).
TYPE_TOL = 1e-6
FD_STEP = 1e-5  # rad, central differences for gradients and direction Jacobians
FD_STEP_BIAS = 1e-4  # rad, second difference along v for measure_bias


class TypeCoefficients(NamedTuple):
    """The numbers of the Type test of one reported singularity."""

    turn: float  # rad of the direction per rad of unit null motion
    c2: float  # m/rad² (translational) or rad/rad² (rotational)
    c2_dimensionless: float  # c2/L (translational) or c2
    type: int  # 1 or 2
    measure: float  # σ (m, or dimensionless)
    kind: Kind


class _Evaluation(NamedTuple):
    singularity: Singularity
    turn: float
    c2: float
    c2_dimensionless: float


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
        ConfigurationError: on any invalid argument, naming it and its value.
    """

    DEFAULT_EPSILON_TRANSLATIONAL = 0.04
    DEFAULT_EPSILON_ROTATIONAL = 0.07
    _plant: MultibodyPlant

    def __init__(
        self,
        plant: MultibodyPlant,
        frame_E: Frame,
        *,
        p_EoEp_E: Sequence[float] = (0.0, 0.0, 0.0),
        task_rows: Sequence[int] | None = None,
        characteristic_length: float | None = None,
        epsilon_translational: float = DEFAULT_EPSILON_TRANSLATIONAL,
        epsilon_rotational: float = DEFAULT_EPSILON_ROTATIONAL,
        num_translational: int | None = None,
        num_rotational: int | None = None,
    ):
        if not isinstance(plant, MultibodyPlant):
            raise ConfigurationError(f"plant must be a MultibodyPlant, got {type(plant).__name__}")
        if not plant.is_finalized():
            raise ConfigurationError("GenericSingularities: the plant must be finalized")
        if plant.num_positions() != plant.num_velocities():
            raise ConfigurationError(
                "GenericSingularities needs q̇ = v (revolute/prismatic joints only); the plant "
                f"has {plant.num_positions()} positions and {plant.num_velocities()} velocities"
            )
        p = check_operational_point(plant, frame_E, p_EoEp_E)
        n = plant.num_velocities()
        rows = check_task_rows(task_rows, n)
        eps_t = check_epsilon("epsilon_translational", epsilon_translational)
        eps_r = check_epsilon("epsilon_rotational", epsilon_rotational)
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
        self._chain = joint_chain(plant, frame_E)
        self._o_ref, L_default = shoulder_and_lever(plant, frame_E, p, self._chain)
        if characteristic_length is not None:
            self.characteristic_length = check_length(characteristic_length)
        elif L_default > 1e-6:
            self.characteristic_length = L_default
        else:
            raise ConfigurationError(
                "cannot infer characteristic_length (no revolute joint with a lever arm "
                "to Ep); pass characteristic_length in m"
            )
        m_t, m_r = len(self._trans), len(self._rot)
        self._r_t = m_t  # generic rank of J_v (m ≤ n is enforced)
        self._r_r = m_r  # generic rank of J_ω P_v (n − m_t ≥ m_r)
        k_t = check_count("num_translational", num_translational, m_t)
        k_r = check_count("num_rotational", num_rotational, m_r)
        self._k = {TRANSLATIONAL: k_t, ROTATIONAL: k_r}
        self.names = tuple(f"trans{i}" for i in range(k_t)) + tuple(f"rot{i}" for i in range(k_r))
        self.epsilons = {name: eps_t if name.startswith("trans") else eps_r for name in self.names}

    # ----------------------------------------------------------------- evaluation core
    def _check_plant(self, plant: MultibodyPlant) -> None:
        if plant is not self._plant:
            raise ConfigurationError(
                "GenericSingularities: analyze() needs the plant it was built with"
            )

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

    def _make_maps(self) -> dict[Kind, tuple[np.ndarray, np.ndarray]]:
        """kind → (6 × m_b: block coordinates → [ω; v] in W, 3 × m_b: → the 3-D axis)."""
        maps = {}
        for kind, idx in ((TRANSLATIONAL, self._trans), (ROTATIONAL, self._rot)):
            B = np.zeros((6, len(idx)))
            for col, i in enumerate(idx):
                B[self._rows[i], col] = 1.0
            maps[kind] = (B, B[3:] if kind == TRANSLATIONAL else B[:3])
        return maps

    # ------------------------------------------------------------------ public API
    def singular_values(self, plant: MultibodyPlant, context: Any) -> np.ndarray:
        """Singular values (descending) of the scaled task Jacobian, rows ``[L·ω; v]``
        (task rows only), in m/s per rad/s."""
        self._check_plant(plant)
        J = self._jacobians(plant.GetPositions(context)[None, :])[0]
        return np.linalg.svd(self._scaled(J), compute_uv=False)

    def rank(self, plant: MultibodyPlant, context: Any) -> int:
        """rank of the task Jacobian (σ > 1e-9 σ_max of the scaled Jacobian)."""
        s = self.singular_values(plant, context)
        return int(np.sum(s > RANK_RTOL * max(s[0], 1e-300))) if len(s) else 0

    def analyze(
        self, plant: MultibodyPlant, context: Any, v: np.ndarray | None = None
    ) -> list[Singularity]:
        """All reported singularities at the context's q (active or not), in ``names`` order.

        ``v``: joint velocities for ``measure_bias``; None takes the context's, as
        :class:`~drake_singular.singularities.Puma560Singularities` does (v = 0 skips
        the second difference).
        """
        return [r.singularity for r in self._evaluate(plant, context, v)]

    def type_coefficients(self, plant: MultibodyPlant, context: Any) -> dict[str, TypeCoefficients]:
        """name → the numbers of the Type test at the context's q (see the module doc)."""
        out = {}
        for r in self._evaluate(plant, context, np.zeros(self._n)):
            s = r.singularity
            out[s.name] = TypeCoefficients(
                turn=r.turn,
                c2=r.c2,
                c2_dimensionless=r.c2_dimensionless,
                type=s.type,
                measure=s.measure,
                kind=s.kind,
            )
        return out

    # ------------------------------------------------------------------ internals
    def _evaluate(self, plant: MultibodyPlant, context: Any, v: Any) -> list[_Evaluation]:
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
        trans, rot = block_svds(J, dJ, self._trans, self._rot, self._r_t, self._r_r)
        self._plant.SetPositions(self._ctx, q)
        p_Ep = self._plant.CalcPointsPositions(
            self._ctx, self._frame_E, self._p.reshape(3, 1), self._plant.world_frame()
        ).ravel()
        # no second difference across a discontinuous hold space (see the module doc)
        rot_undefined = trans is not None and bool(trans.ambiguous[0])  # type: ignore[index]
        found = []
        for kind, prefix, blk in ((TRANSLATIONAL, "trans", trans), (ROTATIONAL, "rot", rot)):
            if not self._k[kind]:
                continue
            assert blk is not None
            undefined = kind == ROTATIONAL and rot_undefined
            found += self._candidates(kind, prefix, blk, p_Ep, vnorm, undefined)
        return self._classify(J[0], dJ, found)

    def _candidates(
        self, kind: Kind, prefix: str, blk: Block, p_Ep: np.ndarray, vnorm: float, undefined: bool
    ) -> list[Candidate]:
        """The block's reported directions with their measures and derivatives."""
        n, h = self._n, FD_STEP
        plus, minus = slice(1, 2 * n + 1, 2), slice(2, 2 * n + 2, 2)
        T = self._maps[kind][1]
        deg0 = int(blk.degenerate[0])
        base = oriented_base_vectors(kind, blk, self._k[kind], T, p_Ep - self._o_ref, self._pairs)
        out = []
        for i, u in enumerate(base):
            degenerate = i < deg0
            uk, sk, wk = continue_vector(blk, u, deg0 if degenerate else 1)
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
            if vnorm > 0 and not undefined:
                s0 = 0.0 if degenerate else sk[0]
                bias = vnorm**2 * (s_signed[-2] + s_signed[-1] - 2 * s0) / FD_STEP_BIAS**2
            out.append(
                Candidate(
                    kind=kind,
                    name=f"{prefix}{i}",
                    u=u,
                    axis=T @ u,
                    sigma=float(sk[0]),
                    grad=grad,
                    du=du,
                    bias=float(bias),
                    B=self._maps[kind][0],
                )
            )
        return out

    def _task_vector(self, c: Candidate) -> np.ndarray:
        """A singular direction in task-row coordinates."""
        t = np.zeros(len(self._rows))
        idx = self._trans if c.kind == TRANSLATIONAL else self._rot
        t[idx] = c.u
        return t

    def _classify(self, J: np.ndarray, dJ: np.ndarray, found: list[Candidate]) -> list[_Evaluation]:
        """The Type test of each candidate against the other active ones."""
        results = []
        cache: dict[tuple[str, ...], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        for c in found:
            others = [g for g in found if g is not c and g.sigma < self.epsilons[g.name]]
            key = tuple(sorted([c.name] + [g.name for g in others]))
            if key not in cache:
                D = np.column_stack([self._task_vector(g) for g in [c] + others])
                cache[key] = reduced_null_space(J, dJ, D)
            tn = type_numbers(J, c, self._task_vector(c), cache[key])
            c2d = tn.c2 / self.characteristic_length if c.kind == TRANSLATIONAL else tn.c2
            typ = 1 if c2d > max(tn.turn, TYPE_TOL) else 2
            singularity = Singularity(
                name=c.name,
                type=typ,
                measure=c.sigma,
                gradient=c.grad,
                epsilon=self.epsilons[c.name],
                direction=c.B @ c.u,
                kind=c.kind,
                direction_jacobian=c.du,
                measure_bias=c.bias,
                turn_axis=tn.turn_axis if typ == 2 else None,
                reach_sign=tn.reach_sign if typ == 1 else 0.0,
            )
            results.append(_Evaluation(singularity, tn.turn, tn.c2, c2d))
        return results
