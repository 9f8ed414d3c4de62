"""The kinematic chain of an arm: the closed-form derivatives of its Jacobian, the
shoulder point and lever arm at the default configuration, and the argument checks of
:class:`~drake_singular.singularities.numeric.GenericSingularities`.

Closed-form ∂J/∂q (serial chain of revolute and prismatic joints, rows ``[ω; v]`` in W,
columns per joint velocity, J of a point Ep): column i of J at q *is* the twist ξᵢ of
joint i referred to the point r = Ep(q) — revolute ``(zᵢ, zᵢ × (r − oᵢ))``, prismatic
``(0, zᵢ)`` — so no joint origin is needed. A twist fixed in the body moved by joint j
changes as ∂ξᵢ/∂qⱼ = [ξⱼ, ξᵢ] for j before i in the chain (0 otherwise), with the Lie
bracket [(ω₁, v₁), (ω₂, v₂)] = (ω₁ × ω₂, ω₁ × v₂ − ω₂ × v₁) — for a revolute j that is
∂zᵢ/∂qⱼ = zⱼ × zᵢ and ∂oᵢ/∂qⱼ = zⱼ × (oᵢ − oⱼ), for a prismatic j ∂oᵢ/∂qⱼ = zⱼ. The
point moves too: ∂J_vᵢ/∂qⱼ = [ξⱼ, ξᵢ]_v + ωᵢ × J_vⱼ for every j (∂Ep/∂qⱼ = J_vⱼ).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, PrismaticJoint, RevoluteJoint

from drake_singular.errors import ConfigurationError


def _positive(label: str, val: Any, what: str = "a number > 0") -> float:
    try:
        x = float(val)
    except (TypeError, ValueError):
        raise ConfigurationError(f"{label} must be {what}, got {val!r}") from None
    return x


def check_plant(plant: Any) -> None:
    """A finalized MultibodyPlant with q̇ = v, or ConfigurationError."""
    if not isinstance(plant, MultibodyPlant):
        raise ConfigurationError(f"plant must be a MultibodyPlant, got {type(plant).__name__}")
    if not plant.is_finalized():
        raise ConfigurationError("GenericSingularities: the plant must be finalized")
    if plant.num_positions() != plant.num_velocities():
        raise ConfigurationError(
            "GenericSingularities needs q̇ = v (revolute/prismatic joints only); the plant "
            f"has {plant.num_positions()} positions and {plant.num_velocities()} velocities"
        )


def check_epsilon(label: str, val: Any) -> float:
    x = _positive(label, val)
    if not (math.isfinite(x) and x > 0):
        raise ConfigurationError(f"{label} must be finite and > 0, got {val!r}")
    return x


def check_length(value: Any) -> float:
    L = _positive("characteristic_length", value, "a length in m > 0")
    if not (math.isfinite(L) and L > 0):
        raise ConfigurationError(f"characteristic_length must be finite and > 0 (m), got {value!r}")
    return L


def check_task_rows(task_rows: Sequence[int] | None, n: int) -> tuple[int, ...]:
    if task_rows is None:
        rows = tuple(range(6))
    else:
        try:
            rows = tuple(int(r) for r in task_rows)
            ok = all(float(r) == int(r) for r in task_rows)
        except (TypeError, ValueError):
            raise ConfigurationError(
                f"task_rows must be indices into [ωx, ωy, ωz, vx, vy, vz] (0…5), got {task_rows!r}"
            ) from None
        if not ok or not rows or any(r < 0 or r > 5 for r in rows) or len(set(rows)) != len(rows):
            raise ConfigurationError(
                "task_rows must be distinct indices into [ωx, ωy, ωz, vx, vy, vz] (0…5), "
                f"got {task_rows!r}"
            )
        rows = tuple(sorted(rows))
    if len(rows) > n:
        raise ConfigurationError(
            f"the task has {len(rows)} rows {rows} but the plant only {n} velocities, so it "
            "is singular everywhere; choose task_rows with at most that many rows "
            "(a planar arm in the x-y plane: (2, 3, 4))"
        )
    return rows


def check_count(label: str, value: Any, rows: int) -> int:
    if value is None:
        return max(1, rows - 1) if rows > 0 else 0
    if not isinstance(value, (int, np.integer)) or isinstance(value, bool):
        raise ConfigurationError(f"{label} must be an integer, got {value!r}")
    if not 0 <= value <= rows:
        raise ConfigurationError(
            f"{label} must be between 0 and {rows} (rows of the block), got {value}"
        )
    return int(value)


def joint_chain(plant: MultibodyPlant, frame_E: Frame) -> list[Any]:
    """The movable joints from the world to frame_E's body, base first."""
    inboard = {}
    for ji in plant.GetJointIndices():
        j = plant.get_joint(ji)
        inboard[int(j.child_body().index())] = j
    world = int(plant.world_body().index())
    chain, b = [], int(frame_E.body().index())
    while b != world and b in inboard:
        j = inboard[b]
        if j.num_velocities() > 0:
            chain.append(j)
        b = int(j.parent_body().index())
    return chain[::-1]


