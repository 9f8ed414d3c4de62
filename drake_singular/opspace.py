"""Operational-space dynamics (Khatib 1987) as plain functions on numpy arrays.

Notation (see docs of the project, and Chang & Khatib 1995):

- ``A`` (n×n): joint-space mass matrix, reflected rotor inertia included;
- ``b`` (n): Coriolis/centrifugal torques, ``g`` (n): gravity torques, so that
  ``A v̇ + b + g = Γ``;
- ``J`` (m×n): task Jacobian, ``Jdotv`` (m): the task bias acceleration J̇v.

The functions take ``A`` and solve with it (a Cholesky factorization; the
prioritized hierarchy applies A⁻¹ = L⁻ᵀL⁻¹ from one factorization per call, A being
a well-conditioned mass matrix). They raise ``numpy.linalg.LinAlgError`` when
``J A⁻¹ Jᵀ`` is singular: near a kinematic singularity use the reduced Jacobian of
:mod:`drake_singular.singularities`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable
from pydrake.systems.framework import Context

from drake_singular.errors import ConfigurationError


def spd_inverse(M: np.ndarray) -> np.ndarray:
    """(L Lᵀ)⁻¹ = L⁻ᵀ L⁻¹ of a symmetric positive definite M from its Cholesky factor
    (one triangular solve and one product: the cheapest inverse for small n in numpy).
    Raises ``numpy.linalg.LinAlgError`` if M is not positive definite."""
    L = np.linalg.cholesky(M)
    Linv = np.linalg.solve(L, np.eye(M.shape[0]))
    return Linv.T @ Linv


def ainv_jt(J: np.ndarray, A: np.ndarray) -> np.ndarray:
    """A⁻¹ Jᵀ (n×m), by a solve."""
    return np.linalg.solve(A, J.T)


def lambda_(J: np.ndarray, A: np.ndarray, *, Ainv_JT: np.ndarray | None = None) -> np.ndarray:
    """Task-space kinetic energy matrix Λ = (J A⁻¹ Jᵀ)⁻¹ (m×m, symmetric positive definite).

    Units: kg for translational rows, kg·m² for rotational rows (mixed off-diagonal).
    """
    if Ainv_JT is None:
        Ainv_JT = ainv_jt(J, A)
    inv_lambda = J @ Ainv_JT
    return spd_inverse(0.5 * (inv_lambda + inv_lambda.T))


def dynamically_consistent_inverse(
    J: np.ndarray, A: np.ndarray, *, Lambda: np.ndarray | None = None
) -> np.ndarray:
    """J̄ = A⁻¹ Jᵀ Λ (n×m), the dynamically consistent generalized inverse (paper eq. 4)."""
    Ainv_JT = ainv_jt(J, A)
    if Lambda is None:
        Lambda = lambda_(J, A, Ainv_JT=Ainv_JT)
    return Ainv_JT @ Lambda


def mu(
    J: np.ndarray,
    A: np.ndarray,
    b: np.ndarray,
    Jdotv: np.ndarray,
    *,
    Lambda: np.ndarray | None = None,
    Jbar: np.ndarray | None = None,
) -> np.ndarray:
    """Task-space Coriolis/centrifugal force μ = J̄ᵀ b − Λ J̇v (m)."""
    if Lambda is None:
        Lambda = lambda_(J, A)
    if Jbar is None:
        Jbar = dynamically_consistent_inverse(J, A, Lambda=Lambda)
    return Jbar.T @ b - Lambda @ Jdotv


def p_gravity(
    J: np.ndarray, A: np.ndarray, g: np.ndarray, *, Jbar: np.ndarray | None = None
) -> np.ndarray:
    """Task-space gravity p = J̄ᵀ g (m)."""
    if Jbar is None:
        Jbar = dynamically_consistent_inverse(J, A)
    return Jbar.T @ g


def null_space_projector(
    J: np.ndarray, A: np.ndarray, *, Jbar: np.ndarray | None = None
) -> np.ndarray:
    """Dynamically consistent null-space projector Nᵀ = I − Jᵀ J̄ᵀ (n×n), paper eq. 3.

    For every Γ₀: ``J A⁻¹ Nᵀ Γ₀ = 0`` — null-space torques cause no task acceleration.
    """
    if Jbar is None:
        Jbar = dynamically_consistent_inverse(J, A)
    return np.eye(J.shape[1]) - J.T @ Jbar.T


def pinv_null_space_projector(J: np.ndarray) -> np.ndarray:
    """Pseudo-inverse null-space projector I − Jᵀ J⁺ᵀ with J⁺ = Jᵀ(J Jᵀ)⁻¹ (n×n).

    Projects out task *forces* in the kinematic sense only: ``J A⁻¹ (I − Jᵀ J⁺ᵀ) Γ₀``
    is in general not zero, so null-space torques disturb the task (paper Figs. 1–2).
    """
    Jplus = J.T @ np.linalg.solve(J @ J.T, np.eye(J.shape[0]))
    return np.eye(J.shape[1]) - J.T @ Jplus.T


def check_plant(plant: object) -> MultibodyPlant:
    """``plant`` if it is a finalized MultibodyPlant; raises ConfigurationError otherwise."""
    if not isinstance(plant, MultibodyPlant):
        raise ConfigurationError(f"plant must be a MultibodyPlant, got {type(plant).__name__}")
    if not plant.is_finalized():
        raise ConfigurationError("plant must be finalized (call plant.Finalize()) before use")
    return plant


def check_operational_point(
    plant: MultibodyPlant, frame_E: object, p_EoEp_E: Sequence[float] | np.ndarray
) -> np.ndarray:
    """Validates that ``frame_E`` is a frame of ``plant`` and ``p_EoEp_E`` 3 finite numbers
    (m); returns the point as an array. Raises ConfigurationError (a ValueError) naming
    the bad value."""
    if not isinstance(frame_E, Frame):
        raise ConfigurationError(f"frame_E must be a Frame, got {type(frame_E).__name__}")
    try:
        same = plant.get_frame(frame_E.index()) is frame_E or (
            plant.get_frame(frame_E.index()).name() == frame_E.name()
            and frame_E.GetParentPlant() is plant
        )
    except Exception:
        same = False
    if not same:
        raise ConfigurationError(f"frame_E {frame_E.name()!r} is not a frame of this plant")
    p = np.asarray(p_EoEp_E, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ConfigurationError(f"p_EoEp_E must be 3 finite numbers, got {p_EoEp_E!r}")
    return p


@dataclass
class OpSpaceTerms:
    """What a controller needs from the plant at one state, in the world frame W.

    Attributes:
        A: mass matrix (n×n), rotor inertia included.
        b: Coriolis/centrifugal torques C(q,v)v (n).
        g: gravity torques (n); gravity compensation is +g.
        J: spatial Jacobian of point Ep of frame E, rows ``[ω; v]`` in W (6×n).
        Jdotv: bias spatial acceleration J̇v, ``[α; a]`` in W (6).
        X_WE: pose of frame E shifted to Ep (RigidTransform).
        V_WE: spatial velocity of Ep, ``[ω; v]`` in W (6).
        q: generalized positions (rad) at which the terms were evaluated (None if the
            caller did not give them; joint-space levels need them).
    """

    A: np.ndarray
    b: np.ndarray
    g: np.ndarray
    J: np.ndarray
    Jdotv: np.ndarray
    X_WE: Any
    V_WE: np.ndarray
    q: np.ndarray | None = None


def eval_opspace_terms(
    plant: MultibodyPlant,
    context: Context,
    frame_E: Frame,
    p_EoEp_E: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
) -> OpSpaceTerms:
    """Evaluates A, b, g, J, J̇v and the pose and twist of point Ep of ``frame_E``.

    ``context`` is the plant's context with q and v already set.
    """
    W = plant.world_frame()
    p = np.asarray(p_EoEp_E, dtype=float).reshape(3)
    A = plant.CalcMassMatrix(context)
    b = plant.CalcBiasTerm(context)
    g = -plant.CalcGravityGeneralizedForces(context)
    J = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, frame_E, p, W, W)
    Jdotv = plant.CalcBiasSpatialAcceleration(
        context, JacobianWrtVariable.kV, frame_E, p, W, W
    ).get_coeffs()
    X_WE = plant.CalcRelativeTransform(context, W, frame_E)
    if np.any(p):
        from pydrake.math import RigidTransform

        X_WE = X_WE @ RigidTransform(p)
    V_WE = J @ plant.GetVelocities(context)
    q = np.array(plant.GetPositions(context))
    return OpSpaceTerms(A=A, b=b, g=g, J=J, Jdotv=Jdotv, X_WE=X_WE, V_WE=V_WE, q=q)


def psd_pinv(
    M: np.ndarray,
    *,
    rtol: float = 0.0,
    scale_floor: float = 0.0,
    atol: float | None = None,
    keep_equal: bool = False,
) -> tuple[np.ndarray, int]:
    """(M⁺, number of eigenvalues dropped): the pseudo-inverse Σ vᵢvᵢᵀ/wᵢ of a symmetric
    positive semi-definite M over its eigenvalues wᵢ above a cut-off (at or above it
    if ``keep_equal``): ``rtol·max(w_max, scale_floor)`` when ``rtol`` is not 0, raised
    to ``atol`` if given; else ``atol`` (default 0).

    The one eigen-decomposition pseudo-inverse of the package: the prioritized
    hierarchy (relative cut-off with a scale floor of 1), numpy's ``pinv`` rule
    (``rtol`` relative to w_max) and truncation (``atol`` = σ_t²). M is used as given
    (callers symmetrize); units of M⁺ are the inverse of M's.
    """
    w, V = np.linalg.eigh(M)
    cutoff = 0.0 if atol is None else atol
    if rtol:
        rel = rtol * max(float(w[-1]) if w.size else 0.0, scale_floor)
        cutoff = rel if atol is None else max(atol, rel)
    keep = w >= cutoff if keep_equal else w > cutoff
    Vk = V[:, keep]
    return (Vk / w[keep]) @ Vk.T, int(w.size - np.count_nonzero(keep))


def inverse_or_pinv(M: np.ndarray, rcond: float) -> tuple[np.ndarray, bool]:
    """(M⁻¹ or M⁺, whether it is the exact inverse by Cholesky) of a symmetric PSD M.

    ``rcond`` ≤ 0: the Cholesky inverse, if M is positive definite. Otherwise (or if
    Cholesky fails) eigenvalues below ``rcond``·max(w_max, 1) are dropped — a task
    direction the null space cannot reach (:func:`psd_pinv`).
    """
    M = 0.5 * (M + M.T)
    if rcond <= 0:
        try:
            return spd_inverse(M), True
        except np.linalg.LinAlgError:
            pass
    return psd_pinv(M, rtol=rcond, scale_floor=1.0)[0], False


@dataclass
class Task:
    """One level of a prioritized operational-space hierarchy.

    Attributes:
        J: task Jacobian (m×n).
        xdd: desired task acceleration (m).
        Jdotv: task bias acceleration J̇v (m).
        rcond: 0 for a task that must be exactly achievable (Cholesky), else the
            relative threshold below which directions of ``J A⁻¹ Nᵀ Jᵀ`` are dropped.
    """

    J: np.ndarray
    xdd: np.ndarray
    Jdotv: np.ndarray
    rcond: float = 0.0


def prioritized_torques(
    A: np.ndarray, b: np.ndarray, tasks: list[Task], *, Ainv: np.ndarray | None = None
) -> np.ndarray:
    """Torques (gravity excluded) that realize ``tasks`` in strict priority order.

    Level k acts only through the dynamically consistent null space of levels < k:
    with Nₚᵀ the projector of the levels above, ``Λₖ = (Jₖ A⁻¹ Nₚᵀ Jₖᵀ)⁻¹`` and
    ``Γₖ = Nₚᵀ Jₖᵀ Λₖ (ẍₖ − J̇ₖv − Jₖ A⁻¹(Γ_<ₖ − b))``, so every higher task's
    acceleration is unchanged (paper eq. 3 applied recursively). With the
    first task the full, well-conditioned task this is Γ = Jᵀ(Λ F* + μ).

    A level that is square (n rows) and exactly invertible (``rcond`` 0, Cholesky)
    leaves no null space (Nᵀ = 0): the levels below it are skipped.

    The caller adds gravity compensation g (so that A v̇ = Γ − b). ``Ainv``: A⁻¹ if
    the caller has it (it is computed here otherwise, by Cholesky).
    """
    n = A.shape[0]
    if Ainv is None:
        Ainv = mass_matrix_inverse(A)
    tau = np.zeros(n)
    NT = None  # Nₚᵀ; None is the identity (no level above)
    vdot = -(Ainv @ b)  # acceleration under the torques so far
    last = len(tasks) - 1
    for level, task in enumerate(tasks):
        m = task.J.shape[0]
        if m == 0:
            continue
        JNt = task.J.T if NT is None else NT @ task.J.T  # Nₚᵀ Jₖᵀ (n×m)
        Ainv_JNt = Ainv @ JNt
        M = task.J @ Ainv_JNt
        Lam, exact = inverse_or_pinv(M, task.rcond)
        f = Lam @ (task.xdd - task.Jdotv - task.J @ vdot)
        tau += JNt @ f
        if level == last or (exact and m == n):
            break  # nothing below, or no null space left
        vdot += Ainv_JNt @ f
        # Nₚᵀ ← Nₚᵀ − J_{k|p}ᵀ J̄_{k|p}ᵀ with J_{k|p} = Jₖ Nₚ, J̄ = A⁻¹ J_{k|p}ᵀ Λ
        P = JNt @ (Lam @ Ainv_JNt.T)
        NT = (np.eye(n) - P) if NT is None else (NT - P)
    return tau


def osc_torques(
    A: np.ndarray, b: np.ndarray, J: np.ndarray, xdd: np.ndarray, Jdotv: np.ndarray
) -> np.ndarray:
    """Γ = Jᵀ(Λ ẍ + μ) = Jᵀ Λ (ẍ − J̇v + J A⁻¹ b), gravity excluded (Khatib 1987).

    One solve with A for [A⁻¹Jᵀ, A⁻¹b] and one Cholesky of J A⁻¹ Jᵀ; the first
    level of :func:`prioritized_torques`, without the hierarchy. Raises
    ``numpy.linalg.LinAlgError`` when J A⁻¹ Jᵀ is not positive definite.
    """
    X = np.linalg.solve(A, np.column_stack((J.T, b)))
    M = J @ X[:, :-1]
    Lam = spd_inverse(0.5 * (M + M.T))
    return J.T @ (Lam @ (xdd - Jdotv + J @ X[:, -1]))


def mass_matrix_inverse(A: np.ndarray) -> np.ndarray:
    """A⁻¹ of a mass matrix by Cholesky (by LU if A is not numerically SPD)."""
    try:
        return spd_inverse(A)
    except np.linalg.LinAlgError:
        return np.linalg.inv(A)
