"""The finite-difference fallback of the numeric model (:mod:`.numeric`).

Used only where the closed form (:mod:`.chain`, :mod:`.perturbation`) does not apply:
a joint between the world and E that is neither revolute nor prismatic, or a body not
connected to the world through joints; and, for the rotational block, exactly at a
translational singularity (there the hold space is a limit, not null(J_v)).

Rule: J at q and at q ± h·eⱼ (central differences, :data:`FD_STEP` rad, 2n + 1 plant
Jacobians), plus q ± h_b·v/‖v‖ (:data:`FD_STEP_BIAS` rad) for the measure bias, a second
difference of σ continued through zero (its sign follows the right singular vector;
exactly at σ = 0 it is referred to the + side of each pair).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable

from drake_singular.singularities.blocks import Block, continue_vector

FD_STEP = 1e-5  # rad, central differences for gradients and direction Jacobians
FD_STEP_BIAS = 1e-4  # rad, second difference along v for measure_bias


def configuration_stack(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """q, q + h e_1, q − h e_1, …, and (if v ≠ 0) q ± h_b v/‖v‖: (2n + 1 [+ 2]) × n."""
    n, h = len(q), FD_STEP
    steps = np.repeat(np.eye(n), 2, axis=0) * np.tile([h, -h], n)[:, None]
    Q = [q[None, :], q + steps]
    vnorm = float(np.linalg.norm(v))
    if vnorm > 0:
        Q.append(q + np.outer([FD_STEP_BIAS, -FD_STEP_BIAS], v / vnorm))
    return np.vstack(Q)


def plant_jacobians(
    plant: MultibodyPlant,
    ctx: Any,
    frame_E: Frame,
    p: np.ndarray,
    rows: Sequence[int],
    Q: np.ndarray,
) -> np.ndarray:
    """Task Jacobians (K × m × n, rows ``rows`` of [ω; v] in W) of point p of frame_E at
    the configurations Q (K × n), set one by one on the scratch context ``ctx``."""
    W = plant.world_frame()
    out = np.empty((len(Q), len(rows), plant.num_velocities()))
    for k, q in enumerate(Q):
        plant.SetPositions(ctx, q)
        J = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, frame_E, p, W, W)
        out[k] = J[list(rows)]
    return out


def stack_derivative(J: np.ndarray) -> np.ndarray:
    """∂J/∂q_j (n × m × n) by central differences over :func:`configuration_stack`."""
    n = J.shape[2]
    return (J[1 : 2 * n + 1 : 2] - J[2 : 2 * n + 2 : 2]) / (2 * FD_STEP)


def fd_vector_derivatives(
    blk: Block,
    u: np.ndarray,
    cluster: int,
    degenerate: bool,
    T: np.ndarray,
    vnorm: float,
    undefined: bool,
) -> tuple[float, np.ndarray, np.ndarray, float]:
    """(σ, ∂σ/∂q, ∂axis/∂q (3 × n), vᵀ∇²σ v) of the block vector u over the stack."""
    n = blk.A.shape[2]
    h = FD_STEP
    plus, minus = slice(1, 2 * n + 1, 2), slice(2, 2 * n + 2, 2)
    uk, sk, wk = continue_vector(blk, u, cluster)
    if degenerate:
        ref = np.empty_like(wk)
        ref[plus], ref[minus] = wk[plus], wk[plus]
        if vnorm > 0:
            ref[-2:] = wk[-2]
    else:
        ref = np.broadcast_to(wk[0], wk.shape)
    s_signed = sk * np.where(np.sum(wk * ref, axis=1) < 0, -1.0, 1.0)
    grad = (s_signed[plus] - s_signed[minus]) / (2 * h)
    if degenerate and np.any(grad):
        grad = grad * np.sign(grad[np.argmax(np.abs(grad))])
    axes = uk @ T.T
    du = (axes[plus] - axes[minus]).T / (2 * h)
    bias = 0.0
    if vnorm > 0 and not undefined:
        s0 = 0.0 if degenerate else sk[0]
        bias = vnorm**2 * (s_signed[-2] + s_signed[-1] - 2 * s0) / FD_STEP_BIAS**2
    return float(sk[0]), grad, du, float(bias)


def fd_derive(
    blk: Block,
    T: np.ndarray,
    vnorm: float,
    undefined: bool,
    u: np.ndarray,
    i: int,
    deg0: int,
    degenerate: bool,
) -> tuple[float, np.ndarray, np.ndarray, float]:
    """:func:`fd_vector_derivatives` of the i-th reported vector u of the block (the
    numeric model's ``derive`` hook; ``deg0``: the block's exactly zero σ at q)."""
    return fd_vector_derivatives(blk, u, deg0 if degenerate else 1, degenerate, T, vnorm, undefined)


__all__ = [
    "fd_derive",
    "plant_jacobians",
    "FD_STEP",
    "FD_STEP_BIAS",
    "configuration_stack",
    "fd_vector_derivatives",
    "stack_derivative",
]