def serial_velocity_indices(plant: MultibodyPlant, frame_E: Frame) -> np.ndarray | None:
    """The velocity indices of the joints from the world to frame_E's body, base first,
    if every movable joint there is revolute or prismatic and the path reaches the
    world; None otherwise (a floating, ball, planar, universal, screw… joint, or a body
    not connected to the world by joints): then the closed form does not apply."""
    inboard = {}
    for ji in plant.GetJointIndices():
        j = plant.get_joint(ji)
        inboard[int(j.child_body().index())] = j
    world = int(plant.world_body().index())
    out, b = [], int(frame_E.body().index())
    while b != world:
        if b not in inboard:
            return None
        j = inboard[b]
        if j.num_velocities() > 0:
            if not isinstance(j, (RevoluteJoint, PrismaticJoint)) or j.num_positions() != 1:
                return None
            if j.position_start() != j.velocity_start():
                return None
            out.append(j.velocity_start())
        b = int(j.parent_body().index())
    return np.array(out[::-1], dtype=int)


#: The Levi-Civita symbol: (a × b)ᵢ = εᵢⱼₖ aⱼ bₖ (one einsum call instead of nine ufuncs).
_EPS = np.zeros((3, 3, 3))
_EPS[0, 1, 2] = _EPS[1, 2, 0] = _EPS[2, 0, 1] = 1.0
_EPS[0, 2, 1] = _EPS[2, 1, 0] = _EPS[1, 0, 2] = -1.0


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Column-wise a × b of 3 × k arrays."""
    return np.einsum("ijk,ja,ka->ia", _EPS, a, b)


def _bracket(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Column-wise Lie bracket of twists (6 × k, rows [ω; v])."""
    return np.vstack([_cross(a[:3], b[:3]), _cross(a[:3], b[3:]) - _cross(b[:3], a[3:])])


def jacobian_derivatives(J: np.ndarray, chain: np.ndarray) -> np.ndarray:
    """∂J/∂qⱼ (n × 6 × n, [j, row, column]) of the 6 × n spatial Jacobian J of a point
    (rows [ω; v] in W, rad/s and m/s per rad/s or m/s) for the serial chain ``chain``
    (velocity indices, base first); the rule is in the module docstring (1/rad or 1/m
    per unit of qⱼ)."""
    n, k = J.shape[1], len(chain)
    X = J[:, chain]  # 6 × k, the joint twists at r = Ep
    Cww = np.einsum("ijk,ja,kb->aib", _EPS, X[:3], X[:3])  # [a, :, b] = ω_a × ω_b
    Cwv = np.einsum("ijk,ja,kb->aib", _EPS, X[:3], X[3:])  # [a, :, b] = ω_a × v_b
    CwvT = np.transpose(Cwv, (2, 1, 0))  # [a, :, b] = ω_b × v_a
    upper = np.tri(k, k, -1).T[:, None, :]  # a before b
    out = np.zeros((n, 6, n))
    block = np.concatenate([Cww * upper, (Cwv - CwvT) * upper + CwvT], axis=1)
    out[np.ix_(chain, np.arange(6), chain)] = block
    return out


