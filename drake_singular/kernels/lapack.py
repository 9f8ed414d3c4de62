"""numpy's own LAPACK (its bundled OpenBLAS), callable from numba-compiled code.

The compiled tick is tested against the readable numpy law to 1e-9 relative, and
near an exact singularity that law amplifies rounding by up to ~1e8 (Λ of a task
direction that has almost left the null space). So the kernels factorize exactly as
numpy does: Cholesky by the same ``dpotrf``, LU solves by the same ``dgesv``, the
symmetric eigen solve by the same ``dsyevd`` and QR by the same ``dgeqrf``/``dorgqr``
of the same library, found next to numpy and bound by symbol name (which keeps
``cache=True`` working). numba's own ``np.linalg`` calls SciPy's OpenBLAS instead,
which is another build: with numpy 2.5 / SciPy 1.18 (Python 3.12 here) its QR differs
from numpy's in the last bits (measured: 300 of 300 random 3×6 matrices), enough to
move τ by 2e-3 relative at an exact elbow+overhead lock. numba's ``@`` (dgemm/dgemv
from SciPy's build) gave numpy's bits for every shape the kernels use on both
interpreters (tests/test_kernels_blas.py keeps checking it).
"""

import glob
import os

import llvmlite.binding as llvm
import numpy as np
from numba import njit, types


def _numpy_openblas() -> str:
    here = os.path.dirname(np.__file__)
    for pattern in ("numpy.libs/libscipy_openblas64_*.so", ".dylibs/libscipy_openblas64_*"):
        found = glob.glob(os.path.join(here, os.pardir, pattern))
        if found:
            return found[0]
    raise ImportError(
        "drake_singular.kernels needs numpy's bundled OpenBLAS (libscipy_openblas64_, the "
        f"numpy wheels' LAPACK); not found next to {here}"
    )


llvm.load_library_permanently(_numpy_openblas())
_c = types.CPointer(types.int8)
_i = types.CPointer(types.int64)
_f = types.CPointer(types.float64)
_dpotrf = types.ExternalFunction("scipy_dpotrf_64_", types.void(_c, _i, _f, _i, _i, types.intp))
_dgesv = types.ExternalFunction("scipy_dgesv_64_", types.void(_i, _i, _f, _i, _i, _f, _i, _i))


@njit(cache=True, error_model="numpy")
def cholesky(M, L):
    """Lower Cholesky factor of the symmetric M (m×m) into L (upper part zero), as
    ``np.linalg.cholesky``; False if M is not positive definite (potrf's info > 0)."""
    m = M.shape[0]
    a = M.T.copy()  # column-major M
    uplo = np.array([76], np.int8)  # 'L'
    nn = np.array([m], np.int64)
    info = np.zeros(1, np.int64)
    _dpotrf(uplo.ctypes, nn.ctypes, a.ctypes, nn.ctypes, info.ctypes, 1)
    if info[0] != 0:
        return False
    for i in range(m):
        for j in range(m):
            L[i, j] = a[j, i] if j <= i else 0.0
    return True


@njit(cache=True, error_model="numpy")
def solve(A, B, X):
    """X = A⁻¹ B (A m×m, B m×r) by LU with partial pivoting, as ``np.linalg.solve``;
    False if A is exactly singular (gesv's info > 0)."""
    m, r = A.shape[0], B.shape[1]
    a = A.T.copy()
    b = B.T.copy()
    nn = np.array([m], np.int64)
    rr = np.array([r], np.int64)
    ipiv = np.zeros(m, np.int64)
    info = np.zeros(1, np.int64)
    _dgesv(nn.ctypes, rr.ctypes, a.ctypes, nn.ctypes, ipiv.ctypes, b.ctypes, nn.ctypes,
           info.ctypes)  # fmt: skip
    if info[0] != 0:
        return False
    X[:, :] = b.T
    return True


_dsyevd = types.ExternalFunction(
    "scipy_dsyevd_64_",
    types.void(_c, _c, _i, _f, _i, _f, _f, _i, _i, _i, _i, types.intp, types.intp),
)


