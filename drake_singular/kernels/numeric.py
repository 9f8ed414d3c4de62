"""The numeric singularity model's closed-form analysis in compiled code (numba ``njit``).

:func:`numeric_analysis` is ``GenericSingularities.analyze`` (closed-form derivatives,
:mod:`drake_singular.singularities.numeric`) on arrays, from the spatial Jacobian J (6×n,
``[ω; v]`` of Ep in W), the point Ep (W, m) and v: ∂J/∂q and d²J/dt² from J's columns
(:mod:`~drake_singular.singularities.chain`), the block SVDs and the outward/cross-product
signs (:mod:`~drake_singular.singularities.blocks`), σ, ∂σ/∂q, ∂u/∂q and vᵀ∇²σ v by
perturbation (:mod:`~drake_singular.singularities.perturbation`), the Type test on the
reduced null space and the lost wrench (coupling, hold_jacobian). Operation for operation
with the numpy code and numpy's LAPACK (:mod:`.svd`, :mod:`.lapack`), so its directions,
signs and Types are numpy's and its numbers equal them to rounding
(tests/test_laws_compiled_numeric.py). The small matrix products are loops summed in
order (:func:`_mm`, :func:`_mv`, :func:`_vm`), not BLAS calls: at a chain's sizes a call
cost more than its product (the analysis of a PUMA tick 44 → 37 µs), and its last bits
differed from numpy's anyway (numpy multiplies strided views with its own BLAS).

Returns 0, or 1 where the closed form does not apply and the caller must run the numpy
model: exactly at a translational singularity (σ(J_v) ≤ 1e-8 σ_max(J_v)) when rotational
directions are reported (the numpy model takes its finite-difference fallback there), or
an SVD that LAPACK does not finish. Models whose chain is not revolute/prismatic joints
from the world to E never reach the kernel (:func:`numeric_constants` returns None).

Layout: sf (k × ``coupled.NUM_SF_COLS``): the columns of :mod:`.layout` then those of
:mod:`.coupled` (the coupling, whether a hold_jacobian is given); ``hold`` (k×3×n) the
hold_jacobian of a Type 2 direction. ``nf`` = [L, ε_t, ε_r, o_ref (3), within], ``ni`` =
[k_t, k_r]; ``within`` > 0: the Type test only for σ < within·ε (the others type 0, as
``GenericSingularities.analyze_for_control``), 0: for every candidate (``analyze``).
"""

import math

import numpy as np
from numba import njit

from drake_singular.kernels.coupled import NUM_SF_COLS, SF_COUP, SF_HASCOUP, SF_HASHOLD
from drake_singular.kernels.lapack import qr_q
from drake_singular.kernels.layout import (
    SF_BIAS,
    SF_DIR,
    SF_EPS,
    SF_HASTURN,
    SF_KIND,
    SF_MEAS,
    SF_REACH,
    SF_TURN,
    SF_TYPE,
)
from drake_singular.kernels.svd import eigvalsh, gram, svd_full, svd_thin, svd_values

__all__ = ["NF_SIZE", "NUM_SF_COLS", "jacobian_derivatives", "numeric_analysis"]

NF_L, NF_EPS_T, NF_EPS_R, NF_O, NF_WITHIN = 0, 1, 2, 3, 6
NF_SIZE = 7

RANK_RTOL = 1e-9
DEGENERATE_RTOL = 1e-8
TYPE_TOL = 1e-6
TURN_AXIS_TOL = 1e-9


