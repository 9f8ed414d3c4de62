"""The compiled tick's joint-space check (numba ``njit``): whether a tick needs the
joint-space levels of the law (:mod:`drake_singular.laws.joint_space`), which the PUMA
kernels do not compute.

:func:`needs_joint_levels` is True when a joint is inside its position-limit buffer or
the commanded task speed would have to be scaled to respect the joint velocity limits
(:func:`command_speed_ratio` is ``laws.joint_space.speed_scale``'s ratio, step for step).
Such ticks are rare (the PUMA's built-in scenarios have none) and run the numpy law.

:func:`speed_bound_binds` is True when the law's speed guard acts
(``laws.joint_space.speed_bounds``); such ticks run the numpy law too.
"""

import math

import numpy as np
from numba import njit

from drake_singular.kernels.lapack import solve
from drake_singular.kernels.linalg import mass_matrix_inverse


@njit(cache=True, error_model="numpy")
def command_speed_ratio(J, V_command, directions, weights, limit_fraction, damping):
    """max |q̇ᵢ| / (fraction·limitᵢ) of the damped least-squares joint rates of
    ``V_command`` on the rows kept when the directions of positive weight fade out by
    their weights (``laws.joint_space.kept_rows_map``; ``limit_fraction`` =
    fraction·limits, rad/s; ``damping`` λ)."""
    n = J.shape[1]
    G = np.eye(6)  # Gram–Schmidt projector
    P = np.eye(6)  # I − Σ wᵢ rᵢrᵢᵀ
    for i in range(directions.shape[0]):
        if weights[i] <= 0.0:
            continue
        r = G @ np.ascontiguousarray(directions[i])
        nrm = math.sqrt(r @ r)
        if nrm > 1e-9:
            r = r / nrm
            G = G - np.outer(r, r)
            P = P - weights[i] * np.outer(r, r)
    Jr = P @ np.ascontiguousarray(J)
    M = Jr @ Jr.T + damping * damping * np.eye(6)
    rhs = np.empty((6, 1))
    rhs[:, 0] = P @ np.ascontiguousarray(V_command)
    x = np.empty((6, 1))
    if not solve(M, rhs, x):
        return np.inf
    qdot = np.ascontiguousarray(Jr.T) @ np.ascontiguousarray(x[:, 0])
    ratio = 0.0
    for i in range(n):
        ratio = max(ratio, abs(qdot[i]) / limit_fraction[i])
    return ratio


@njit(cache=True, error_model="numpy")
def estimate_weights(measures, eps, out):
    """``laws.joint_space.estimate_weight`` of each measure into ``out``: the C¹
    smoothstep from 0 at |s| = 2ε to 1 at |s| = ε (blend_weight(s, 2ε, 0.5))."""
    for i in range(measures.shape[0]):
        x = (2.0 * eps[i] - abs(measures[i])) / (0.5 * 2.0 * eps[i])
        if x <= 0.0:
            out[i] = 0.0
        elif x >= 1.0:
            out[i] = 1.0
        else:
            out[i] = x * x * (3.0 - 2.0 * x)
    return out


@njit(cache=True, error_model="numpy")
def needs_joint_levels(q, v, lo_edge, hi_edge, J, Jdotv, V_d, A_d, e, cat_gain, cat_max, kd,
                       dirs, measures, eps, limit_fraction, damping):  # fmt: skip
    """True if a joint is inside its limit buffer (q < lo_edge or q > hi_edge; ±inf edges
    where off), or the command a time constant ahead, V_d + sat(cat_gain·e) + (A_d − J̇v)/kd (the
    catch-up saturated per block at cat_max = (angular, linear)), implies joint rates
    beyond ``limit_fraction`` (an empty ``limit_fraction``: no velocity limits), the
    directions of the singularities of ``measures`` (with their ``eps``) left out of the
    estimate by :func:`estimate_weights`."""
    for i in range(q.shape[0]):
        if q[i] < lo_edge[i] or q[i] > hi_edge[i]:
            return True
    if limit_fraction.shape[0] == 0:
        return False
    V = np.empty(6)
    for b in range(2):
        c = cat_gain[3 * b : 3 * b + 3] * e[3 * b : 3 * b + 3]
        nrm = math.sqrt(c @ c)
        if nrm > cat_max[b]:
            c = c * (cat_max[b] / nrm)
        V[3 * b : 3 * b + 3] = V_d[3 * b : 3 * b + 3] + c
    for i in range(6):
        V[i] = V[i] + (A_d[i] - Jdotv[i]) / kd[i]
    weights = estimate_weights(measures, eps, np.empty(measures.shape[0]))
    return command_speed_ratio(J, V, dirs, weights, limit_fraction, damping) > 1.0


@njit(cache=True, error_model="numpy")
def _bound(margin, cap, kd):
    """``laws.joint_space.speed_bounds``' bound (rad/s²) at a margin (rad/s) to ``cap``."""
    if margin >= 0.0:
        x0 = 0.1 * cap
        return kd * (np.sqrt(2.0 * cap * margin + x0 * x0) - x0)
    return kd * margin


@njit(cache=True, error_model="numpy")
def speed_bound_binds(A, b, g, tau, v, guard):
    """Whether the speed guard acts this tick (``laws.joint_space.speed_bounds``): a
    joint's acceleration under the unclipped torque ``tau`` (gravity included),
    q̈ = A⁻¹(τ − b − g), outside its bounds. ``guard`` = [k_d, guard speed of each joint
    (rad/s)] (empty: off). Non-finite accelerations do not count (the never-NaN
    fallback handles them)."""
    n = v.shape[0]
    if guard.shape[0] == 0:
        return False
    kd = guard[0]
    Ainv = np.empty((n, n))
    if not mass_matrix_inverse(A, Ainv):
        return False
    qdd = Ainv @ (tau - b - g)
    for i in range(n):
        if not np.isfinite(qdd[i]):
            continue
        cap = guard[1 + i]
        if qdd[i] > _bound(cap - v[i], cap, kd) or qdd[i] < -_bound(cap + v[i], cap, kd):
            return True
    return False