@njit(cache=True, error_model="numpy")
def eigh(S, w, V):
    """Eigenvalues (ascending, into w) and eigenvectors (columns of V) of the symmetric
    S (m×m), as ``np.linalg.eigh`` (dsyevd, lower triangle, workspace as numpy queries
    it) without numba's copies and checks; False if dsyevd fails."""
    m = S.shape[0]
    a = S.T.copy()
    jobz = np.array([86], np.int8)  # 'V'
    uplo = np.array([76], np.int8)  # 'L'
    nn = np.array([m], np.int64)
    info = np.zeros(1, np.int64)
    qw = np.zeros(1)
    qi = np.zeros(1, np.int64)
    lw = np.array([-1], np.int64)
    li = np.array([-1], np.int64)
    _dsyevd(jobz.ctypes, uplo.ctypes, nn.ctypes, a.ctypes, nn.ctypes, w.ctypes, qw.ctypes,
            lw.ctypes, qi.ctypes, li.ctypes, info.ctypes, 1, 1)  # fmt: skip
    lw[0] = np.int64(qw[0])
    li[0] = qi[0]
    work = np.empty(lw[0])
    iwork = np.empty(li[0], np.int64)
    _dsyevd(jobz.ctypes, uplo.ctypes, nn.ctypes, a.ctypes, nn.ctypes, w.ctypes, work.ctypes,
            lw.ctypes, iwork.ctypes, li.ctypes, info.ctypes, 1, 1)  # fmt: skip
    if info[0] != 0:
        return False
    V[:, :] = a.T
    return True


_dgeqrf = types.ExternalFunction("scipy_dgeqrf_64_", types.void(_i, _i, _f, _i, _f, _f, _i, _i))
_dorgqr = types.ExternalFunction("scipy_dorgqr_64_", types.void(_i, _i, _i, _f, _i, _f, _f, _i, _i))


@njit(cache=True, error_model="numpy")
def qr_q(M, Q):
    """The reduced Q (m×min(m, n), into ``Q``) of the QR factorization of M (m×n), as
    ``np.linalg.qr(M)[0]``: dgeqrf then dorgqr, workspaces queried as numpy does.
    False if LAPACK reports an error."""
    m, n = M.shape[0], M.shape[1]
    k = min(m, n)
    a = M.T.copy()  # column-major M, lda = m
    mm = np.array([m], np.int64)
    nn = np.array([n], np.int64)
    kk = np.array([k], np.int64)
    tau = np.zeros(max(k, 1))
    info = np.zeros(1, np.int64)
    q = np.zeros(1)
    lw = np.array([-1], np.int64)
    _dgeqrf(mm.ctypes, nn.ctypes, a.ctypes, mm.ctypes, tau.ctypes, q.ctypes, lw.ctypes,
            info.ctypes)  # fmt: skip
    lw[0] = max(1, n, np.int64(q[0]))
    work = np.empty(lw[0])
    _dgeqrf(mm.ctypes, nn.ctypes, a.ctypes, mm.ctypes, tau.ctypes, work.ctypes, lw.ctypes,
            info.ctypes)  # fmt: skip
    if info[0] != 0:
        return False
    b = a[:k].copy()  # the first k columns (column-major)
    lw[0] = -1
    _dorgqr(mm.ctypes, kk.ctypes, kk.ctypes, b.ctypes, mm.ctypes, tau.ctypes, q.ctypes,
            lw.ctypes, info.ctypes)  # fmt: skip
    lw[0] = max(1, k, np.int64(q[0]))
    work = np.empty(lw[0])
    _dorgqr(mm.ctypes, kk.ctypes, kk.ctypes, b.ctypes, mm.ctypes, tau.ctypes, work.ctypes,
            lw.ctypes, info.ctypes)  # fmt: skip
    if info[0] != 0:
        return False
    Q[:, :] = b.T
    return True
