"""numpy's SVD and symmetric eigenvalues, callable from numba-compiled code.

The numeric singularity model (:mod:`drake_singular.singularities.numeric`) is a chain of
SVDs whose signs, orderings and last bits decide what the law does next to a lock, so the
compiled analysis (:mod:`.numeric`) factorizes as numpy does: ``np.linalg.svd`` is LAPACK's
``dgesdd`` (``jobz`` 'A' for ``full_matrices=True``, 'S' for ``False``, 'N' for
``compute_uv=False``) and ``np.linalg.eigvalsh`` is ``dsyevd`` with ``jobz`` 'N' and the
lower triangle, each with the workspace numpy queries, from numpy's own bundled OpenBLAS
(:mod:`.lapack` loads it; see there why not numba's ``np.linalg``).
"""

import numpy as np
from numba import njit, types

from drake_singular.kernels import lapack as _lapack  # noqa: F401  (loads numpy's OpenBLAS)

_c = types.CPointer(types.int8)
_i = types.CPointer(types.int64)
_f = types.CPointer(types.float64)
_dgesdd = types.ExternalFunction(
    "scipy_dgesdd_64_",
    types.void(_c, _i, _i, _f, _i, _f, _f, _i, _f, _i, _f, _i, _i, _i, types.intp),
)
_dsyevd = types.ExternalFunction(
    "scipy_dsyevd_64_",
    types.void(_c, _c, _i, _f, _i, _f, _f, _i, _i, _i, _i, types.intp, types.intp),
)


@njit(cache=True, error_model="numpy")
def _gesdd(M, job, U, S, Vt):
    """dgesdd of M (m×n) with jobz ``job`` (65 'A', 83 'S', 78 'N') into U, S, Vt
    (row-major results, shapes as numpy returns them); False if LAPACK fails."""
    m, n = M.shape[0], M.shape[1]
    k = min(m, n)
    a = M.T.copy()  # column-major M, lda = m
    jobz = np.array([job], np.int8)
    mm = np.array([m], np.int64)
    nn = np.array([n], np.int64)
    ucols = m if job == 65 else k
    vrows = n if job == 65 else k
    u = np.zeros(max(m * ucols, 1))
    vt = np.zeros(max(vrows * n, 1))
    ldu = np.array([max(m, 1)], np.int64)
    ldvt = np.array([max(vrows, 1)], np.int64)
    s = np.zeros(max(k, 1))
    iwork = np.zeros(max(8 * k, 1), np.int64)
    info = np.zeros(1, np.int64)
    q = np.zeros(1)
    lw = np.array([-1], np.int64)
    _dgesdd(jobz.ctypes, mm.ctypes, nn.ctypes, a.ctypes, mm.ctypes, s.ctypes, u.ctypes,
            ldu.ctypes, vt.ctypes, ldvt.ctypes, q.ctypes, lw.ctypes, iwork.ctypes,
            info.ctypes, 1)  # fmt: skip
    lw[0] = max(np.int64(q[0]), 1)
    work = np.empty(lw[0])
    _dgesdd(jobz.ctypes, mm.ctypes, nn.ctypes, a.ctypes, mm.ctypes, s.ctypes, u.ctypes,
            ldu.ctypes, vt.ctypes, ldvt.ctypes, work.ctypes, lw.ctypes, iwork.ctypes,
            info.ctypes, 1)  # fmt: skip
    if info[0] != 0:
        return False
    S[:] = s[:k]
    if job != 78:
        # column-major u (ldu = m) and vt (ldvt = vrows) to row-major
        for j in range(ucols):
            for i in range(m):
                U[i, j] = u[j * m + i]
        for j in range(n):
            for i in range(vrows):
                Vt[i, j] = vt[j * vrows + i]
    return True


@njit(cache=True, error_model="numpy")
def svd_full(M, U, S, Vt):
    """``U, S, Vt = np.linalg.svd(M)`` (U m×m, S min(m, n), Vt n×n); False on failure."""
    return _gesdd(M, 65, U, S, Vt)


@njit(cache=True, error_model="numpy")
def svd_thin(M, U, S, Vt):
    """``np.linalg.svd(M, full_matrices=False)`` (U m×k, S k, Vt k×n, k = min(m, n))."""
    return _gesdd(M, 83, U, S, Vt)


@njit(cache=True, error_model="numpy")
def svd_values(M, S):
    """``np.linalg.svd(M, compute_uv=False)`` into S (min(m, n), descending)."""
    return _gesdd(M, 78, np.zeros((1, 1)), S, np.zeros((1, 1)))


@njit(cache=True, error_model="numpy")
def eigvalsh(Sym, w):
    """``np.linalg.eigvalsh(Sym)`` (ascending, lower triangle, dsyevd 'N') into w."""
    m = Sym.shape[0]
    a = Sym.T.copy()
    jobz = np.array([78], np.int8)  # 'N'
    uplo = np.array([76], np.int8)  # 'L'
    nn = np.array([m], np.int64)
    info = np.zeros(1, np.int64)
    qw = np.zeros(1)
    qi = np.zeros(1, np.int64)
    lw = np.array([-1], np.int64)
    li = np.array([-1], np.int64)
    _dsyevd(jobz.ctypes, uplo.ctypes, nn.ctypes, a.ctypes, nn.ctypes, w.ctypes, qw.ctypes,
            lw.ctypes, qi.ctypes, li.ctypes, info.ctypes, 1, 1)  # fmt: skip
    lw[0] = max(np.int64(qw[0]), 1)
    li[0] = max(qi[0], 1)
    work = np.empty(lw[0])
    iwork = np.empty(li[0], np.int64)
    _dsyevd(jobz.ctypes, uplo.ctypes, nn.ctypes, a.ctypes, nn.ctypes, w.ctypes, work.ctypes,
            lw.ctypes, iwork.ctypes, li.ctypes, info.ctypes, 1, 1)  # fmt: skip
    return info[0] == 0


_dsyrk = types.ExternalFunction(
    "scipy_cblas_dsyrk64_",
    types.void(
        types.intc, types.intc, types.intc, types.int64, types.int64, types.float64, _f,
        types.int64, types.float64, _f, types.int64,
    ),
)  # fmt: skip


@njit(cache=True, error_model="numpy")
def gram(X, transposed):
    """numpy's ``X @ X.T`` (``transposed`` False; X p×k) or ``X.T @ X`` (True; X k×p) of
    one buffer and its transposed view: numpy's matmul calls BLAS ``syrk`` there (upper
    triangle, mirrored), whose sums differ from ``gemm``'s in the last bits."""
    Xc = np.ascontiguousarray(X)
    if transposed:
        k, p = Xc.shape[0], Xc.shape[1]
    else:
        p, k = Xc.shape[0], Xc.shape[1]
    C = np.zeros((p, p))
    if p == 0 or k == 0:
        return C
    lda = p if transposed else k
    _dsyrk(101, 121, 112 if transposed else 111, p, k, 1.0, Xc.ctypes, lda, 0.0, C.ctypes, p)
    for i in range(p):
        for j in range(i + 1, p):
            C[j, i] = C[i, j]
    return C
