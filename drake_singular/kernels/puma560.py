"""Analytic PUMA 560 singularities from the plant terms of one tick (numba ``njit``).

The same quantities as :meth:`drake_singular.singularities.Puma560Singularities.analyze`,
computed from the spatial Jacobian J (rows [ω; v], W) of the operational point Ep and
its pose (R_WE, p_WE) only — no further Drake calls:

- the columns of J_ω are the joint axes zᵢ (W); the axis of a link's z is the column of
  the joint that moves it (sign captured at construction, ``pc[PC_SIGN:]``);
- ∂zᵢ/∂qⱼ = zⱼ × zᵢ for joints j before i (j ≥ i: 0);
- the wrist centre is p_wc = p_WE + R_WE r (r: wrist centre in E from Ep, constant),
  its translational Jacobian J_v + [ωⱼ × (p_wc − p_WE)]ⱼ;
- the shoulder point o1 (DH frame 1's origin, on joint 1's axis) is fixed in W.

Constants ``pc`` (layout.PC_*) are captured once from the plant; ``idx`` (6 ints) are
the velocity indices of joints 1…6 (= position indices: q̇ = v for revolute joints).
"""

import math

import numpy as np
from numba import njit

from drake_singular.kernels.layout import (
    PC_A2,
    PC_A3,
    PC_D3,
    PC_D4,
    PC_EPS,
    PC_L3,
    PC_O1,
    PC_SIGN,
    PC_WC_E,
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


@njit(cache=True, error_model="numpy")
def _unit_with_jacobian(x, dx, u, du):
    """u = x/|x| and du = (I − uuᵀ) dx / |x| (3 and 3×n); u = x, du = 0 if x = 0."""
    nx = np.sqrt(x @ x)
    if nx == 0.0:
        u[:] = x
        du[:, :] = 0.0
        return
    u[:] = x / nx
    du[:, :] = ((np.eye(3) - np.outer(u, u)) @ dx) / nx


@njit(cache=True, error_model="numpy")
def _skew(a):
    """[a]× (3×3): [a]× b = a × b."""
    return np.array(((0.0, -a[2], a[1]), (a[2], 0.0, -a[0]), (-a[1], a[0], 0.0)))


@njit(cache=True, error_model="numpy")
def _axis_jacobian(J, z, idx, upto):
    """∂z/∂q (3×n) of the z axis of the link moved by joints idx[0..upto): −[z]× J_ω of
    that link (column j = ωⱼ × z, rad/rad; zero for the joints after it)."""
    Jw = np.zeros((3, J.shape[1]))
    for a in range(upto):
        Jw[:, idx[a]] = J[0:3, idx[a]]
    return -_skew(z) @ Jw


@njit(cache=True, error_model="numpy")
def puma_factors(pc, idx, q, v, sf, grad):
    """s_e, s_o, s_w (m, m, -) into sf[:, SF_MEAS], their gradients into grad (3×n)
    and vᵀ∇²sᵢ v into sf[:, SF_BIAS]; returns ∂s_e/∂q3 (m/rad) — method.md:
    s_e = d4 c3 + a3 s3, s_o = a2 c2 + a3 c23 − d4 s23, s_w = s5."""
    a2, a3, d4 = pc[PC_A2], pc[PC_A3], pc[PC_D4]
    i2, i3, i5 = idx[1], idx[2], idx[4]
    q2, q3, q5 = q[i2], q[i3], q[i5]
    c3, s3 = np.cos(q3), np.sin(q3)
    c2, s2 = np.cos(q2), np.sin(q2)
    c23, s23 = np.cos(q2 + q3), np.sin(q2 + q3)
    s_e = d4 * c3 + a3 * s3
    g_e = a3 * c3 - d4 * s3
    s_o = a2 * c2 + a3 * c23 - d4 * s23
    do23 = -a3 * s23 - d4 * c23
    s_w = np.sin(q5)
    grad[:, :] = 0.0
    grad[0, i3] = g_e
    grad[1, i2] = -a2 * s2 + do23
    grad[1, i3] = do23
    grad[2, i5] = np.cos(q5)
    h23 = -a3 * c23 + d4 * s23
    sf[0, SF_MEAS], sf[1, SF_MEAS], sf[2, SF_MEAS] = s_e, s_o, s_w
    # vᵀ∇²s v as (vᵀH)v, the numpy law's order of operations
    n = v.shape[0]
    H = np.zeros((n, n))
    H[i3, i3] = -s_e
    sf[0, SF_BIAS] = (v @ H) @ v
    H[i3, i3] = h23
    H[i2, i2] = h23 - a2 * c2
    H[i2, i3] = h23
    H[i3, i2] = h23
    sf[1, SF_BIAS] = (v @ H) @ v
    H[:, :] = 0.0
    H[i5, i5] = -s_w
    sf[2, SF_BIAS] = (v @ H) @ v
    return g_e


@njit(cache=True, error_model="numpy")
def puma_analysis(pc, idx, J, R_WE, p_WE, q, v, sf, grad, djac):
    """The three PUMA singularities (elbow Type 1 translational, overhead Type 2
    translational, wrist Type 2 rotational) at one state, into sf/grad/djac.

    Directions: elbow unit(p_wc − o1), overhead z1, wrist unit(z3 × z4), each with its
    Jacobian (3×n, per rad); turn axes: overhead world z, wrist z3; elbow reach sign
    −1 if ∂s_e/∂q3 > 0 else +1 (see ``Puma560Singularities``).
    """
    n = J.shape[1]
    g_e = puma_factors(pc, idx, q, v, sf, grad)
    sf[:, SF_DIR:] = 0.0
    sf[:, SF_HASTURN] = 0.0
    sf[:, SF_REACH] = 0.0
    for i in range(3):
        sf[i, SF_EPS] = pc[PC_EPS + i]
    sf[0, SF_KIND], sf[1, SF_KIND], sf[2, SF_KIND] = 1.0, 1.0, 0.0
    sf[0, SF_TYPE], sf[1, SF_TYPE], sf[2, SF_TYPE] = 1.0, 2.0, 2.0
    z1 = pc[PC_SIGN] * J[0:3, idx[1]].copy()
    z3 = pc[PC_SIGN + 1] * J[0:3, idx[3]].copy()
    z4 = pc[PC_SIGN + 2] * J[0:3, idx[4]].copy()
    # elbow: unit(p_wc − o1) and its Jacobian from the wrist centre's J_v
    r = R_WE @ pc[PC_WC_E : PC_WC_E + 3]
    Jv = np.empty((3, n))
    for j in range(n):
        w0, w1, w2 = J[0, j], J[1, j], J[2, j]
        Jv[0, j] = J[3, j] + w1 * r[2] - w2 * r[1]
        Jv[1, j] = J[4, j] + w2 * r[0] - w0 * r[2]
        Jv[2, j] = J[5, j] + w0 * r[1] - w1 * r[0]
    x = p_WE + r - pc[PC_O1 : PC_O1 + 3]
    u = np.empty(3)
    _unit_with_jacobian(x, Jv, u, djac[0])
    sf[0, SF_DIR + 3 : SF_DIR + 6] = u
    sf[0, SF_REACH] = -1.0 if g_e > 0 else 1.0
    # overhead: z1, ∂z1/∂q from joints 1, 2
    djac[1] = _axis_jacobian(J, z1, idx, 2)
    sf[1, SF_DIR + 3 : SF_DIR + 6] = z1
    sf[1, SF_HASTURN] = 1.0
    sf[1, SF_TURN + 2] = 1.0
    # wrist: unit(z3 × z4), ∂(z3 × z4) = −[z4]× ∂z3 + [z3]× ∂z4
    dz3 = _axis_jacobian(J, z3, idx, 4)
    dz4 = _axis_jacobian(J, z4, idx, 5)
    w = np.array(
        (
            z3[1] * z4[2] - z3[2] * z4[1],
            z3[2] * z4[0] - z3[0] * z4[2],
            z3[0] * z4[1] - z3[1] * z4[0],
        )
    )
    dw = -_skew(z4) @ dz3 + _skew(z3) @ dz4
    _unit_with_jacobian(w, dw, u, djac[2])
    sf[2, SF_DIR : SF_DIR + 3] = u
    sf[2, SF_HASTURN] = 1.0
    sf[2, SF_TURN : SF_TURN + 3] = z3


@njit(cache=True, error_model="numpy")
def elbow_targets(pc, p_d, v_d, a_d, t1):
    """Type 1 target of the elbow for a desired wrist-centre motion (m, m/s, m/s²) on
    the + side (posture +1), method.md identity: ρ = |p_d − o1|², g = (ρ − d3² − a2² −
    l3²)/(2 a2), s_e = √(l3² − g²); writes t1 = [1, s_d, ṡ_d, s̈_d] (m, m/s, m/s²),
    s_d = 0 beyond reach."""
    a2, d3, l3 = pc[PC_A2], pc[PC_D3], pc[PC_L3]
    rel = p_d - pc[PC_O1 : PC_O1 + 3]
    rho = rel @ rel
    rho_dot = 2.0 * (rel @ v_d)
    rho_ddot = 2.0 * (v_d @ v_d + rel @ a_d)
    k = 2.0 * a2
    g = (rho - d3 * d3 - a2 * a2 - l3 * l3) / k
    g_dot, g_ddot = rho_dot / k, rho_ddot / k
    s2 = l3 * l3 - g * g
    t1[0] = 1.0
    if s2 <= 0.0:
        t1[1], t1[2], t1[3] = 0.0, 0.0, 0.0
        return
    s = np.sqrt(s2)
    s_dot = -g * g_dot / s if abs(s) > 1e-9 else 0.0
    s_ddot = -(g_dot * g_dot + g * g_ddot + s_dot * s_dot) / s if abs(s) > 1e-9 else 0.0
    t1[1], t1[2], t1[3] = s, s_dot, s_ddot


@njit(cache=True, error_model="numpy")
def sphere_projection(p, center, radius, out):
    """``singularities.frame.sphere_projection`` into ``out`` (7: p*, n, r/D); False
    (``out`` untouched) for p on or inside the sphere."""
    rel = p - center
    D = math.sqrt(rel @ rel)
    if not D > radius:
        return False
    n = rel / D
    out[0:3] = center + radius * n
    out[3:6] = n
    out[6] = radius / D
    return True


@njit(cache=True, error_model="numpy")
def elbow_reach(pc, p_d, out):
    """``Puma560Singularities.type1_reach`` of the elbow: the point of the reach sphere
    |p − o1| = √((a2 + l3)² + d3²) nearest a desired wrist centre beyond it, into ``out``
    (7: p*, n, r/D); False where p_d is within reach."""
    a2, d3, l3 = pc[PC_A2], pc[PC_D3], pc[PC_L3]
    radius = math.sqrt((a2 + l3) ** 2 + d3 * d3)
    return sphere_projection(p_d, pc[PC_O1 : PC_O1 + 3], radius, out)