def jacobian_second_derivative(J: np.ndarray, chain: np.ndarray, v: np.ndarray) -> np.ndarray:
    """d²/dt² J(q + t v) at t = 0 (6 × n) for the serial chain: with V₍<ᵢ₎ = Σ_{j<i} vⱼξⱼ,
    ξ̇ᵢ = [V₍<ᵢ₎, ξᵢ], ξ̈ᵢ = [V̇₍<ᵢ₎, ξᵢ] + [V₍<ᵢ₎, ξ̇ᵢ] (twists at the fixed point r = Ep(q));
    the point's column J_vᵢ = vᵢ(r) + ωᵢ × (Ep − r) adds 2 ω̇ᵢ × ṗ + ωᵢ × p̈, ṗ = J_v v,
    p̈ = J̇_v v. Units: those of J per (rad/s)² (v in rad/s or m/s)."""
    X = J[:, chain]
    vc = np.asarray(v, float)[chain]
    Xv = X * vc
    V = np.cumsum(Xv, axis=1) - Xv  # exclusive: Σ_{a<b} v_a ξ_a
    dX = _bracket(V, X)
    dXv = dX * vc
    ddX = _bracket(np.cumsum(dXv, axis=1) - dXv, X) + _bracket(V, dX)
    pd = X[3:] @ vc
    wx = np.einsum("ijk,ja->ika", _EPS, X[:3])  # [:, :, a]: ω_a × (·)
    pdd = dX[3:] @ vc + np.einsum("ika,k,a->i", wx, pd, vc)  # J̇_v v
    ddX[3:] += 2 * np.einsum("ijk,ja,k->ia", _EPS, dX[:3], pd) + np.einsum("ika,k->ia", wx, pdd)
    out = np.zeros((6, J.shape[1]))
    out[:, chain] = ddX
    return out


def shoulder_and_lever(
    plant: MultibodyPlant, frame_E: Frame, p: np.ndarray, chain: list[Any]
) -> tuple[np.ndarray, float]:
    """(shoulder point o in W, largest lever arm to Ep in m) at the default q.

    o: the point of the first joint's axis closest to the second joint's axis, or the
    first joint's origin if they are parallel.
    """
    ctx = plant.CreateDefaultContext()
    W = plant.world_frame()
    p_W = plant.CalcPointsPositions(ctx, frame_E, p.reshape(3, 1), W).ravel()
    axes = []
    for j in chain:
        if isinstance(j, RevoluteJoint):
            X = plant.CalcRelativeTransform(ctx, W, j.frame_on_child())
            axes.append((X.translation(), X.rotation().multiply(j.revolute_axis())))
    if not axes:
        o = np.zeros(3)
        if chain:
            o = plant.CalcRelativeTransform(ctx, W, chain[0].frame_on_child()).translation()
        return o, 0.0
    lever = max(np.linalg.norm((p_W - o) - a * (a @ (p_W - o))) for o, a in axes)
    o1, a1 = axes[0]
    o_ref = o1
    if len(axes) > 1:
        o2, a2 = axes[1]
        c = np.cross(a1, a2)
        if np.linalg.norm(c) > 1e-9:
            # foot on axis 1 of the common normal: t such that (o1 + t a1 − o2) ⟂ a2, c
            b = o2 - o1
            t = np.dot(np.cross(b, a2), c) / np.dot(c, c)
            o_ref = o1 + t * a1
    return np.asarray(o_ref, float).copy(), float(lever)
