"""The block SVD geometry behind the numeric model (:mod:`.numeric`).

Plain functions on stacks of task Jacobians (K configurations × m task rows × n joints,
rows in m/s or rad/s per rad/s): the block SVDs, the hold space at an exact
translational singularity, the continuation of a singular vector over the stack, the
lost wrench of a rotational direction, and the numbers of the Type test. The rules are
stated in ``numeric``'s docstring.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from drake_singular.singularities.base import TRANSLATIONAL, Kind, Singularity

#: Relative tolerance for rank(J) and for J_r's rank (σ > RANK_RTOL · σ_max).
RANK_RTOL = 1e-9
#: A singular value below DEGENERATE_RTOL · σ_max of its block is treated as exactly 0.
DEGENERATE_RTOL = 1e-8
#: A Type 2 direction whose turn (rad/rad of unit null motion) is at most this has no
#: turn axis: there ∂u/∂q N is rounding (e.g. 4e-16 at the iiwa's exact q2 = q4 = 0), and
#: an axis taken from it would steer the turn target by noise (and differ between any two
#: implementations, the compiled one included).
TURN_AXIS_TOL = 1e-9


@dataclass(frozen=True)
class Block:
    """SVD data of one block (translational or rotational) at the K configurations."""

    U: np.ndarray  # K × m_b × m_b left singular vectors (block-row coordinates)
    S: np.ndarray  # K × r singular values, descending (r = structural rank)
    A: np.ndarray  # K × m_b × n: the block on its motions (J_v, or J_ω P_v)
    degenerate: np.ndarray  # K: number of singular values treated as exactly 0
    ambiguous: np.ndarray | None = None  # K: hold-space limit depends on the approach


@dataclass(frozen=True)
class Candidate:
    """One reported singular direction at q, before its Type is decided."""

    kind: Kind
    name: str  # trans0, …, rot0, …
    u: np.ndarray  # unit vector in block coordinates
    axis: np.ndarray  # its 3-D axis in W
    sigma: float  # the measure σ (m, or dimensionless)
    grad: np.ndarray  # ∂σ/∂q (n), σ continued through zero
    du: np.ndarray  # ∂axis/∂q (3 × n)
    bias: float  # vᵀ∇²σ v (m/s² or 1/s²)
    B: np.ndarray  # 6 × m_b: block coordinates → [ω; v]


class TypeNumbers(NamedTuple):
    """The Type test's numbers of one candidate (see ``numeric``)."""

    turn: float  # rad of the direction per rad of unit null motion
    c2: float  # m/rad² (translational) or rad/rad² (rotational)
    turn_axis: np.ndarray | None  # unit axis (W) the null motion turns the direction about
    reach_sign: float  # sign of the second-order displacement along u, 0 if none


class LostWrench(NamedTuple):
    """What a rotational direction u loses, as a wrench (see :func:`lost_wrench`)."""

    coupling: np.ndarray  # k in W (1/m): the lost coordinate is u·ω + k·v
    share: float  # the rotational part's share of the unit lost wrench in [L·ω; v], (0, 1]
    force_turn: float  # rad/rad: how fast the null motion turns the force direction k/|k|
    exact: bool  # False near a translational singularity: share 1, no force turn
    force: np.ndarray | None = None  # k (block coordinates, exact pseudo-inverse)
    force_jacobian: np.ndarray | None = None  # ∂k/∂q (m_t × n)


#: Classified: (singularity, turn, c2, c2 dimensionless, direction's own turn, force share).
Classified = tuple[Singularity, float, float, float, float, float]


