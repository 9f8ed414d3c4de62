"""Closed-form derivatives of the numeric model's block singular values and vectors.

Given a block A (m_b × n: J_v, or J_ω P_v) at q, its derivatives A'ⱼ = ∂A/∂qⱼ and,
along a joint velocity v, A'' = d²/dt² A(q + t v), the first- and second-order
perturbation of one left singular vector u (σ = ‖Aᵀu‖, right vector w = Aᵀu/σ):

- regular σ > 0 (λₖ = σₖ², the block's other left vectors uₖ):
  ∂σ/∂qⱼ = wᵀA'ⱼᵀu;  ∂u/∂qⱼ = Σₖ uₖ uₖᵀ(A'ⱼAᵀ + AA'ⱼᵀ)u / (σ² − λₖ);
  σ'' = wᵀg'' + (‖g'‖² − (wᵀg')²)/σ with g = Aᵀu, g' = A'ᵀu + Aᵀu',
  wᵀg'' = wᵀ(A''ᵀu + 2A'ᵀu') − σ‖u'‖² (u unit);
- σ exactly 0 (u in the left null space, the branch continued through zero as the
  finite differences did: signed by the right vector, + side of each step): the sum
  for ∂u skips the zero cluster; ∂σ/∂qⱼ = ‖P_N A'ⱼᵀu‖ (P_N: onto null(A)), and along
  v, σ(t) = t‖g'‖ + t²/2 ĝ'ᵀ(A''ᵀu + 2A'ᵀu') + …, so σ'' = ĝ'ᵀ(A''ᵀu + 2A'ᵀu')
  (‖P_N(A''ᵀu + 2A'ᵀu')‖ where g' = 0: v moves along the singular set).

The rotational block A = J_ω P, P = I − J_v⁺J_v (J_v of full row rank, G = (J_vJ_vᵀ)⁻¹):
P' = −X − Xᵀ with X = J_v⁺J_v'P; (J_v⁺)' = −J_v⁺J_v'J_v⁺ + PJ_v'ᵀG; P'' = Y + Yᵀ with
Y = −(J_v⁺)'J_v'P − J_v⁺J_v''P − J_v⁺J_v'P'; A' = J_ω'P + J_ωP',
A'' = J_ω''P + 2J_ω'P' + J_ωP''. Units follow J's (per rad, or per m of a prismatic
joint); σ'' is per (rad/s)² of v, i.e. the measure bias vᵀ∇²σ v.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class BlockDerivatives(NamedTuple):
    """A block at q and its derivatives."""

    A: np.ndarray  # m_b × n
    dA: np.ndarray  # n × m_b × n, dA[j] = ∂A/∂q_j
    A2: np.ndarray | None  # m_b × n, d²/dt² A(q + t v), None without v


def _along(v: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Σⱼ vⱼ d[j] (the derivative along v; np.tensordot costs ~20 µs here)."""
    return (v @ d.reshape(len(v), -1)).reshape(d.shape[1:])


def translational_block(
    J: np.ndarray, dJ: np.ndarray, J2: np.ndarray | None, trans: list[int]
) -> BlockDerivatives:
    """A = J_v (task rows ``trans`` of J, dJ (n × m × n), J2 (m × n))."""
    return BlockDerivatives(J[trans], dJ[:, trans, :], None if J2 is None else J2[trans])


def rotational_block(
    J: np.ndarray,
    dJ: np.ndarray,
    J2: np.ndarray | None,
    v: np.ndarray | None,
    trans: list[int],
    rot: list[int],
) -> BlockDerivatives:
    """A = J_ω P (P onto null(J_v); J_v of full row rank) and its derivatives (module
    docstring); without translational rows P = I."""
    Jw, dJw = J[rot], dJ[:, rot, :]
    if not trans:
        return BlockDerivatives(Jw, dJw, None if J2 is None else J2[rot])
    Jv, dJv = J[trans], dJ[:, trans, :]
    Uv, Sv, Vt = np.linalg.svd(Jv)  # by SVD: accurate next to a translational singularity
    r = len(trans)
    Jp = (Vt[:r].T / Sv) @ Uv.T
    G = (Uv / Sv**2) @ Uv.T
    P = Vt[r:].T @ Vt[r:]
    X = Jp @ dJv @ P
    dP = -X - np.transpose(X, (0, 2, 1))
    dA = dJw @ P + Jw @ dP
    if J2 is None or v is None:
        return BlockDerivatives(Jw @ P, dA, None)
    J1, P1, Jw1 = (_along(v, d) for d in (dJv, dP, dJw))
    Jp1 = -Jp @ J1 @ Jp + P @ J1.T @ G
    Y = -Jp1 @ J1 @ P - Jp @ J2[trans] @ P - Jp @ J1 @ P1
    P2 = Y + Y.T
    A2 = J2[rot] @ P + 2 * Jw1 @ P1 + Jw @ P2
    return BlockDerivatives(Jw @ P, dA, A2)


