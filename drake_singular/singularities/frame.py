"""The singular frame and the reduced Jacobian (Chang & Khatib 1995, section 4).

The singular frame is built block-wise: translational directions rotate the
translational block of ``[ω; v]``, rotational ones the rotational block, so rows of
``Eᵀ J`` never mix angular (rad/s) and linear (m/s) rows.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any, NamedTuple

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable

from drake_singular.opspace import dynamically_consistent_inverse, lambda_, null_space_projector
from drake_singular.singularities.base import ROTATIONAL, TRANSLATIONAL, Kind, Singularity

_EYE3 = np.eye(3)
_EYE3.setflags(write=False)


def sphere_projection(
    p: np.ndarray, center: np.ndarray, radius: float
) -> tuple[np.ndarray, np.ndarray, float] | None:
    """(p*, n, r/D): the point p* = c + r n of the sphere of centre ``center`` and radius
    ``radius`` r nearest a point p outside it, n = (p − c)/D the unit direction from the
    centre, D = |p − c|, and r/D, the factor by which p*'s tangential velocity is p's
    (ṗ* = (r/D)(I − n nᵀ) ṗ). None for p on or inside the sphere (D ≤ r)."""
    rel = np.asarray(p, dtype=float) - center
    D = math.sqrt(float(rel @ rel))
    if not D > radius:
        return None
    n = rel / D
    return center + radius * n, n, radius / D


def unit(x: np.ndarray) -> tuple[np.ndarray, float]:
    """(x/|x|, |x|); x itself if |x| = 0."""
    n = math.sqrt(float(x @ x))  # = np.linalg.norm(x), without its overhead
    return (x / n if n > 0 else x), n


def unit_jacobian(x: np.ndarray, dx: np.ndarray) -> np.ndarray:
    """∂(x/|x|)/∂q given ∂x/∂q (3×n); zeros where x = 0."""
    u, n = unit(x)
    if n == 0:
        return np.zeros_like(dx)
    return (_EYE3 - np.outer(u, u)) @ dx / n


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b of 3-vectors (np.cross costs ~15 µs a call on small arrays)."""
    return np.array(
        (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
    )


def skew(a: np.ndarray) -> np.ndarray:
    """The 3×3 matrix [a]× with [a]× b = a × b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def singular_frame(
    directions: Sequence[np.ndarray], kinds: Sequence[Kind | str]
) -> tuple[np.ndarray, np.ndarray]:
    """Block-wise singular frame: (U, E) with U (6×k) the orthonormalized singular
    directions and E (6×(6−k)) an orthonormal basis of the rest.

    Translational directions are orthonormalized within the v block and rotational
    ones within the ω block, so rows of Eᵀ J never mix angular and linear rows.
    """
    blocks = {ROTATIONAL: slice(0, 3), TRANSLATIONAL: slice(3, 6)}
    U_cols: list[np.ndarray] = []
    E_cols: list[np.ndarray] = []
    for kind, sl in blocks.items():
        axes = [d[sl] for d, k in zip(directions, kinds, strict=True) if k == kind]
        basis = np.eye(3)
        if axes:
            M = np.array(axes).T  # 3×k
            Q, _ = np.linalg.qr(np.hstack([M, basis]))
            U3, E3 = Q[:, : len(axes)], Q[:, len(axes) : 3]
        else:
            U3, E3 = np.zeros((3, 0)), basis
        for cols, B in ((U_cols, U3), (E_cols, E3)):
            for j in range(B.shape[1]):
                c = np.zeros(6)
                c[sl] = B[:, j]
                cols.append(c)
    U = np.array(U_cols).T if U_cols else np.zeros((6, 0))
    E = np.array(E_cols).T if E_cols else np.zeros((6, 0))
    return U, E


def reduced_jacobian(
    J: np.ndarray, directions: Iterable[np.ndarray], kinds: Iterable[Kind | str]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """J_r = Eᵀ J: J rotated into the singular frame with the singular rows deleted.

    Returns (J_r, E, U).
    """
    U, E = singular_frame(list(directions), list(kinds))
    return E.T @ J, E, U


class ReducedOpspace(NamedTuple):
    """The operational-space quantities of the reduced Jacobian (units of J's rows)."""

    J_r: np.ndarray  # Eᵀ J, (6−k)×n
    E: np.ndarray  # 6×(6−k), the kept directions of the singular frame
    U: np.ndarray  # 6×k, the singular directions
    Lambda_r: np.ndarray  # (J_r A⁻¹ J_rᵀ)⁻¹
    Jbar_r: np.ndarray  # A⁻¹ J_rᵀ Λ_r
    N_rT: np.ndarray  # I − J_rᵀ J̄_rᵀ


def reduced_opspace(
    J: np.ndarray, A: np.ndarray, singularities: list[Singularity]
) -> ReducedOpspace:
    """Λ_r, J̄_r and N_rᵀ of the reduced Jacobian for the *active* singularities
    (``A`` the joint-space mass matrix)."""
    act = [s for s in singularities if s.active]
    J_r, E, U = reduced_jacobian(J, [s.direction for s in act], [s.kind for s in act])
    Lambda_r = lambda_(J_r, A)
    Jbar_r = dynamically_consistent_inverse(J_r, A, Lambda=Lambda_r)
    N_rT = null_space_projector(J_r, A, Jbar=Jbar_r)
    return ReducedOpspace(J_r, E, U, Lambda_r, Jbar_r, N_rT)


def wrist_centre_jacobian(
    plant: MultibodyPlant, context: Any, frame_E: Frame, p_EoEp_E: Sequence[float] = (0, 0, 0)
) -> np.ndarray:
    """Spatial Jacobian (rows [ω; v], in W) of point Ep of frame E (Ep in m, in E)."""
    W = plant.world_frame()
    return plant.CalcJacobianSpatialVelocity(
        context, JacobianWrtVariable.kV, frame_E, np.asarray(p_EoEp_E, float), W, W
    )
