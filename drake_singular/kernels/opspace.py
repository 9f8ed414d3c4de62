"""Operational-space dynamics for the compiled tick (numba ``njit``, float64 arrays only).

Mirrors :func:`drake_singular.opspace.prioritized_torques` and
:func:`drake_singular.opspace.osc_torques` operation for operation. A hierarchy is a
stack of rows: ``Jt`` (R×n), ``xt`` (R, desired task accelerations), ``jt`` (R, task
bias J̇v), level ℓ in rows ``starts[ℓ]:starts[ℓ + 1]`` with pseudo-inverse threshold
``rconds[ℓ]`` (0: exactly invertible, Cholesky). Torques exclude gravity (the caller
adds g), N·m for revolute and N for prismatic joints.
"""

import numpy as np
from numba import njit

from drake_singular.kernels.lapack import solve
from drake_singular.kernels.linalg import inverse_or_pinv, matvec, spd_inverse


@njit(cache=True, error_model="numpy")
def prioritized_torques(Ainv, b, Jt, xt, jt, starts, rconds, nlev, tau):
    """Strict-priority torques Σₖ Nₚᵀ Jₖᵀ Λₖ (ẍₖ − J̇ₖv − Jₖ v̇_<ₖ) into ``tau`` (n).

    Rule (paper eq. 3 applied recursively): level k acts through the dynamically
    consistent null space Nₚᵀ of the levels above, Λₖ = (Jₖ A⁻¹ Nₚᵀ Jₖᵀ)⁻¹ by
    :func:`inverse_or_pinv` with ``rconds[k]``; v̇_<ₖ is the acceleration under the
    torques so far, from −A⁻¹b. A square level inverted exactly leaves no null space and
    ends the hierarchy; empty levels are skipped.
    """
    n = Ainv.shape[0]
    NT = np.eye(n)
    top = True  # Nₚᵀ = I: use Jₖᵀ itself, as the numpy law does
    vdot = -(Ainv @ b)
    tau[:] = 0.0
    for lev in range(nlev):
        r0, r1 = starts[lev], starts[lev + 1]
        m = r1 - r0
        if m == 0:
            continue
        Jk = Jt[r0:r1].copy()
        JNt = Jk.T.copy() if top else NT @ Jk.T
        AJ = Ainv @ JNt
        M = Jk @ AJ
        Lam = np.empty((m, m))
        exact = inverse_or_pinv(M, rconds[lev], Lam)
        f = Lam @ (xt[r0:r1] - jt[r0:r1] - matvec(Jk, vdot))
        tau += JNt @ f
        if lev == nlev - 1 or (exact and m == n):
            break
        vdot += AJ @ f
        P = JNt @ (Lam @ AJ.T)
        NT = (np.eye(n) - P) if top else (NT - P)
        top = False
    return tau


@njit(cache=True, error_model="numpy")
def osc_torques(A, b, J, xdd, Jdotv, tau):
    """Γ = Jᵀ Λ (ẍ − J̇v + J A⁻¹ b) into ``tau`` (Khatib 1987, gravity excluded), as
    ``opspace.osc_torques``: one solve with A for [A⁻¹Jᵀ, A⁻¹b], Cholesky of J A⁻¹ Jᵀ.
    Returns False (``tau`` untouched) where numpy raises LinAlgError."""
    n, m = J.shape[1], J.shape[0]
    B = np.empty((n, m + 1))
    B[:, :m] = J.T
    B[:, m] = b
    X = np.empty((n, m + 1))
    if not solve(A, B, X):
        return False
    M = J @ X[:, :m]
    Lam = np.empty((m, m))
    if not spd_inverse(0.5 * (M + M.T), Lam):
        return False
    tau[:] = J.T @ (Lam @ (xdd - Jdotv + J @ X[:, m]))
    return True
