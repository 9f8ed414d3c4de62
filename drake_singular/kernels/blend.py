"""The singular-frame reduction and the multilinear blend over subsets (numba ``njit``).

Mirrors ``singularities.singular_frame`` and ``strategy._blended_torques``: for each
subset S of the singularities with wᵢ > 0 (in ``itertools.combinations`` order, so the
sum rounds as numpy's does), J rotated into the singular frame of S with its rows
deleted, then the strategy tasks of S, then joint damping, in strict priority.
"""

import numpy as np
from numba import njit

from drake_singular.kernels.lapack import qr_q
from drake_singular.kernels.layout import DIRECTION_RCOND, SF_DIR, SF_KIND, SF_TYPE
from drake_singular.kernels.opspace import prioritized_torques


@njit(cache=True, error_model="numpy")
def _axis(sf, i):
    """The 3-D part of singularity i's direction."""
    o = SF_DIR if sf[i, SF_KIND] == 0.0 else SF_DIR + 3
    return sf[i, o : o + 3].copy()


@njit(cache=True, error_model="numpy")
def singular_frame(axes, rotational, m, E):
    """Block-wise singular frame (as ``singularities.singular_frame``): the first m rows
    of ``axes`` (m×3, unit) are singular directions, rotational where ``rotational``;
    each block's are orthonormalized by QR of [axes, I₃] and E (6×(6 − m)) gets an
    orthonormal basis of the rest, ω block first. Returns the columns of E used."""
    col = 0
    for blk in range(2):
        want = blk == 0
        ka = 0
        for i in range(m):
            if rotational[i] == want:
                ka += 1
        if ka == 0:
            for j in range(3):
                E[:, col] = 0.0
                E[3 * blk + j, col] = 1.0
                col += 1
            continue
        M = np.zeros((3, ka + 3))
        c = 0
        for i in range(m):
            if rotational[i] == want:
                M[:, c] = axes[i]
                c += 1
        for j in range(3):
            M[j, ka + j] = 1.0
        Q = np.empty((3, 3))
        qr_q(M, Q)
        for j in range(min(ka, 3), 3):
            E[:, col] = 0.0
            E[3 * blk : 3 * blk + 3, col] = Q[:, j]
            col += 1
    return col


@njit(cache=True, error_model="numpy")
def blended_torques(
    Ainv, b, J, Jdotv, Fstar, v, sf, weights, st_J, st_x, st_m, excluded, kd_null, tau
):
    """Σ_S w_S Γ(S) over the subsets S of the singularities with wᵢ > 0 (gravity
    excluded), w_S = Π_{i∈S} wᵢ Π_{j∉S}(1 − wⱼ); subsets with w_S < 1e-12 skipped.
    Γ(S): [Eᵀ J (rows ⟂ S and the excluded rows, rcond 1e-10; J itself if none)] ≻
    [tasks of S, Type 1 before Type 2] ≻ [joint damping −kd_null·v, rcond 1e-9]."""
    k = sf.shape[0]
    cand = np.empty(k, np.int64)
    nc = 0
    for i in range(k):
        if weights[i] > 0.0:
            cand[nc] = i
            nc += 1
    tau[:] = 0.0
    comb = np.empty(nc + 1, np.int64)
    for size in range(nc + 1):
        for a in range(size):
            comb[a] = a
        more = True
        while more:
            mask = 0
            for a in range(size):
                mask |= 1 << comb[a]
            # next combination (itertools.combinations order)
            more = False
            for a in range(size - 1, -1, -1):
                if comb[a] < nc - size + a:
                    comb[a] += 1
                    for c2 in range(a + 1, size):
                        comb[c2] = comb[c2 - 1] + 1
                    more = True
                    break
            _subset_torques(
                Ainv,
                b,
                J,
                Jdotv,
                Fstar,
                v,
                sf,
                weights,
                st_J,
                st_x,
                st_m,
                excluded,
                kd_null,
                cand,
                nc,
                mask,
                tau,
            )


@njit(cache=True, error_model="numpy")
def _subset_torques(
    Ainv,
    b,
    J,
    Jdotv,
    Fstar,
    v,
    sf,
    weights,
    st_J,
    st_x,
    st_m,
    excluded,
    kd_null,
    cand,
    nc,
    mask,
    tau,
):
    """tau += w_S Γ(S) for the subset S (bit a of ``mask``: candidate ``cand[a]``)."""
    n, k = v.shape[0], sf.shape[0]
    ne = excluded.shape[0]
    wS = 1.0
    for a in range(nc):
        wi = weights[cand[a]]
        wS *= wi if (mask >> a) & 1 else (1.0 - wi)
    if wS < 1e-12:
        return
    R = 6 + 3 * k + n
    Jt = np.zeros((R, n))
    xt = np.zeros(R)
    jt = np.zeros(R)
    starts = np.zeros(k + 3, np.int64)
    rconds = np.zeros(k + 2)
    axes = np.zeros((ne + k, 3))
    rotational = np.zeros(ne + k, np.bool_)
    E = np.zeros((6, 6))
    part = np.empty(n)
    order = np.empty(nc, np.int64)
    no = 0
    for typ in (1.0, 2.0):
        for a in range(nc):
            if (mask >> a) & 1 and sf[cand[a], SF_TYPE] == typ:
                order[no] = cand[a]
                no += 1
    row = 0
    if no == 0 and ne == 0:
        Jt[0:6] = J
        xt[0:6] = Fstar
        jt[0:6] = Jdotv
        row = 6
        rconds[0] = 0.0
    else:
        for a in range(ne):
            r = excluded[a]
            axes[a] = 0.0
            axes[a, r % 3] = 1.0
            rotational[a] = r < 3
        for a in range(no):
            axes[ne + a] = _axis(sf, order[a])
            rotational[ne + a] = sf[order[a], SF_KIND] == 0.0
        ncol = singular_frame(axes, rotational, ne + no, E)
        Et = E[:, :ncol].T.copy()
        Jt[0:ncol] = Et @ J
        xt[0:ncol] = Et @ Fstar
        jt[0:ncol] = Et @ Jdotv
        row = ncol
        rconds[0] = 1e-10
    starts[0], starts[1] = 0, row
    for a in range(no):
        i = order[a]
        m = st_m[i]
        Jt[row : row + m] = st_J[i, :m]
        if m == 1:
            xt[row] = st_x[i, 0]
            jt[row] = st_x[i, 1]
            rconds[1 + a] = 0.0
        else:
            xt[row : row + m] = st_x[i, :m]
            jt[row : row + m] = 0.0
            rconds[1 + a] = DIRECTION_RCOND
        row += m
        starts[2 + a] = row
    Jt[row : row + n] = np.eye(n)
    xt[row : row + n] = -kd_null * v
    jt[row : row + n] = 0.0
    rconds[1 + no] = 1e-9
    row += n
    starts[2 + no] = row
    prioritized_torques(Ainv, b, Jt[:row], xt[:row], jt[:row], starts, rconds, no + 2, part)
    tau += wS * part