class VectorDerivatives(NamedTuple):
    """One reported singular vector's measure and derivatives at q."""

    sigma: float  # ‖Aᵀu‖
    grad: np.ndarray  # ∂σ/∂q (n)
    du: np.ndarray  # ∂u/∂q (m_b × n, block coordinates)
    bias: float  # σ'' along v (0 without v)


def vector_derivatives(
    U: np.ndarray,
    S: np.ndarray,
    blk: BlockDerivatives,
    u: np.ndarray,
    own: list[int],
    degenerate: bool,
    v: np.ndarray | None,
) -> VectorDerivatives:
    """Derivatives of the left singular vector u of ``blk.A`` (module docstring).

    ``U`` (m_b × m_b), ``S`` (m_b): the SVD at q; ``own``: the indices of U whose
    singular value is u's (u itself, or the exactly zero cluster if ``degenerate``),
    skipped in the sum for ∂u; ``v``: joint velocities for σ'' (None: bias 0).
    """
    A, dA = blk.A, blk.dA
    g = A.T @ u
    sigma = float(np.linalg.norm(g))
    dAtu = u @ dA  # row j = A'_jᵀ u
    Mu = dA @ g + dAtu @ A.T  # row j = (A'_j Aᵀ + A A'_jᵀ) u
    keep = [k for k in range(U.shape[1]) if k not in own]
    lam = 0.0 if degenerate else sigma**2
    Uo = U[:, keep]
    du = Uo @ ((Uo.T @ Mu.T) / (lam - S[keep] ** 2)[:, None])
    if degenerate:
        nz = [k for k in range(len(S)) if k not in own and S[k] > 0]
        W = (A.T @ U[:, nz]) / S[nz]  # right vectors of the nonzero σ
        grad = np.linalg.norm(dAtu - (dAtu @ W) @ W.T, axis=1)
    else:
        W = np.zeros((A.shape[1], 0))
        grad = dAtu @ (g / sigma)
    bias = 0.0
    if v is not None and blk.A2 is not None and np.any(v):
        A1 = _along(v, dA)
        u1 = du @ v
        g1 = A1.T @ u + A.T @ u1
        h = blk.A2.T @ u + 2 * (A1.T @ u1)
        if not degenerate:
            w = g / sigma
            s1 = float(w @ g1)
            bias = float(w @ h - sigma * (u1 @ u1) + (g1 @ g1 - s1**2) / sigma)
        else:
            n1 = float(np.linalg.norm(g1))
            scale = float(np.linalg.norm(A1.T @ u)) + float(np.linalg.norm(A)) * float(
                np.linalg.norm(u1)
            )
            if n1 > 1e-9 * scale and n1 > 0:
                bias = float(g1 @ h) / n1
            else:
                bias = float(np.linalg.norm(h - (h @ W) @ W.T))
    return VectorDerivatives(sigma, grad, du, bias)


#: (σ, ∂σ/∂q, ∂axis/∂q (3 × n), vᵀ∇²σ v) of one reported vector.
Derived = tuple[float, np.ndarray, np.ndarray, float]


def closed_form_derive(
    U: np.ndarray,
    S: np.ndarray,
    blk: BlockDerivatives,
    T: np.ndarray,
    v: np.ndarray | None,
    u: np.ndarray,
    i: int,
    deg0: int,
    degenerate: bool,
) -> Derived:
    """:func:`vector_derivatives` of the i-th reported vector u (the i-th smallest σ;
    ``deg0`` of the block's σ are exactly 0 at q), its ∂u mapped to the 3-D axis by T."""
    r = len(S)
    own = list(range(r - deg0, r)) if degenerate else [r - 1 - i]
    d = vector_derivatives(U, S, blk, u, own, degenerate, v)
    return d.sigma, d.grad, T @ d.du, d.bias