def cross_columns(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b along axis 0 (np.cross costs ~10 µs per call in this loop)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def block_svds(
    J: np.ndarray,
    dJ: np.ndarray | None,
    trans: list[int],
    rot: list[int],
    r_t: int,
    r_r: int,
) -> tuple[Block | None, Block | None]:
    """(translational, rotational) block SVDs over the stack J (K × m × n).

    ``trans``/``rot``: positions of the translational/rotational rows in the task
    rows; ``r_t``/``r_r``: the blocks' generic ranks; ``dJ`` (n × m × n): ∂J/∂q_j at
    q, for the hold space at an exact translational singularity.
    """
    K, n = J.shape[0], J.shape[2]
    trans_blk = rot_blk = None
    Z = np.broadcast_to(np.eye(n), (K, n, n))
    if trans:
        Jv = J[:, trans, :]
        U, S, Vt = np.linalg.svd(Jv)
        Z = np.transpose(Vt[:, r_t:, :], (0, 2, 1)).copy()  # hold space, K × n × (n − r_t)
        rank = np.sum(S > DEGENERATE_RTOL * np.maximum(S[:, :1], 1e-300), axis=1)
        deg = r_t - rank
        ambiguous = np.zeros(K, dtype=bool)
        for k in np.flatnonzero(deg):
            if dJ is not None:
                Z[k], ambiguous[k] = hold_space_limit(
                    U[k], Vt[k], int(rank[k]), int(deg[k]), dJ[:, trans, :], r_t
                )
        trans_blk = Block(U=U, S=S, A=Jv, degenerate=deg, ambiguous=ambiguous)
    if rot:
        MZ = J[:, rot, :] @ Z  # K × m_r × (n − r_t)
        U, S, _ = np.linalg.svd(MZ)
        S = S[:, :r_r]
        # relative to the unrestricted J_ω as well: a one-row block (planar arms) would
        # otherwise never count its σ as 0 (σ > 1e-8 σ)
        scale = np.maximum(S[:, 0], np.sqrt(np.sum(J[:, rot, :] ** 2, axis=(1, 2))))
        deg = r_r - np.sum(S > DEGENERATE_RTOL * np.maximum(scale, 1e-300)[:, None], axis=1)
        rot_blk = Block(U=U, S=S, A=MZ @ np.transpose(Z, (0, 2, 1)), degenerate=deg)
    return trans_blk, rot_blk


def hold_space_limit(
    U: np.ndarray, Vt: np.ndarray, rank: int, deg: int, dJv: np.ndarray, r_t: int
) -> tuple[np.ndarray, bool]:
    """Hold space at an exact translational singularity: the enlarged null space of
    J_v minus the ``deg`` directions on which the singular rows start to act at first
    order (∂J_v/∂q_j, j = 1…n, from ``dJv`` (n × m_t × n)). Also returns whether the
    limit depends on the direction of approach."""
    U0 = U[:, rank:r_t]  # m_t × deg
    N = Vt[rank:].T  # n × (n − rank)
    G = np.einsum("ad,jan,nk->jdk", U0, dJv, N).reshape(-1, N.shape[1])
    _, Sg, Yt = np.linalg.svd(G)
    # ambiguous: more than ``deg`` directions of the null space are acted on, so the
    # limit depends on the direction of approach (3R arm fully stretched)
    ambiguous = len(Sg) > deg and Sg[deg] > 1e-6 * max(Sg[0], 1e-300)
    return N @ Yt[deg:].T, bool(ambiguous)


def oriented_base_vectors(
    kind: Kind,
    blk: Block,
    k: int,
    T: np.ndarray,
    outward: np.ndarray,
    pairs: tuple[np.ndarray, np.ndarray],
) -> list[np.ndarray]:
    """The k smallest left singular vectors of a block at q (stack index 0), with the
    sign convention and the outward-first basis inside an exactly degenerate cluster.

    ``T`` (3 × m_b): block coordinates → the 3-D axis; ``outward``: p_Ep − o (m), the
    translational reference; ``pairs``: the column pairs tried for the rotational one.
    """
    U, r, deg = blk.U[0], blk.S.shape[1], int(blk.degenerate[0])
    cols = [U[:, r - 1 - i].copy() for i in range(k)]
    if kind == TRANSLATIONAL:
        ref = T.T @ outward  # outward, in block coordinates
        scale = max(float(np.linalg.norm(ref)), 1e-300)
        if deg > 1:
            C = U[:, r - deg : r]  # the exactly singular cluster
            pr = C @ (C.T @ ref)
            if np.linalg.norm(pr) > 1e-9 * scale:
                Qc, _ = np.linalg.qr(np.column_stack([pr, C]))
                for i in range(min(k, deg)):
                    cols[i] = Qc[:, i]
    else:
        ref, scale = _rotational_reference(blk, T, pairs), 1.0
    out = []
    for u in cols:
        s = float(u @ ref) if ref is not None else 0.0
        if abs(s) <= 1e-9 * scale:
            s = u[np.argmax(np.abs(u))]
        out.append(u if s >= 0 else -u)
    return out


def _rotational_reference(
    blk: Block, T: np.ndarray, pairs: tuple[np.ndarray, np.ndarray]
) -> np.ndarray | None:
    """m_a × m_b (block coordinates) for the first column pair of J_ω P_v whose cross
    product is at least half the largest, or None if every pair is parallel."""
    M3 = T @ blk.A[0]
    a, b = pairs
    crosses = cross_columns(M3[:, a], M3[:, b]).T
    norms = np.linalg.norm(crosses, axis=1) if len(a) else np.zeros(0)
    if len(norms) and norms.max() > 1e-9:
        return T.T @ crosses[int(np.argmax(norms >= 0.5 * norms.max()))]
    return None


def continue_vector(
    blk: Block, u0: np.ndarray, cluster: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Over the stack: the left singular vector continuing ``u0`` (sign-aligned,
    K × m_b), its σ = ‖uᵀA‖ (K) and the right vector Aᵀu/σ (K × n)."""
    r = blk.S.shape[1]
    if cluster > 1:
        C = blk.U[:, :, r - cluster : r]
        u = np.einsum("kmc,kc->km", C, np.einsum("kmc,m->kc", C, u0))
        u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-300)
    else:
        C = blk.U[:, :, :r]
        cos = np.einsum("kmr,m->kr", C, u0)
        idx = np.argmax(np.abs(cos), axis=1)
        ks = np.arange(len(idx))
        u = C[ks, :, idx] * np.where(cos[ks, idx] < 0, -1.0, 1.0)[:, None]
    g = np.einsum("kmn,km->kn", blk.A, u)
    sigma = np.linalg.norm(g, axis=1)
    w = g / np.where(sigma > 0, sigma, 1.0)[:, None]
    return u, sigma, w


def reduced_null_space(
    J: np.ndarray, dJ: np.ndarray, D: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(N, (P J)⁺, H) for the task directions D (m × d, task-row coordinates) deleted.

    J_r's row space = that of P J, P the projector onto the task directions ⟂ the
    deleted ones (block-wise, as the singular frame), so (Eᵀ J)⁺ Eᵀ = (P J)⁺. N: the
    structural null space of J_r; H[m] = Nᵀ (∂J[m]/∂q) N.
    """
    Qd = D / np.linalg.norm(D) if D.shape[1] == 1 else np.linalg.qr(D)[0]
    P = np.eye(J.shape[0]) - Qd @ Qd.T
    PJ = P @ J
    r = J.shape[0] - D.shape[1]
    Ur, Sr, Vt = np.linalg.svd(PJ)
    N = Vt[r:].T  # structural null space of J_r (J_r has full row rank)
    inv = np.where(Sr[:r] > RANK_RTOL * max(Sr[0], 1e-300), 1.0 / np.maximum(Sr[:r], 1e-300), 0.0)
    PJ_pinv = (Vt[:r].T * inv) @ Ur[:, :r].T
    H = np.einsum("ja,jmk,kb->mab", N, dJ, N)
    return N, PJ_pinv, H


def type_numbers(
    J: np.ndarray,
    cand: Candidate,
    u_t: np.ndarray,
    reduced: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> TypeNumbers:
    """turn, c2, the turn axis and the reach sign of ``cand`` (u_t: its direction in
    task-row coordinates; ``reduced``: :func:`reduced_null_space` of it and the other
    active directions)."""
    N, PJ_pinv, H = reduced
    if N.shape[1] == 0:
        return TypeNumbers(0.0, 0.0, None, 0.0)
    DN = cand.du @ N
    if DN.shape[1] == 1:
        turn, Ydt = float(np.linalg.norm(DN)), np.ones((1, 1))
    else:
        _, Sd, Ydt = np.linalg.svd(DN)
        turn = float(Sd[0])
    # second derivative of the u-coordinate along curves q(t) that hold J_r's
    # coordinates: x'' = (I − J J_r⁺ Eᵀ) T(n, n), T(a, b) = Σ_j a_j (∂J/∂q_j) b
    rho = u_t - (u_t @ J) @ PJ_pinv
    Hu = (rho @ H.reshape(len(rho), -1)).reshape(H.shape[1:])
    if Hu.shape == (1, 1):
        c2 = abs(float(Hu[0, 0]))
        reach_sign = float(np.sign(Hu[0, 0]))
    else:
        w = np.linalg.eigvalsh(0.5 * (Hu + Hu.T))
        c2 = float(np.max(np.abs(w)))
        reach_sign = float(np.sign(w[np.argmax(np.abs(w))]))
    axis_turn = None
    if turn > TURN_AXIS_TOL:  # below it the leading direction of DN is rounding noise
        a = cross_columns(cand.axis, DN @ Ydt[0])
        if np.linalg.norm(a) > 0:
            axis_turn = a / np.linalg.norm(a)
    return TypeNumbers(turn, c2, axis_turn, reach_sign)


def _task_vector(c: Candidate, m: int, idx: tuple[list[int], list[int]]) -> np.ndarray:
    """A singular direction in task-row coordinates (idx: the translational and the
    rotational rows' positions in the m task rows)."""
    t = np.zeros(m)
    t[idx[0] if c.kind == TRANSLATIONAL else idx[1]] = c.u
    return t


def tapered_inverse_gains(S: np.ndarray, eps: float) -> np.ndarray:
    """1/σ for σ ≥ eps, C¹ down to 0 at σ = 0 below it (σ/eps²·(3 − 2σ/eps)): the gains of
    a pseudo-inverse whose directions inside the translational neighbourhood carry no
    coupling (they are singular directions of their own)."""
    x = S / eps
    return np.where(x >= 1.0, 1.0 / np.maximum(S, 1e-300), x * (3.0 - 2.0 * x) / eps)


def lost_wrench(
    J: np.ndarray,
    dJ: np.ndarray,
    c: Candidate,
    N: np.ndarray,
    T_t: np.ndarray,
    idx: tuple[list[int], list[int]],
    L: float,
    eps_t: float,
    svd_v: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> LostWrench:
    """The lost wrench of a rotational candidate c (its rotational part u, block
    coordinates) when the task has translational rows.

    The left combination of J with rotational part u that is closest to losing rank is
    y = [u; k], k = −(J_v⁺)ᵀ J_ωᵀ u (yᵀJ = uᵀJ_ω P_v = σ wᵀ): k·v is the part of the
    lost coordinate carried by the point's velocity. With k ≠ 0 the lost wrench is (for
    an offset wrist, exactly) a force along k through a line off the operational point
    at 1/|k| from it, and only its moment u is seen in the rotational block. In the
    scaled metric [L·ω; v] its unit vector has the rotational share
    ``share`` = 1/√(1 + L²|k|²). ``force_turn`` = ‖∂(k/|k|)/∂q · N‖ (N: the null space
    of the reduced Jacobian) is how fast null motion turns the force's direction;
    ∂k/∂q in closed form from dJ and c.du.

    ``coupling`` uses the pseudo-inverse with gains tapered below ε_t
    (:func:`tapered_inverse_gains`), so it is continuous; where a singular value of
    J_v is below ε_t (a translational singularity's neighbourhood) ``exact`` is False,
    ``share`` 1 and ``force_turn`` 0 (the Type test then uses u alone, as without
    translational rows). ``svd_v``: the thin SVD of J_v if the caller has it.
    """
    tr, ro = idx
    Jv, Jw = J[tr], J[ro]
    g = Jw.T @ c.u  # n
    Uv, Sv, Vvt = np.linalg.svd(Jv, full_matrices=False) if svd_v is None else svd_v
    k_taper = -Uv @ (tapered_inverse_gains(Sv, eps_t) * (Vvt @ g))
    coupling = T_t @ k_taper
    if Sv[-1] < eps_t:
        return LostWrench(coupling, 1.0, 0.0, False)
    G = (Uv / Sv**2) @ Uv.T  # (J_v J_vᵀ)⁻¹
    k = -G @ (Jv @ g)
    nk = float(np.linalg.norm(k))
    share = 1.0 / np.sqrt(1.0 + (L * nk) ** 2)
    if nk == 0.0:
        return LostWrench(coupling, share, 0.0, True, k)
    # ∂_j k = G (J_v'ʲ p + J_v J_v'ʲᵀ h − J_v'ʲ g − J_v ∂_j g), h = −k, p = J_vᵀ h,
    # ∂_j g = J_ω'ʲᵀ u + J_ωᵀ ∂_j u
    dJv, dJw = dJ[:, tr, :], dJ[:, ro, :]
    du_blk = _block_du(c)
    dg = np.einsum("jrn,r->jn", dJw, c.u) + (Jw.T @ du_blk).T  # n_j × n
    h = -k
    p = Jv.T @ h
    A = np.einsum("jtn,n->jt", dJv, p - g) + np.einsum("jtn,t->jn", dJv, h) @ Jv.T
    dK = ((A - dg @ Jv.T) @ G).T  # m_t × n_j
    f = k / nk
    dF = (dK - np.outer(f, f @ dK)) / nk
    force_turn = float(np.linalg.svd(dF @ N, compute_uv=False)[0]) if N.shape[1] else 0.0
    return LostWrench(coupling, share, force_turn, True, k, dK)


def _block_du(c: Candidate) -> np.ndarray:
    """∂u/∂q in block coordinates (c.du is the 3-D axis's; the block map has
    orthonormal columns)."""
    T = c.B[:3] if c.kind != TRANSLATIONAL else c.B[3:]
    return T.T @ c.du


def _unclassified(c: Candidate, epsilon: float) -> Singularity:
    """Candidate c as a Singularity of type 0 (no Type test: :func:`classify`'s within):
    its measure, gradient and direction; no direction Jacobian and a zero measure bias,
    which only the strategy within ε reads (the compiled analysis skips them)."""
    return Singularity(
        name=c.name,
        type=0,
        measure=c.sigma,
        gradient=c.grad,
        epsilon=epsilon,
        direction=c.B @ c.u,
        kind=c.kind,
    )


def classify(
    J: np.ndarray,
    dJ: np.ndarray,
    found: list[Candidate],
    epsilons: dict[str, float],
    L: float,
    idx: tuple[list[int], list[int]],
    tol: float,
    *,
    eps_t: float,
    T_t: np.ndarray,
    within: float | None = None,
) -> list[Classified]:
    """The Type test of each candidate against the other active ones (σ < ε).

    The numbers are those of the lost wrench, so that a singularity has one Type
    whatever the operational point: translational candidates (their coordinate u·v is
    lost by itself) compare c̃2 = c2/L with the direction's turn; a rotational one with
    a lost wrench (:func:`lost_wrench`) compares c̃2 = c2·share (the reach along the
    unit lost wrench, L-scaled) with turn = w·force_turn + (1 − w)·turn_u, w = 1 −
    share² the force's share: for a force off the operational point the moment
    direction u turns with the lever, which says nothing about the singularity. Type 1
    if c̃2 > max(turn, tol), else Type 2. Also sets each direction's ``coupling``
    (rotational, translational rows present) and, for Type 2, ``hold_jacobian`` =
    ∂c/∂q N Nᵀ. Returns :data:`Classified` per candidate.

    ``within``: classify only the candidates with σ < within·ε; the others get type 0
    and NaN numbers (``base.CONTROL_RADIUS``: what the controller reads).
    """
    results = []
    cache: dict[tuple[str, ...], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    m = J.shape[0]
    svd_v = None
    for c in found:
        if within is not None and not c.sigma < within * epsilons[c.name]:
            results.append((_unclassified(c, epsilons[c.name]), *(5 * (math.nan,))))
            continue
        others = [g for g in found if g is not c and g.sigma < epsilons[g.name]]
        key = tuple(sorted([c.name] + [g.name for g in others]))
        if key not in cache:
            D = np.column_stack([_task_vector(g, m, idx) for g in [c] + others])
            cache[key] = reduced_null_space(J, dJ, D)
        N = cache[key][0]
        tn = type_numbers(J, c, _task_vector(c, m, idx), cache[key])
        coupling, share, turn = None, 1.0, tn.turn
        if c.kind == TRANSLATIONAL:
            c2d = tn.c2 / L
        else:
            c2d = tn.c2
            if idx[0]:
                if svd_v is None:
                    U_v, S_v, Vt_v = np.linalg.svd(J[idx[0]], full_matrices=False)
                    svd_v = (U_v, S_v, Vt_v)
                lw = lost_wrench(J, dJ, c, N, T_t, idx, L, eps_t, svd_v)
                coupling, share = lw.coupling, lw.share
                if lw.exact:
                    c2d = tn.c2 * share
                    w = 1.0 - share**2
                    turn = w * lw.force_turn + (1.0 - w) * tn.turn
        typ = 1 if c2d > max(turn, tol) else 2
        singularity = Singularity(
            name=c.name,
            type=typ,
            measure=c.sigma,
            gradient=c.grad,
            epsilon=epsilons[c.name],
            direction=c.B @ c.u,
            kind=c.kind,
            direction_jacobian=c.du,
            measure_bias=c.bias,
            turn_axis=tn.turn_axis if typ == 2 else None,
            reach_sign=tn.reach_sign if typ == 1 else 0.0,
            coupling=coupling,
            hold_jacobian=(c.du @ N) @ N.T if typ == 2 else None,
        )
        results.append((singularity, turn, tn.c2, c2d, tn.turn, 1.0 - share**2))
    return results
