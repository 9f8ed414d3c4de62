"""Small dense linear algebra for the compiled tick (numba ``njit``, float64 arrays only).

Each function is the numpy routine of the readable law (:mod:`drake_singular.opspace`)
step for step — same factorizations (numpy's LAPACK, :mod:`.lapack`), same products,
same ``rcond`` rules (eigenvalues kept when ``w > rcond · max(w_max, 1)``) — so it
returns numpy's bits. Failure is a returned flag, never an exception.
"""

import numpy as np
from numba import njit

from drake_singular.kernels.lapack import cholesky, eigh, solve


@njit(cache=True, error_model="numpy")
def matvec(A, x):
    """A x (A m×n, x n) as numpy's ``@`` computes it: for one row numpy calls BLAS's
    ``ddot``, numba's ``@`` ``dgemv``, whose sums differ in the last bits."""
    if A.shape[0] == 1:
        out = np.empty(1)
        out[0] = np.dot(A[0], x)
        return out
    return A @ x


@njit(cache=True, error_model="numpy")
def spd_inverse(M, out):
    """(L Lᵀ)⁻¹ = L⁻ᵀ L⁻¹ of a symmetric positive definite M (m×m) into ``out``, as
    ``opspace.spd_inverse``; False (``out`` untouched) if M is not positive definite.
    Inverse units of M."""
    m = M.shape[0]
    L = np.empty((m, m))
    if not cholesky(M, L):
        return False
    Li = np.empty((m, m))
    if not solve(L, np.eye(m), Li):
        return False
    out[:, :] = Li.T @ Li
    return True


@njit(cache=True, error_model="numpy")
def inverse_or_pinv(M, rcond, out):
    """Inverse of the symmetric positive semi-definite M (m×m) into ``out``; returns
    whether it is the exact (Cholesky) inverse.

    Rule (``opspace._inverse_or_pinv_exact``): M is symmetrized; with ``rcond`` ≤ 0 the
    Cholesky inverse if M is positive definite; otherwise (or if that fails) the
    pseudo-inverse over the eigenvalues w > rcond·max(w_max, 1) (zeros if none); NaN if
    M is not finite (where numpy's eigh raises). Inverse units of M.
    """
    m = M.shape[0]
    S = 0.5 * (M + M.T)
    if rcond <= 0.0:
        if spd_inverse(S, out):
            return True
    if rcond > 0.0 and np.sqrt(np.sum(S * S)) <= rcond:
        # every eigenvalue ≤ ‖S‖_F ≤ rcond·max(w_max, 1): none is kept (as eigh would say)
        out[:, :] = 0.0
        return False
    w = np.empty(m)
    V = np.empty((m, m))
    if not np.all(np.isfinite(S)) or not eigh(S, w, V):
        out[:, :] = np.nan
        return False
    thr = rcond * max(w[m - 1] if m > 0 else 0.0, 1.0)
    r = 0
    for e in range(m):
        if w[e] > thr:
            r += 1
    if r == 0:
        out[:, :] = 0.0
        return False
    Vk = np.empty((m, r))
    Vw = np.empty((m, r))
    c = 0
    for e in range(m):
        if w[e] > thr:
            Vk[:, c] = V[:, e]
            Vw[:, c] = V[:, e] / w[e]
            c += 1
    out[:, :] = Vw @ Vk.T
    return False


@njit(cache=True, error_model="numpy")
def mass_matrix_inverse(A, out):
    """A⁻¹ of a mass matrix (n×n, 1/(kg·m²)) into ``out``: Cholesky, or LU if A is not
    numerically SPD (``opspace.mass_matrix_inverse``); NaN if A is singular. Returns
    False in that last case."""
    if spd_inverse(A, out):
        return True
    n = A.shape[0]
    if not np.all(np.isfinite(A)) or not solve(A, np.eye(n), out):
        out[:, :] = np.nan
        return False
    return True
