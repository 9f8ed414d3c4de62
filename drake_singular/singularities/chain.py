"""The kinematic chain of an arm at its default configuration (shoulder point, lever
arm) and the argument checks of :class:`~drake_singular.singularities.numeric.GenericSingularities`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, RevoluteJoint

from drake_singular.errors import ConfigurationError


def _positive(label: str, val: Any, what: str = "a number > 0") -> float:
    try:
        x = float(val)
    except (TypeError, ValueError):
        raise ConfigurationError(f"{label} must be {what}, got {val!r}") from None
    return x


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