# ------------------------------------------------------------------ small helpers
@njit(cache=True, error_model="numpy")
def _cross(a, b):
    return np.array(
        (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
    )


@njit(cache=True, error_model="numpy")
def _norm(x):
    """np.linalg.norm of a vector (sqrt of BLAS ddot, as numpy)."""
    y = np.ascontiguousarray(x)
    return math.sqrt(np.dot(y, y))


@njit(cache=True, error_model="numpy")
def _fro(M):
    """np.linalg.norm of a matrix (Frobenius: ddot over the raveled C array)."""
    y = np.ascontiguousarray(M).ravel()
    return math.sqrt(np.dot(y, y))


@njit(cache=True, error_model="numpy")
def _pairwise(x, lo, n):
    """numpy's pairwise summation of x[lo:lo + n] (add.reduce of a contiguous run) for
    n ≤ 128 (numpy's block; longer runs, which no arm here has, are summed in blocks of
    128 from the left, not split in halves as numpy does: no recursion in cached code)."""
    if n > 128:
        res = 0.0
        for b0 in range(0, n, 128):
            res += _pairwise_block(x, lo + b0, min(128, n - b0))
        return res
    return _pairwise_block(x, lo, n)


@njit(cache=True, error_model="numpy")
def _pairwise_block(x, lo, n):
    """numpy's pairwise_sum for n ≤ 128: 8 partial sums, combined pairwise, then the rest."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += x[lo + i]
        return res
    if n <= 128:
        r = np.empty(8)
        for j in range(8):
            r[j] = x[lo + j]
        i = 8
        while i < n - (n % 8):
            for j in range(8):
                r[j] += x[lo + i + j]
            i += 8
        res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
        while i < n:
            res += x[lo + i]
            i += 1
        return res
    return 0.0


@njit(cache=True, error_model="numpy")
def _row_norms(M):
    """np.linalg.norm(M, axis=1) (sqrt of the pairwise sum of squares per row)."""
    out = np.empty(M.shape[0])
    for i in range(M.shape[0]):
        sq = np.ascontiguousarray(M[i] * M[i])
        out[i] = math.sqrt(_pairwise(sq, 0, sq.shape[0]))
    return out


@njit(cache=True, error_model="numpy")
def _mm(A, B):
    """A @ B (empty dimensions allowed), summed in order over the inner index: the
    analysis's products are at most n×n of a chain's joints, where a BLAS call costs
    more than the product (its sums differ from numpy's in the last bits, as numba's
    BLAS already did: the analysis equals numpy's to rounding, module docstring)."""
    m, p, n = A.shape[0], A.shape[1], B.shape[1]
    out = np.zeros((m, n))
    for i in range(m):
        for k in range(p):
            a = A[i, k]
            for j in range(n):
                out[i, j] += a * B[k, j]
    return out


@njit(cache=True, error_model="numpy")
def _mv(A, x):
    """A @ x (2-D @ 1-D), summed in order (as :func:`_mm`)."""
    m, n = A.shape[0], A.shape[1]
    out = np.zeros(m)
    for i in range(m):
        acc = 0.0
        for j in range(n):
            acc += A[i, j] * x[j]
        out[i] = acc
    return out


@njit(cache=True, error_model="numpy")
def _vm(x, A):
    """x @ A (1-D @ 2-D), summed in order (as :func:`_mm`)."""
    m, n = A.shape[0], A.shape[1]
    out = np.zeros(n)
    for i in range(m):
        a = x[i]
        for j in range(n):
            out[j] += a * A[i, j]
    return out


@njit(cache=True, error_model="numpy")
def _sign(x):
    return 1.0 if x > 0 else (-1.0 if x < 0 else 0.0)


# ------------------------------------------------------------------ chain.py
@njit(cache=True, error_model="numpy")
def jacobian_derivatives(J6, chain):
    """∂J/∂qⱼ (n × 6 × n) of the 6×n spatial Jacobian (chain.jacobian_derivatives)."""
    n, k = J6.shape[1], chain.shape[0]
    out = np.zeros((n, 6, n))
    for a in range(k):
        ja = chain[a]
        for b in range(k):
            jb = chain[b]
            up = 1.0 if a < b else 0.0
            for i in range(3):  # the i-th components of wa × wb, wa × vb and wb × va
                i1, i2 = (i + 1) % 3, (i + 2) % 3
                ww = J6[i1, ja] * J6[i2, jb] - J6[i2, ja] * J6[i1, jb]
                wv = J6[i1, ja] * J6[3 + i2, jb] - J6[i2, ja] * J6[3 + i1, jb]
                wvT = J6[i1, jb] * J6[3 + i2, ja] - J6[i2, jb] * J6[3 + i1, ja]
                out[ja, i, jb] = ww * up
                out[ja, 3 + i, jb] = (wv - wvT) * up + wvT
    return out


@njit(cache=True, error_model="numpy")
def _bracket_cols(a, b):
    """Column-wise Lie bracket of twists (6×k)."""
    out = np.empty(a.shape)
    for c in range(a.shape[1]):
        for i in range(3):  # the i-th components of wa × wb, wa × vb and wb × va
            i1, i2 = (i + 1) % 3, (i + 2) % 3
            out[i, c] = a[i1, c] * b[i2, c] - a[i2, c] * b[i1, c]
            x = a[i1, c] * b[3 + i2, c] - a[i2, c] * b[3 + i1, c]
            y = b[i1, c] * a[3 + i2, c] - b[i2, c] * a[3 + i1, c]
            out[3 + i, c] = x - y
    return out


@njit(cache=True, error_model="numpy")
def _exclusive_cumsum(Xv):
    """np.cumsum(Xv, axis=1) − Xv."""
    out = np.empty(Xv.shape)
    for i in range(Xv.shape[0]):
        acc = 0.0
        for c in range(Xv.shape[1]):
            acc = acc + Xv[i, c] if c > 0 else Xv[i, c]
            out[i, c] = acc - Xv[i, c]
    return out


@njit(cache=True, error_model="numpy")
def jacobian_second_derivative(J6, chain, v):
    """d²/dt² J(q + t v) (6×n) for the serial chain (chain.jacobian_second_derivative)."""
    k = chain.shape[0]
    X = np.empty((6, k))
    vc = np.empty(k)
    for c in range(k):
        X[:, c] = J6[:, chain[c]]
        vc[c] = v[chain[c]]
    Xv = X * vc
    V = _exclusive_cumsum(Xv)
    dX = _bracket_cols(V, X)
    dXv = dX * vc
    ddX = _bracket_cols(_exclusive_cumsum(dXv), X) + _bracket_cols(V, dX)
    pd = _mv(X[3:6], vc)
    # einsum("ika,k,a->i", wx, pd, vc), wx[i, k, a] = Σⱼ εᵢⱼₖ X[j, a]: Σₐ vₐ (ωₐ × ṗ)
    s = np.zeros(3)
    for a in range(k):
        for i in range(3):
            i1, i2 = (i + 1) % 3, (i + 2) % 3
            s[i] += vc[a] * (X[i1, a] * pd[i2] - X[i2, a] * pd[i1])
    pdd = _mv(dX[3:6], vc) + s
    for c in range(k):
        for i in range(3):  # (dω × ṗ) and (ω × p̈), i-th components
            i1, i2 = (i + 1) % 3, (i + 2) % 3
            c1 = dX[i1, c] * pd[i2] - dX[i2, c] * pd[i1]
            c2 = X[i1, c] * pdd[i2] - X[i2, c] * pdd[i1]
            ddX[3 + i, c] += 2 * c1 + c2
    out = np.zeros((6, J6.shape[1]))
    for c in range(k):
        out[:, chain[c]] = ddX[:, c]
    return out


# ------------------------------------------------------------------ perturbation.py
@njit(cache=True, error_model="numpy")
def _along(v, d):
    """Σⱼ vⱼ d[j] (n × a × b → a × b) as (v @ d.reshape(n, -1)).reshape."""
    n = d.shape[0]
    flat = np.ascontiguousarray(d).reshape(n, d.shape[1] * d.shape[2])
    return _vm(v, flat).reshape(d.shape[1], d.shape[2])


@njit(cache=True, error_model="numpy")
def _batch_left(M, d):
    """M @ d[j] for each j (M a×b, d n×b×c → n×a×c)."""
    out = np.empty((d.shape[0], M.shape[0], d.shape[2]))
    for j in range(d.shape[0]):
        out[j] = _mm(M, d[j])
    return out


@njit(cache=True, error_model="numpy")
def _batch_right(d, M):
    """d[j] @ M for each j (d n×a×b, M b×c → n×a×c)."""
    out = np.empty((d.shape[0], d.shape[1], M.shape[1]))
    for j in range(d.shape[0]):
        out[j] = _mm(d[j], M)
    return out


@njit(cache=True, error_model="numpy")
def _rows_of(J, idx):
    out = np.empty((idx.shape[0], J.shape[1]))
    for a in range(idx.shape[0]):
        out[a] = J[idx[a]]
    return out


@njit(cache=True, error_model="numpy")
def _drows_of(dJ, idx):
    out = np.empty((dJ.shape[0], idx.shape[0], dJ.shape[2]))
    for a in range(idx.shape[0]):
        out[:, a, :] = dJ[:, idx[a], :]
    return out


@njit(cache=True, error_model="numpy")
def rotational_derivatives(J, dJ, J2, v, moving, tpos, rpos, Uv, Sv, Vt):
    """(dA, A2) of the rotational block A = J_ω P (perturbation.rotational_block);
    A2 zeros when not ``moving``. (Uv, Sv, Vt): ``np.linalg.svd`` of J_v (the block
    SVD's). Returns (dA, A2, ok)."""
    Jw, dJw = _rows_of(J, rpos), _drows_of(dJ, rpos)
    n, m_r = J.shape[1], rpos.shape[0]
    A2 = np.zeros((m_r, n))
    if tpos.shape[0] == 0:
        if moving:
            A2 = _rows_of(J2, rpos)
        return dJw, A2, True
    dJv = _drows_of(dJ, tpos)
    r = tpos.shape[0]
    Jp = _mm(np.ascontiguousarray(Vt[:r].T) / Sv, np.ascontiguousarray(Uv.T))
    G = _mm(Uv / Sv**2, np.ascontiguousarray(Uv.T))
    P = gram(Vt[r:], True)  # numpy: Vt[r:].T @ Vt[r:], one buffer: syrk
    if n <= 12:
        X = _batch_right(_batch_left(Jp, dJv), P)  # numpy's (Jp ∂J_v) P, n⁴ per tick
    else:  # Jp (∂J_v P): n³ per tick, equal to numpy's up to rounding
        X = _batch_left(Jp, _batch_right(dJv, P))
    dP = np.empty(X.shape)
    for j in range(n):
        dP[j] = -X[j] - X[j].T
    dA = _batch_right(dJw, P) + _batch_left(Jw, dP)
    if not moving:
        return dA, A2, True
    J1, P1, Jw1 = _along(v, dJv), _along(v, dP), _along(v, dJw)
    Jp1 = _mm(_mm(-Jp, J1), Jp) + _mm(_mm(P, np.ascontiguousarray(J1.T)), G)
    J2t = _rows_of(J2, tpos)
    Y = _mm(_mm(-Jp1, J1), P) - _mm(_mm(Jp, J2t), P) - _mm(_mm(Jp, J1), P1)
    P2 = Y + Y.T
    A2 = _mm(_rows_of(J2, rpos), P) + _mm(2 * Jw1, P1) + _mm(Jw, P2)
    return dA, A2, True


@njit(cache=True, error_model="numpy")
def vector_derivatives(U, S, A, dA, A2, u, own_lo, own_hi, degenerate, v, moving, limit):
    """(σ, ∂σ/∂q, ∂u/∂q (m_b×n), σ'') of the left singular vector u of A
    (perturbation.vector_derivatives); ``own`` the U columns own_lo..own_hi−1. Where
    σ ≥ ``limit`` (a direction the controller does not classify) only σ and ∂σ/∂q:
    ∂u/∂q zeros and σ'' 0, as ``blocks.classify``'s unclassified directions."""
    n, mb = A.shape[1], U.shape[0]
    AT = np.ascontiguousarray(A.T)
    g = _mv(AT, u)
    sigma = _norm(g)
    dAtu = np.empty((n, n))
    for j in range(n):
        dAtu[j] = _vm(u, dA[j])
    W = np.zeros((n, 0))
    if degenerate:
        nnz = 0
        for c in range(S.shape[0]):
            if not (own_lo <= c < own_hi) and S[c] > 0:
                nnz += 1
        Unz = np.empty((mb, nnz))
        Snz = np.empty(nnz)
        c2 = 0
        for c in range(S.shape[0]):
            if not (own_lo <= c < own_hi) and S[c] > 0:
                Unz[:, c2] = U[:, c]
                Snz[c2] = S[c]
                c2 += 1
        W = _mm(AT, Unz) / Snz
        grad = _row_norms(dAtu - _mm(_mm(dAtu, W), np.ascontiguousarray(W.T)))
    else:
        grad = _mv(dAtu, g / sigma)
    if not sigma < limit:
        return sigma, grad, np.zeros((mb, n)), 0.0
    Mu = np.empty((n, mb))
    t2 = _mm(dAtu, AT)
    for j in range(n):
        Mu[j] = _mv(dA[j], g) + t2[j]
    nkeep = 0
    for c in range(U.shape[1]):
        if not (own_lo <= c < own_hi):
            nkeep += 1
    keep = np.empty(nkeep, np.int64)
    nk = 0
    for c in range(U.shape[1]):
        if not (own_lo <= c < own_hi):
            keep[nk] = c
            nk += 1
    lam = 0.0 if degenerate else sigma**2
    Uo = np.empty((mb, nkeep))
    den = np.empty(nkeep)
    for a in range(nkeep):
        Uo[:, a] = U[:, keep[a]]
        den[a] = lam - S[keep[a]] ** 2
    inner = _mm(np.ascontiguousarray(Uo.T), np.ascontiguousarray(Mu.T))
    for a in range(nkeep):
        inner[a] = inner[a] / den[a]
    du = _mm(Uo, inner)
    bias = 0.0
    if moving:
        A1 = _along(v, dA)
        u1 = _mv(du, v)
        A1T = np.ascontiguousarray(A1.T)
        g1 = _mv(A1T, u) + _mv(AT, u1)
        h = _mv(np.ascontiguousarray(A2.T), u) + 2 * _mv(A1T, u1)
        if not degenerate:
            w = g / sigma
            s1 = np.dot(w, g1)
            bias = np.dot(w, h) - sigma * np.dot(u1, u1) + (np.dot(g1, g1) - s1**2) / sigma
        else:
            n1 = _norm(g1)
            scale = _norm(_mv(A1T, u)) + _fro(A) * _norm(u1)
            if n1 > 1e-9 * scale and n1 > 0:
                bias = np.dot(g1, h) / n1
            else:
                bias = _norm(h - _mm(_mm(h.reshape(1, n), W), np.ascontiguousarray(W.T))[0])
    return sigma, grad, du, bias


# ------------------------------------------------------------------ blocks.py
@njit(cache=True, error_model="numpy")
def _base_vectors(trans, U, r, deg, k, T, outward, A):
    """blocks.oriented_base_vectors at q: the k smallest left singular vectors (k × m_b),
    signed outward (translational) or along the first strong column-pair cross product."""
    mb = U.shape[0]
    cols = np.empty((k, mb))
    for i in range(k):
        cols[i] = U[:, r - 1 - i]
    has_ref = True
    ref = np.zeros(mb)
    if trans:
        ref = _mv(np.ascontiguousarray(T.T), outward)
        scale = max(_norm(ref), 1e-300)
        if deg > 1:
            C = np.ascontiguousarray(U[:, r - deg : r])
            pr = _mv(C, _mv(np.ascontiguousarray(C.T), ref))
            if _norm(pr) > 1e-9 * scale:
                Mq = np.empty((mb, deg + 1))
                Mq[:, 0] = pr
                Mq[:, 1:] = C
                Qc = np.empty((mb, min(mb, deg + 1)))
                qr_q(Mq, Qc)
                for i in range(min(k, deg)):
                    cols[i] = Qc[:, i]
    else:
        scale = 1.0
        M3 = _mm(T, A)
        n = M3.shape[1]
        npairs = n * (n - 1) // 2
        crosses = np.empty((npairs, 3))
        norms = np.empty(npairs)
        p = 0
        for a in range(n):
            for b in range(a + 1, n):
                c = _cross(M3[:, a], M3[:, b])
                crosses[p] = c
                norms[p] = math.sqrt((c[0] * c[0] + c[1] * c[1]) + c[2] * c[2])
                p += 1
        best = -1.0
        for p in range(npairs):
            best = max(best, norms[p])
        if npairs > 0 and best > 1e-9:
            first = 0
            for p in range(npairs):
                if norms[p] >= 0.5 * best:
                    first = p
                    break
            ref = _mv(np.ascontiguousarray(T.T), crosses[first].copy())
        else:
            has_ref = False
    for i in range(k):
        u = cols[i]
        s = np.dot(u, ref) if has_ref else 0.0
        if abs(s) <= 1e-9 * scale:
            best_i = 0
            for a in range(mb):
                if abs(u[a]) > abs(u[best_i]):
                    best_i = a
            s = u[best_i]
        if s < 0:
            cols[i] = -u
    return cols


@njit(cache=True, error_model="numpy")
def _reduced_null_space(J, dJ, D):
    """blocks.reduced_null_space: (N, (P J)⁺, H, ok) for the task directions D (m×d)."""
    m, n, d = J.shape[0], J.shape[1], D.shape[1]
    if d == 1:
        Qd = D / _fro(D)
    else:
        Qd = np.empty((m, min(m, d)))
        qr_q(D, Qd)
    P = np.eye(m) - (gram(Qd, False) if d > 1 else _mm(Qd, np.ascontiguousarray(Qd.T)))
    PJ = _mm(P, J)
    r = m - d
    Ur = np.empty((m, m))
    Sr = np.empty(min(m, n))
    Vt = np.empty((n, n))
    ok = svd_full(PJ, Ur, Sr, Vt)
    N = np.ascontiguousarray(Vt[r:].T)
    thr = RANK_RTOL * max(Sr[0], 1e-300) if Sr.shape[0] > 0 else 0.0
    inv = np.empty(r)
    for a in range(r):
        inv[a] = 1.0 / max(Sr[a], 1e-300) if Sr[a] > thr else 0.0
    PJ_pinv = _mm(np.ascontiguousarray(Vt[:r].T) * inv, np.ascontiguousarray(Ur[:, :r].T))
    # H[row] = Nᵀ (∂J[row]/∂q) N (numpy: one einsum; products here, n²·nn per row
    # instead of n²·nn²: H only feeds c2 and the reach sign, the Type test's numbers)
    nn = N.shape[1]
    H = np.zeros((m, nn, nn))
    if nn > 0:
        NT = np.ascontiguousarray(N.T)
        for row in range(m):
            H[row] = _mm(_mm(NT, np.ascontiguousarray(dJ[:, row, :])), N)
    return N, PJ_pinv, H, ok


@njit(cache=True, error_model="numpy")
def _type_numbers(J, axis, du, u_t, N, PJ_pinv, H):
    """blocks.type_numbers: (turn, c2, has_axis, turn axis, reach sign)."""
    nn = N.shape[1]
    turn_axis = np.zeros(3)
    if nn == 0:
        return 0.0, 0.0, False, turn_axis, 0.0
    DN = _mm(du, N)
    y0 = np.ones(1)
    if nn == 1:
        turn = _fro(DN)
    else:
        Ud = np.empty((3, 3))
        Sd = np.empty(min(3, nn))
        Ydt = np.empty((nn, nn))
        svd_full(DN, Ud, Sd, Ydt)
        turn = Sd[0]
        y0 = Ydt[0].copy()
    m = u_t.shape[0]
    rho = u_t - _vm(_vm(u_t, J), PJ_pinv)
    Hu = _vm(rho, np.ascontiguousarray(H).reshape(m, nn * nn)).reshape(nn, nn)
    if nn == 1:
        c2 = abs(Hu[0, 0])
        reach = _sign(Hu[0, 0])
    else:
        w = np.empty(nn)
        eigvalsh(0.5 * (Hu + Hu.T), w)
        best = 0
        for a in range(nn):
            if abs(w[a]) > abs(w[best]):
                best = a
        c2 = abs(w[best])
        reach = _sign(w[best])
    has_axis = False
    if turn > TURN_AXIS_TOL:
        a3 = _cross(axis, _mv(DN, y0))
        na = _norm(a3)
        if na > 0:
            turn_axis = a3 / na
            has_axis = True
    return turn, c2, has_axis, turn_axis, reach


@njit(cache=True, error_model="numpy")
def _lost_wrench(J, dJ, u, du_axis, N, Tt, Tr, tpos, rpos, L, eps_t, Uv, Sv, Vvt):
    """blocks.lost_wrench: (coupling (3), share, force_turn, exact)."""
    Jv, Jw = _rows_of(J, tpos), _rows_of(J, rpos)
    n = J.shape[1]
    g = _mv(np.ascontiguousarray(Jw.T), u)
    x = Sv / eps_t
    tg = np.empty(Sv.shape[0])
    for a in range(Sv.shape[0]):
        tg[a] = 1.0 / max(Sv[a], 1e-300) if x[a] >= 1.0 else x[a] * (3.0 - 2.0 * x[a]) / eps_t
    k_taper = _mv(-Uv, tg * _mv(Vvt, g))
    coupling = _mv(Tt, k_taper)
    if Sv[Sv.shape[0] - 1] < eps_t:
        return coupling, 1.0, 0.0, False
    G = _mm(Uv / Sv**2, np.ascontiguousarray(Uv.T))
    k = -_mv(G, _mv(Jv, g))
    nk = _norm(k)
    share = 1.0 / math.sqrt(1.0 + (L * nk) ** 2)
    if nk == 0.0:
        return coupling, share, 0.0, True
    dJv, dJw = _drows_of(dJ, tpos), _drows_of(dJ, rpos)
    du_blk = _mm(np.ascontiguousarray(Tr.T), du_axis)
    m_t, m_r = tpos.shape[0], rpos.shape[0]
    JwTdu = _mm(np.ascontiguousarray(Jw.T), du_blk)  # n × n
    dg = np.zeros((n, n))
    for j in range(n):
        for c in range(n):
            acc = 0.0
            for r in range(m_r):
                acc += dJw[j, r, c] * u[r]
            dg[j, c] = acc + JwTdu[c, j]
    h = -k
    p = _mv(np.ascontiguousarray(Jv.T), h)
    pg = p - g
    A1 = np.zeros((n, m_t))
    B1 = np.zeros((n, n))
    for j in range(n):
        for t in range(m_t):
            acc = 0.0
            for c in range(n):
                acc += dJv[j, t, c] * pg[c]
            A1[j, t] = acc
        for c in range(n):
            acc = 0.0
            for t in range(m_t):
                acc += dJv[j, t, c] * h[t]
            B1[j, c] = acc
    JvT = np.ascontiguousarray(Jv.T)
    Am = A1 + _mm(B1, JvT)
    dK = np.ascontiguousarray(_mm(Am - _mm(dg, JvT), G).T)  # m_t × n
    f = k / nk
    fdK = _vm(f, dK)
    dF = (dK - np.outer(f, fdK)) / nk
    force_turn = 0.0
    if N.shape[1] > 0:
        M = _mm(dF, N)
        s = np.empty(min(M.shape[0], M.shape[1]))
        svd_values(M, s)
        force_turn = s[0]
    return coupling, share, force_turn, True


# ------------------------------------------------------------------ the analysis
@njit(cache=True, error_model="numpy")
def numeric_analysis(J6, p_Ep, v, rows, tpos, rpos, chain, nf, ni, sf, grad, djac, hold):
    """``GenericSingularities.analyze`` (closed form) into sf/grad/djac/hold; returns 0,
    or 1 where the numpy model must run instead (module docstring)."""
    n, m = J6.shape[1], rows.shape[0]
    m_t, m_r = tpos.shape[0], rpos.shape[0]
    k_t, k_r = ni[0], ni[1]
    k = k_t + k_r
    L, eps_t, eps_r, within = nf[NF_L], nf[NF_EPS_T], nf[NF_EPS_R], nf[NF_WITHIN]
    J = _rows_of(J6, rows)
    dJ6 = jacobian_derivatives(J6, chain)
    dJ = np.empty((n, m, n))
    for a in range(m):
        dJ[:, a, :] = dJ6[:, rows[a], :]
    moving = False
    for j in range(n):
        moving = moving or v[j] != 0.0
    J2 = np.zeros((m, n))
    if moving:
        J2 = _rows_of(jacobian_second_derivative(J6, chain, v), rows)
    # ---- block SVDs (blocks.block_svds)
    Z = np.eye(n)
    Ut = np.zeros((max(m_t, 1), max(m_t, 1)))
    St = np.zeros(max(m_t, 1))
    Vtt = np.zeros((n, n))
    deg_t = 0
    Jv = _rows_of(J, tpos)
    if m_t > 0:
        St = np.empty(min(m_t, n))
        Ut = np.empty((m_t, m_t))
        if not svd_full(Jv, Ut, St, Vtt):
            return 1
        Z = np.ascontiguousarray(Vtt[m_t:].T)
        thr = DEGENERATE_RTOL * max(St[0], 1e-300)
        rank = 0
        for a in range(St.shape[0]):
            if St[a] > thr:
                rank += 1
        deg_t = m_t - rank
        if deg_t > 0 and k_r > 0:
            return 1  # the FD fallback's case: the hold space's limit
    Ur = np.zeros((max(m_r, 1), max(m_r, 1)))
    Sr = np.zeros(max(m_r, 1))
    Ar = np.zeros((m_r, n))
    deg_r = 0
    if m_r > 0:
        Jw = _rows_of(J, rpos)
        MZ = _mm(Jw, Z)
        Ur = np.empty((m_r, m_r))
        Sr_all = np.empty(min(m_r, MZ.shape[1]))
        Vr = np.empty((MZ.shape[1], MZ.shape[1]))
        if not svd_full(MZ, Ur, Sr_all, Vr):
            return 1
        Sr = Sr_all[:m_r].copy()
        sq = 0.0
        for a in range(m_r):
            for j in range(n):
                sq += Jw[a, j] ** 2
        scale = max(Sr[0], math.sqrt(sq))
        thr = DEGENERATE_RTOL * max(scale, 1e-300)
        cnt = 0
        for a in range(m_r):
            if Sr[a] > thr:
                cnt += 1
        deg_r = m_r - cnt
        Ar = _mm(MZ, np.ascontiguousarray(Z.T))
    # ---- candidates
    outward = p_Ep - nf[NF_O : NF_O + 3]
    Tt = np.zeros((3, m_t))
    for col in range(m_t):
        Tt[rows[tpos[col]] - 3, col] = 1.0
    Tr = np.zeros((3, m_r))
    for col in range(m_r):
        Tr[rows[rpos[col]], col] = 1.0
    U_t = np.zeros((k, m))  # each candidate's direction in task-row coordinates
    axes = np.zeros((k, 3))
    us = np.zeros((k, 3))
    kinds = np.zeros(k)  # 1 translational
    sig = np.zeros(k)
    for kind in range(2):
        trans = kind == 0
        kb = k_t if trans else k_r
        if kb == 0:
            continue
        # σ ≥ limit: not classified, so no ∂u/∂q or σ'' (vector_derivatives)
        limit = within * (eps_t if trans else eps_r) if within > 0.0 else np.inf
        if trans:
            A, dA, A2 = Jv, _drows_of(dJ, tpos), _rows_of(J2, tpos)
            U, S, T, deg, o = Ut, St, Tt, deg_t, 0
            pos = tpos
        else:
            A, U, S, T, deg, o = Ar, Ur, Sr, Tr, deg_r, k_t
            pos = rpos
        r = S.shape[0]
        base = _base_vectors(trans, U, r, deg, kb, T, outward, A)
        if not trans:
            # the rotational block's second derivative only feeds σ'' of classified ones
            near = False
            AT = np.ascontiguousarray(A.T)
            for i in range(kb):
                near = near or _norm(_mv(AT, base[i].copy())) < limit
            dA, A2, ok = rotational_derivatives(
                J, dJ, J2, v, moving and near, tpos, rpos, Ut, St, Vtt
            )
            if not ok:
                return 1
        for i in range(kb):
            u = base[i].copy()
            degenerate = i < deg
            lo, hi = (r - deg, r) if degenerate else (r - 1 - i, r - i)
            s, gr, du, bias = vector_derivatives(
                U, S, A, dA, A2, u, lo, hi, degenerate, v, moving, limit
            )
            c = o + i
            sig[c] = s
            grad[c] = gr
            djac[c] = _mm(T, du)
            axes[c] = _mv(T, u)
            kinds[c] = 1.0 if trans else 0.0
            us[c, : u.shape[0]] = u
            for a in range(pos.shape[0]):
                U_t[c, pos[a]] = u[a]
            row = sf[c]
            row[:] = 0.0
            row[SF_MEAS] = s
            row[SF_EPS] = eps_t if trans else eps_r
            row[SF_KIND] = kinds[c]
            row[SF_BIAS] = bias
            for a in range(3):
                row[SF_DIR + a + (3 if trans else 0)] = axes[c, a]
    # ---- classify (blocks.classify), reduced null spaces cached by subset
    masks = np.full(k, -1, np.int64)
    Ns = np.zeros((k, n, n))
    nns = np.zeros(k, np.int64)
    pinvs = np.zeros((k, n, m))
    Hs = np.zeros((k, m, n, n))
    nstore = 0
    Uv = np.zeros((m_t, m_t))
    Sv = np.zeros(m_t)
    Vvt = np.zeros((m_t, n))
    have_v = False  # J_v's thin SVD, for the lost wrench, once it is needed
    for c in range(k):
        if within > 0.0 and not sig[c] < within * sf[c, SF_EPS]:
            continue  # not classified: type 0 (its row has no Type, turn, coupling)
        mask = 1 << c
        nd = 1
        for g in range(k):
            if g != c and sig[g] < sf[g, SF_EPS]:
                mask |= 1 << g
                nd += 1
        slot = -1
        for a in range(nstore):
            if masks[a] == mask:
                slot = a
        if slot < 0:
            D = np.empty((m, nd))
            D[:, 0] = U_t[c]
            col = 1
            for g in range(k):
                if g != c and sig[g] < sf[g, SF_EPS]:
                    D[:, col] = U_t[g]
                    col += 1
            N, PJ_pinv, H, ok = _reduced_null_space(J, dJ, D)
            if not ok:
                return 1
            slot = nstore
            masks[slot] = mask
            nn = N.shape[1]
            nns[slot] = nn
            Ns[slot, :, :nn] = N
            pinvs[slot] = PJ_pinv
            Hs[slot, :, :nn, :nn] = H
            nstore += 1
        nn = nns[slot]
        N = np.ascontiguousarray(Ns[slot, :, :nn])
        H = np.ascontiguousarray(Hs[slot, :, :nn, :nn])
        turn_u, c2, has_axis, turn_axis, reach = _type_numbers(
            J, axes[c], djac[c], U_t[c], N, pinvs[slot], H
        )
        turn = turn_u
        row = sf[c]
        if kinds[c] == 1.0:
            c2d = c2 / L
        else:
            c2d = c2
            if m_t > 0:
                if not have_v:
                    svd_thin(Jv, Uv, Sv, Vvt)
                    have_v = True
                u = us[c, :m_r].copy()
                coupling, share, force_turn, exact = _lost_wrench(
                    J, dJ, u, djac[c], N, Tt, Tr, tpos, rpos, L, eps_t, Uv, Sv, Vvt
                )
                row[SF_HASCOUP] = 1.0
                row[SF_COUP : SF_COUP + 3] = coupling
                if exact:
                    c2d = c2 * share
                    w = 1.0 - share**2
                    turn = w * force_turn + (1.0 - w) * turn_u
        typ = 1 if c2d > max(turn, TYPE_TOL) else 2
        row[SF_TYPE] = typ
        if typ == 2:
            if has_axis:
                row[SF_HASTURN] = 1.0
                row[SF_TURN : SF_TURN + 3] = turn_axis
            row[SF_HASHOLD] = 1.0
            hold[c] = _mm(_mm(djac[c], N), np.ascontiguousarray(N.T))
        else:
            row[SF_REACH] = reach
    return 0
