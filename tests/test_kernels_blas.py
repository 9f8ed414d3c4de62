"""The kernels' linear algebra gives numpy's bits (what 1e-9 agreement at exact locks
needs): the LAPACK bound from numpy's own OpenBLAS, and numba's ``@`` on the shapes
the kernels use (numba takes its BLAS from SciPy's build, which may differ), and ``matvec`` for
the one-row product, where numpy calls ``ddot`` and numba ``dgemv``."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from drake_singular.kernels.lapack import cholesky, eigh, qr_q, solve
from drake_singular.kernels.linalg import matvec

RNG = np.random.default_rng(1995)


@njit(cache=True)
def _mm(a, b):
    return a @ b


@njit(cache=True)
def _tmm(a, b):
    return a.T @ b


@njit(cache=True)
def _mmt(a, b):
    return a @ b.T


@pytest.mark.parametrize("m", [3, 4, 5, 6])
def test_qr_is_numpys(m):
    for _ in range(50):
        M = RNG.standard_normal((3, m + 1))
        Q = np.empty((3, 3))
        assert qr_q(M, Q)
        assert np.array_equal(Q, np.linalg.qr(M)[0])


@pytest.mark.parametrize("m", [1, 2, 3, 5, 6])
def test_factorizations_are_numpys(m):
    for _ in range(50):
        B = RNG.standard_normal((m, m))
        S = B @ B.T + 1e-3 * np.eye(m)
        L = np.empty((m, m))
        assert cholesky(S, L) and np.array_equal(L, np.linalg.cholesky(S))
        X = np.empty((m, m))
        assert solve(B, S, X) and np.array_equal(X, np.linalg.solve(B, S))
        w, V = np.empty(m), np.empty((m, m))
        w_np, V_np = np.linalg.eigh(S)
        assert eigh(S, w, V) and np.array_equal(w, w_np) and np.array_equal(V, V_np)


@pytest.mark.parametrize("m", [1, 2, 3, 4, 5, 6, 9])
def test_numba_matmul_is_numpys(m):
    for _ in range(50):
        a, b = RNG.standard_normal((m, 6)), RNG.standard_normal((6, m))
        c, x = RNG.standard_normal((m, 6)), RNG.standard_normal(6)
        assert np.array_equal(_mm(a, b), a @ b)
        assert np.array_equal(matvec(a, x), a @ x)  # m = 1: numpy's ddot, not dgemv
        if m > 1:
            assert np.array_equal(_mm(a, x), a @ x)
        assert np.array_equal(_tmm(a, c), a.T @ c)
        assert np.array_equal(_mmt(a, c), a @ c.T)
        assert np.array_equal(_mm(b.T.copy(), b), b.T @ b)
