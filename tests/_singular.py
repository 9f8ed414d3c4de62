"""Helpers of the singularity tests: evaluations of the models at q, differences, ranks and
the exact PUMA lock configurations (puma_configurations, the configs fixture).
"""

from __future__ import annotations

import math

import numpy as np
from _robots import Arm

from drake_singular.singularities import (
    Puma560Singularities,
    reduced_jacobian,
)


def analytic(arm, q):
    return {s.name: s for s in arm.model.analyze(arm.plant, arm.set(q), np.zeros(6))}


def hold_jacobian(s):
    """The Jacobian a Type 2 direction task holds c with (the model's hold Jacobian, else
    the direction's own)."""
    return s.hold_jacobian if s.hold_jacobian is not None else s.direction_jacobian


def null_motion_without_c(J, c, offset=0):
    """The unit joint motion of J's null space once its row along ``c`` is removed (rows
    ``offset``…``offset``+2: 0 rotational, 3 translational): the last right singular vector."""
    rows = slice(offset, offset + 3)
    M = J.copy()
    M[rows] -= np.outer(c, c @ J[rows])
    return np.linalg.svd(M)[2][-1]


def generic(arm, q, v=None):
    v = np.zeros(arm.plant.num_velocities()) if v is None else v
    return arm.generic.analyze(arm.plant, arm.set(q), v)


def bisect(f, a, b, iters=200):
    fa = f(a)
    assert fa * f(b) < 0
    for _ in range(iters):
        c = 0.5 * (a + b)
        if fa * f(c) <= 0:
            b = c
        else:
            a, fa = c, f(c)
    return 0.5 * (a + b)


def angle(a, b):
    """Angle between unit vectors, accurate for small angles."""
    return math.atan2(np.linalg.norm(np.cross(a, b)), a @ b)


def central(plus, minus, name, attr, h):
    """Central differences of attribute ``attr`` of singularity ``name`` (rows: joints)."""
    return np.array(
        [(getattr(p[name], attr) - getattr(m[name], attr)) / (2 * h)
         for p, m in zip(plus, minus, strict=True)]
    )  # fmt: skip


def rank(J, rtol=1e-9):
    s = np.linalg.svd(J, compute_uv=False)
    return int(np.sum(s > rtol * s[0])), s


# ------------------------------------------------------------ exact PUMA configurations
def puma_configurations(m: Puma560Singularities, arm: Arm) -> dict:
    """name → (q, exact locks). q4 of the pairs is chosen so that rank(J) = 6 − #locks."""
    q3s = math.atan2(-m.d4, m.a3)  # elbow lock, stretched (−87.31°)

    def s_o(q2, q3):
        return m.a2 * np.cos(q2) + m.a3 * np.cos(q2 + q3) - m.d4 * np.sin(q2 + q3)

    q2o = bisect(lambda x: s_o(x, -0.5), 0.0, 2.0)

    # overhead + wrist: q4 with the wrist direction ⟂ the rotation of the arm's null motion
    def f(q4):
        q = np.array([0.1, q2o, -0.5, q4, 0.0, 0.2])
        J = arm.J(q)
        n_arm = np.linalg.svd(J[3:, :3])[2][-1]
        return analytic(arm, q)["wrist"].axis @ (J[:3, :3] @ n_arm)

    grid = np.linspace(-np.pi, np.pi, 73)
    vals = [f(x) for x in grid]
    k = next(i for i in range(len(grid) - 1) if vals[i] * vals[i + 1] < 0)
    q4ow = bisect(f, grid[k], grid[k + 1])
    return {
        "elbow": ((0.1, 0.3, q3s, 0.4, 0.6, 0.2), {"elbow"}),
        "overhead": ((0.1, q2o, -0.5, 0.4, 0.6, 0.2), {"overhead"}),
        "wrist": ((0.1, 0.3, -0.8, 0.4, 0.0, 0.2), {"wrist"}),
        # q4 = 0: z4 ∥ z1, the rotation axis of the elbow null motion
        "elbow+wrist": ((0.1, 0.3, q3s, 0.0, 0.0, 0.2), {"elbow", "wrist"}),
        "elbow+overhead": ((0.2, math.pi / 2, q3s, 0.3, 0.5, 0.1), {"elbow", "overhead"}),
        "overhead+wrist": ((0.1, q2o, -0.5, q4ow, 0.0, 0.2), {"overhead", "wrist"}),
        "all_three": ((0.2, math.pi / 2, q3s, 0.0, 0.0, 0.1), {"elbow", "overhead", "wrist"}),
    }


CONFIG_NAMES = [
    "elbow", "overhead", "wrist",
    "elbow+wrist", "elbow+overhead", "overhead+wrist", "all_three",
]  # fmt: skip


# ----------------------------------------------------------------------- Type, in numbers
def null_motion(puma, q, name):
    S = analytic(puma, q)
    J = puma.J(q)
    J_r, _, _ = reduced_jacobian(J, [S[name].direction], [S[name].kind])
    n = np.linalg.svd(J_r)[2][-1]
    assert np.linalg.norm(J_r @ n) <= 1e-12
    return S[name], n
