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
Measures are ≥ 0 and continued through zero for the gradient. Derivatives (gradient,
direction Jacobian, ``measure_bias`` = vᵀ∇²σ v, the Type test's ∂J/∂q) are in closed
form from one plant Jacobian: ∂J/∂q of the serial chain from J's columns (:mod:`.chain`),
the singular values' and vectors' perturbation (:mod:`.perturbation`). Central
differences on the plant (:mod:`.finite_differences`, :data:`FD_STEP`,
:data:`FD_STEP_BIAS` rad) only where that does not apply: a joint between the world and
E that is not revolute or prismatic, and, with rotational directions, exactly at a
translational singularity. Signs are deterministic: translational outward from the
shoulder point, rotational along the cross product of the first strong column pair.

Type (paper section 4): with N the null space of the reduced Jacobian, ``turn`` =
‖(∂u/∂q) N‖ (rad/rad) and ``c2`` = the largest |eigenvalue| of the second derivative of
the coordinate along u over null-space curves that hold the other task coordinates
(m/rad² or rad/rad²); Type 1 if c2/L (translational; L the characteristic length, m)
or c2 (rotational) exceeds max(turn, :data:`TYPE_TOL`), else Type 2 — taken on the lost
wrench, so that it does not depend on the operational point: a rotational direction u
loses only u·ω + k·v, k = −(J_v⁺)ᵀJ_ωᵀu (reported as ``coupling``); with k ≠ 0 (an
offset wrist: a force 1/|k| off Ep) its reach counts as c2·share, share =
1/√(1 + L²|k|²), and its turn as w·‖∂(k/|k|)/∂q N‖ + (1 − w)·turn, w = 1 − share²
(:func:`.blocks.lost_wrench`; not inside a translational neighbourhood, where u alone is
used). A Type 2 direction also reports ``hold_jacobian`` = ∂c/∂q N Nᵀ, the turning that
internal motion causes. The derivation, the measured table and the costs are in
BUILD_NOTES.md ("The numeric singularity model", "UR-type shoulder").
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import partial
from typing import Any, NamedTuple

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable

from drake_singular.errors import ConfigurationError
from drake_singular.opspace import check_operational_point
from drake_singular.singularities.base import (
    CONTROL_RADIUS,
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
    classify,
    oriented_base_vectors,
)
from drake_singular.singularities.chain import (
    check_count,
    check_epsilon,
    check_length,
    check_plant,
    check_task_rows,
    jacobian_derivatives,
    jacobian_second_derivative,
    joint_chain,
    serial_velocity_indices,
    shoulder_and_lever,
)
from drake_singular.singularities.finite_differences import (
    FD_STEP,
    FD_STEP_BIAS,
    configuration_stack,
    fd_derive,
    plant_jacobians,
    stack_derivative,
)
from drake_singular.singularities.perturbation import (
    Derived,
    closed_form_derive,
    rotational_block,
    translational_block,
)

__all__ = [
    "DEGENERATE_RTOL",
    "DERIVATIVES",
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
#: How the derivatives are taken: the closed form where it applies, or always the
#: finite-difference fallback (for comparison).
DERIVATIVES = ("closed_form", "finite_difference")


class TypeCoefficients(NamedTuple):
    """The numbers of the Type test of one reported singularity."""

    turn: float  # rad/rad of unit null motion: the lost wrench's turn (compared)
    c2: float  # m/rad² (translational) or rad/rad² (rotational), along the direction
    c2_dimensionless: float  # c2/L (translational) or c2·share (rotational): compared
    type: int  # 1 or 2
    measure: float  # σ (m, or dimensionless)
    kind: Kind
    direction_turn: float = 0.0  # rad/rad: the reported direction's own turn
    force_share: float = 0.0  # w = 1 − share²: the force's share of the lost wrench


class _Evaluation(NamedTuple):
    singularity: Singularity
    turn: float
    c2: float
    c2_dimensionless: float
    direction_turn: float
    force_share: float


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
        derivatives: ``"closed_form"`` (default): ∂J/∂q from J's columns (serial
            chain of revolute and prismatic joints, :mod:`.chain`) and the singular
            values' and vectors' derivatives by perturbation (:mod:`.perturbation`),
            one plant Jacobian per analysis. The finite-difference fallback
            (:mod:`.finite_differences`, 2n + 1 plant Jacobians) is still used where the
            closed form does not apply — a joint between the world and E that is not
            revolute or prismatic, or E's body not joined to the world — and exactly
            at a translational singularity when rotational directions are reported.
            ``"finite_difference"``: always the fallback.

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
        derivatives: str = "closed_form",
    ):
        check_plant(plant)
        if derivatives not in DERIVATIVES:
            raise ConfigurationError(
                f"derivatives must be one of {DERIVATIVES}, got {derivatives!r}"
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
        self._ctx = plant.CreateDefaultContext()  # scratch context for the FD fallback
        self._maps = self._make_maps()
        self._pairs = np.triu_indices(n, 1)
        self._chain = joint_chain(plant, frame_E)
        serial = serial_velocity_indices(plant, frame_E)
        #: velocity indices of the serial chain (base first) if the closed form applies
        self._serial = serial if derivatives == "closed_form" else None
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
        self._eps_t = eps_t
        self.names = tuple(f"trans{i}" for i in range(k_t)) + tuple(f"rot{i}" for i in range(k_r))
        self.epsilons = {name: eps_t if name.startswith("trans") else eps_r for name in self.names}

    # ----------------------------------------------------------------- evaluation core
    def _check_plant(self, plant: MultibodyPlant) -> None:
        if plant is not self._plant:
            raise ConfigurationError(
                "GenericSingularities: analyze() needs the plant it was built with"
            )

    def _jacobians(self, Q: np.ndarray) -> np.ndarray:
        """Task Jacobians (K × m × n) at the configurations Q (K × n), on the scratch context."""
        return plant_jacobians(self._plant, self._ctx, self._frame_E, self._p, self._rows, Q)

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
    @property
    def uses_closed_form(self) -> bool:
        """True if the derivatives are taken in closed form (a serial chain of revolute
        and prismatic joints from the world to E), False on the FD fallback."""
        return self._serial is not None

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

    def analyze_for_control(
        self, plant: MultibodyPlant, context: Any, v: np.ndarray | None = None
    ) -> list[Singularity]:
        """:meth:`analyze` with the Type test (the reduced null spaces, the lost wrench:
        most of an analysis's cost) only where |σ| < ``CONTROL_RADIUS`` ε, the
        only singularities whose Type the controller reads; the others have type 0, no
        direction Jacobian and a zero measure bias (the compiled analysis skips ∂u/∂q
        and σ'' there)."""
        return [r.singularity for r in self._evaluate(plant, context, v, CONTROL_RADIUS)]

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
                direction_turn=r.direction_turn,
                force_share=r.force_share,
            )
        return out

    # ------------------------------------------------------------------ internals
    def _evaluate(
        self, plant: MultibodyPlant, context: Any, v: Any, within: float | None = None
    ) -> list[_Evaluation]:
        self._check_plant(plant)
        q = np.asarray(plant.GetPositions(context), float)
        if v is None:
            v = plant.GetVelocities(context)
        v = np.asarray(v, float).reshape(self._n)
        if self._serial is not None:
            out = self._evaluate_closed_form(context, v, within)
            if out is not None:
                return out
        return self._evaluate_fd(q, v, within)

    def _point(self, context: Any) -> np.ndarray:
        W = self._plant.world_frame()
        return self._plant.CalcPointsPositions(
            context, self._frame_E, self._p.reshape(3, 1), W
        ).ravel()

    def _evaluate_closed_form(
        self, context: Any, v: np.ndarray, within: float | None = None
    ) -> list[_Evaluation] | None:
        """The closed form (one plant Jacobian and the point); None exactly at a
        translational singularity with a rotational block (the FD fallback's case)."""
        assert self._serial is not None
        W, rows = self._plant.world_frame(), list(self._rows)
        J6 = self._plant.CalcJacobianSpatialVelocity(
            context, JacobianWrtVariable.kV, self._frame_E, self._p, W, W
        )
        J, dJ = J6[rows], jacobian_derivatives(J6, self._serial)[:, rows, :]
        moving = bool(np.any(v))
        J2 = jacobian_second_derivative(J6, self._serial, v)[rows] if moving else None
        trans, rot = block_svds(J[None], dJ, self._trans, self._rot, self._r_t, self._r_r)
        if trans is not None and int(trans.degenerate[0]) and self._k[ROTATIONAL]:
            return None
        vv = v if moving else None
        p_Ep = self._point(context)
        found = []
        for kind, prefix, blk in ((TRANSLATIONAL, "trans", trans), (ROTATIONAL, "rot", rot)):
            if not self._k[kind]:
                continue
            assert blk is not None
            if kind == TRANSLATIONAL:
                bd = translational_block(J, dJ, J2, self._trans)
            else:
                bd = rotational_block(J, dJ, J2, vv, self._trans, self._rot)
            bd = bd._replace(A=blk.A[0])  # the SVD's (accurate next to a singularity)
            U, S, T = blk.U[0], blk.S[0], self._maps[kind][1]

            derive = partial(closed_form_derive, U, S, bd, T, vv)
            found += self._candidates(kind, prefix, blk, p_Ep, derive)
        return self._classify(J, dJ, found, within)

    def _evaluate_fd(
        self, q: np.ndarray, v: np.ndarray, within: float | None = None
    ) -> list[_Evaluation]:
        """The finite-difference fallback (:mod:`.finite_differences`)."""
        vnorm = float(np.linalg.norm(v))
        J = self._jacobians(configuration_stack(q, v))
        dJ = stack_derivative(J)
        trans, rot = block_svds(J, dJ, self._trans, self._rot, self._r_t, self._r_r)
        self._plant.SetPositions(self._ctx, q)
        p_Ep = self._point(self._ctx)
        # no second difference across a discontinuous hold space (see the module doc)
        rot_undefined = trans is not None and bool(trans.ambiguous[0])  # type: ignore[index]
        found = []
        for kind, prefix, blk in ((TRANSLATIONAL, "trans", trans), (ROTATIONAL, "rot", rot)):
            if not self._k[kind]:
                continue
            assert blk is not None
            T, undefined = self._maps[kind][1], kind == ROTATIONAL and rot_undefined

            derive = partial(fd_derive, blk, T, vnorm, undefined)
            found += self._candidates(kind, prefix, blk, p_Ep, derive)
        return self._classify(J[0], dJ, found, within)

    def _candidates(
        self,
        kind: Kind,
        prefix: str,
        blk: Block,
        p_Ep: np.ndarray,
        derive: Callable[[np.ndarray, int, int, bool], Derived],
    ) -> list[Candidate]:
        """The block's reported directions with their measures and derivatives
        (``derive(u, i, deg0, degenerate)`` -> σ, ∂σ/∂q, ∂axis/∂q, vᵀ∇²σ v)."""
        T = self._maps[kind][1]
        deg0 = int(blk.degenerate[0])
        base = oriented_base_vectors(kind, blk, self._k[kind], T, p_Ep - self._o_ref, self._pairs)
        out = []
        for i, u in enumerate(base):
            sigma, grad, du, bias = derive(u, i, deg0, i < deg0)
            out.append(
                Candidate(
                    kind=kind,
                    name=f"{prefix}{i}",
                    u=u,
                    axis=T @ u,
                    sigma=sigma,
                    grad=grad,
                    du=du,
                    bias=bias,
                    B=self._maps[kind][0],
                )
            )
        return out

    def _classify(
        self, J: np.ndarray, dJ: np.ndarray, found: list[Candidate], within: float | None = None
    ) -> list[_Evaluation]:
        """The Type test of each candidate against the other active ones (those with
        σ < within·ε only, where ``within`` is given)."""
        L, idx = self.characteristic_length, (self._trans, self._rot)
        T_t = self._maps[TRANSLATIONAL][1]
        args = (J, dJ, found, self.epsilons, L, idx, TYPE_TOL)
        results = classify(*args, eps_t=self._eps_t, T_t=T_t, within=within)
        return [_Evaluation(*r) for r in results]
