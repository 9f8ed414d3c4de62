"""Desired task motion and the Type 1 / Type 2 targets (numba ``njit``, float64 arrays).

Mirrors ``pose_error``, ``desired_task_acceleration``, ``blend_weight``,
``_type2_target`` and ``_type1_rate_targets`` of :mod:`drake_singular.laws.chang_khatib`, rule
for rule. Vectors are in W; twists and accelerations are ``[ω; v]`` (rad/s, m/s) and
``[α; a]`` (rad/s², m/s²).
"""

import math

import numpy as np
from numba import njit

from drake_singular.kernels.layout import (
    KD_ORI,
    KD_POS,
    KP_ORI,
    KP_POS,
    MAX_CATCHUP_ANG,
    MAX_CATCHUP_LIN,
    MAX_MEAS_RATE,
    NULL_RCOND,
    PLANE_RCOND,
    PLANE_TINY,
    SF_DIR,
    SF_KIND,
    SF_TYPE,
    TWIST_NEGLIGIBLE,
    TYPE1_FILTER_JERK,
    WITHHELD_FULL_RATIO,
)
from drake_singular.kernels.svd import svd_full


@njit(cache=True, error_model="numpy")
def per_row(angular, linear):
    """[a, a, a, l, l, l]: a gain per row of [ω; v]."""
    return np.array((angular, angular, angular, linear, linear, linear))


@njit(cache=True, error_model="numpy")
def rotation_error(R_d, R, e):
    """Rotation vector (axis·angle, rad, W) of R_d Rᵀ into e[0:3]: ½(vee of the skew
    part) below 1e-6 rad, the axis from the symmetric part within 1e-4 rad of π."""
    Re = R_d @ R.T
    cos = min(max((Re[0, 0] + Re[1, 1] + Re[2, 2] - 1.0) / 2.0, -1.0), 1.0)
    angle = math.acos(cos)
    w = np.array((Re[2, 1] - Re[1, 2], Re[0, 2] - Re[2, 0], Re[1, 0] - Re[0, 1]))
    if angle < 1e-6:
        e[0:3] = 0.5 * w
        return
    if math.pi - angle < 1e-4:
        B = 0.5 * (Re + np.eye(3))
        k = 0
        for i in range(1, 3):
            if B[i, i] > B[k, k]:
                k = i
        axis = B[:, k] / math.sqrt(max(B[k, k], 1e-16))
        if axis @ w < 0:
            axis = -axis
        e[0:3] = angle * axis / math.sqrt(axis @ axis)
        return
    e[0:3] = angle / (2.0 * math.sin(angle)) * w


@njit(cache=True, error_model="numpy")
def _saturated(x, vmax):
    """x with its norm bounded by vmax (laws.tracking._saturated)."""
    nrm = math.sqrt(x @ x)
    return x * (vmax / nrm) if nrm > vmax else x


@njit(cache=True, error_model="numpy")
def desired_task_acceleration(cfg, R_d, p_d, V_d, A_d, R, p, V, e, Fstar, catchup, sf, weights):
    """e = [rotation vector; position error] (rad, m); catchup = sat(K_p/K_v e) (rad/s,
    m/s, each 3-block bounded by max_catchup_*, the part w (u·c) u along each Type 1
    direction of weight w > 0 saturated apart: laws.tracking.velocity_command); F* =
    ẍ_d + K_v(ẋ_d + catchup − ẋ) (rad/s², m/s²). Velocity saturation after Khatib 1987."""
    rotation_error(R_d, R, e)
    e[3:6] = p_d - p
    Kp = per_row(cfg[KP_ORI], cfg[KP_POS])
    Kd = per_row(cfg[KD_ORI], cfg[KD_POS])
    catchup[:] = (Kp / Kd) * e
    for blk in range(2):
        vmax = cfg[MAX_CATCHUP_ANG] if blk == 0 else cfg[MAX_CATCHUP_LIN]
        c = catchup[3 * blk : 3 * blk + 3]
        lost = False
        for i in range(sf.shape[0]):
            lost = lost or (weights[i] > 0.0 and sf[i, SF_TYPE] == 1.0 and sf[i, SF_KIND] == blk)
        if not lost:  # outside every Type 1 neighbourhood: in place, no temporaries
            nrm = math.sqrt(c @ c)
            if nrm > vmax:
                c *= vmax / nrm
            continue
        c = c.copy()
        along = np.zeros(3)
        o = SF_DIR + 3 * blk
        for i in range(sf.shape[0]):
            if weights[i] > 0.0 and sf[i, SF_TYPE] == 1.0 and sf[i, SF_KIND] == blk:
                axis = sf[i, o : o + 3].copy()
                along += weights[i] * (axis @ c) * axis
        catchup[3 * blk : 3 * blk + 3] = _saturated(c - along, vmax) + _saturated(along, vmax)
    Fstar[:] = A_d + Kd * (V_d + catchup - V)


@njit(cache=True, error_model="numpy")
def smoothstep(x):
    """x²(3 − 2x) of x clipped to [0, 1] (C¹, 0 → 0, 1 → 1)."""
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


@njit(cache=True, error_model="numpy")
def blend_weight(measure, epsilon, beta):
    """wᵢ: 0 for |s| ≥ ε, 1 for |s| ≤ βε, C¹ smoothstep between (dimensionless)."""
    x = (epsilon - abs(measure)) / ((1.0 - beta) * epsilon)
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    return x * x * (3.0 - 2.0 * x)


@njit(cache=True, error_model="numpy")
def induced_rotation(c, J, v, lean, epsilon):
    """laws.targets.induced_rotation: Σⱼ wⱼ J_ω[:, j] q̇ⱼ over the joints that can rotate
    the hand along c, wⱼ = smoothstep((|c·ẑⱼ| − lean)/ε) (the same arithmetic)."""
    out = np.zeros(3)
    c0, c1, c2 = c[0], c[1], c[2]
    for j in range(J.shape[1]):
        a0, a1, a2 = J[0, j], J[1, j], J[2, j]
        nc = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        if nc == 0.0:
            continue
        x = min(max((abs(c0 * a0 + c1 * a1 + c2 * a2) / nc - lean) / epsilon, 0.0), 1.0)
        w = x * x * (3.0 - 2.0 * x) * v[j]
        out[0] += w * a0
        out[1] += w * a1
        out[2] += w * a2
    return out


@njit(cache=True, error_model="numpy")
def type2_target(
    c, held, turn_axis, has_turn, demand, turn_speed, max_step, target, d_perp, twist, has_twist
):
    """Direction (unit, W) a Type 2 singular direction c should take into ``target``;
    returns (alpha, has_d_perp) with alpha ∈ [0, 1] how much it turns and ``d_perp``
    the unit part of the demand ⟂ c (paper §4.1).

    Hold the held direction (c if none, |held| ≤ 0.5), sign-aligned with c; turn it
    towards the reachable direction ⟂ the demand ``demand`` (rad/s or m/s) — about
    ``turn_axis`` if given — gated by smoothsteps in |demand|/turn_speed − 1 and
    |c·demand|/(0.1|demand|) − 1, moving at most ``max_step`` rad per tick (slerp); in
    the nearer sense, or with ``has_twist`` and a twist that is not negligible, in the
    sense whose turning rotates the hand along c with the demand (laws.targets).
    """
    base = held.copy() if math.sqrt(held @ held) > 0.5 else c.copy()
    if base @ c < 0:
        base = -base
    target[:] = base
    nd = math.sqrt(demand @ demand)
    gate = smoothstep(nd / turn_speed - 1.0)
    if gate == 0.0:
        return 0.0, False
    alpha = gate * smoothstep(abs(c @ demand) / (0.1 * nd) - 1.0)
    if alpha == 0.0:
        return 0.0, False
    d = demand / nd
    turn = np.empty(3)
    if has_turn:
        turn[0] = turn_axis[1] * d[2] - turn_axis[2] * d[1]
        turn[1] = turn_axis[2] * d[0] - turn_axis[0] * d[2]
        turn[2] = turn_axis[0] * d[1] - turn_axis[1] * d[0]
    else:
        turn[:] = base - (base @ d) * d
    nt = math.sqrt(turn @ turn)
    if nt < 1e-6:
        return 0.0, False
    dp = d - (d @ c) * c
    ndp = math.sqrt(dp @ dp)
    has_dp = ndp > 1e-9
    if has_dp:
        d_perp[:] = dp / ndp
    turn /= nt
    helps = 0.0
    if has_twist and abs(twist @ turn) > TWIST_NEGLIGIBLE:
        helps = (twist @ turn) * (c @ demand)
    if helps < 0.0 or (helps == 0.0 and turn @ base < 0):
        turn = -turn
    goal = (1.0 - alpha) * base + alpha * turn
    goal /= math.sqrt(goal @ goal)
    angle = math.acos(min(max(base @ goal, -1.0), 1.0))
    if angle <= max_step:
        target[:] = goal
        return alpha, has_dp
    ortho = goal - (base @ goal) * base
    ortho /= math.sqrt(ortho @ ortho)
    target[:] = math.cos(max_step) * base + math.sin(max_step) * ortho
    return alpha, has_dp


@njit(cache=True, error_model="numpy")
def withheld_fraction(c, demand, turn_speed):
    """laws.targets.withheld_fraction: how much of the demand ⟂ c F* withholds while c
    turns (alpha's cos gate, a speed gate from turn_speed to WITHHELD_FULL_RATIO × it)."""
    nd = math.sqrt(demand @ demand)
    if nd <= turn_speed:
        return 0.0
    x = smoothstep((nd / turn_speed - 1.0) / (WITHHELD_FULL_RATIO - 1.0))
    return x * smoothstep(abs(c @ demand) / (0.1 * nd) - 1.0)


@njit(cache=True, error_model="numpy")
def turn_twist(c, Jc, J, o, twist):
    """laws.targets.turn_twist into ``twist`` (3): the hand's motion along c (rows o…o+2
    of J: 0 rotational, 3 translational) per radian the least null motion of J without
    its row along c turns c (numpy's SVD)."""
    m, n = J.shape[0], J.shape[1]
    M = np.empty((m, n))
    for j in range(n):
        r = c[0] * J[o, j] + c[1] * J[o + 1, j] + c[2] * J[o + 2, j]
        for a in range(m):
            M[a, j] = J[a, j] - c[a - o] * r if o <= a < o + 3 else J[a, j]
    U, S, Vt = np.empty((m, m)), np.empty(min(m, n)), np.empty((n, n))
    twist[:] = 0.0
    if not svd_full(M, U, S, Vt) or S[0] <= 0.0:
        return
    rank = 0
    for x in S:
        if x > NULL_RCOND * S[0]:
            rank += 1
    if rank == n:
        return
    D = np.zeros((3, n - rank))
    rho = np.zeros(n - rank)
    for j in range(n - rank):
        for i in range(n):
            nij = Vt[rank + j, i]
            for a in range(3):
                D[a, j] += Jc[a, i] * nij
                rho[j] += c[a] * J[o + a, i] * nij
    plane_pinv_rows(c, D, rho, twist)


@njit(cache=True, error_model="numpy")
def plane_pinv_rows(c, D, rho, out):
    """laws.targets.plane_pinv_rows into ``out``: ρ D⁺ in the plane ⟂ c."""
    a = np.zeros(3)
    a[np.argmin(np.abs(c))] = 1.0
    e1 = np.array([c[1] * a[2] - c[2] * a[1], c[2] * a[0] - c[0] * a[2], c[0] * a[1] - c[1] * a[0]])
    e1 /= math.sqrt(e1 @ e1)
    e2 = np.array(
        [c[1] * e1[2] - c[2] * e1[1], c[2] * e1[0] - c[0] * e1[2], c[0] * e1[1] - c[1] * e1[0]]
    )
    d1, d2 = e1 @ D, e2 @ D
    h11, h12, h22 = d1 @ d1, d1 @ d2, d2 @ d2
    w1, w2 = d1 @ rho, d2 @ rho
    tr = h11 + h22
    det = h11 * h22 - h12 * h12
    out[:] = 0.0
    if tr <= PLANE_TINY:  # nothing turns c (rounding)
        return
    if det > PLANE_RCOND * tr * tr:
        k1, k2 = (h22 * w1 - h12 * w2) / det, (h11 * w2 - h12 * w1) / det
    else:
        k1, k2 = (h11 * w1 + h12 * w2) / (tr * tr), (h12 * w1 + h22 * w2) / (tr * tr)
    out[:] = k1 * e1 + k2 * e2


@njit(cache=True, error_model="numpy")
def type1_rate_targets(axis, rotational, measure, grad_norm, reach, V_d, catchup, cfg, dt, t1):
    """Rate control of a Type 1 measure without a task map (paper §4.2), on the + side,
    into t1 = [1, s_d, ṡ_d, s̈_d]: demand = axis·(V_d + catchup) in the direction's
    block; toward reach (reach·demand > 0) leave at max_measure_rate·|∇s|·min(|demand|/
    0.05, 1); away, drive |s| to 0 in proportion; no demand: hold |s|."""
    o = 0 if rotational else 3
    demand = axis @ (V_d[o : o + 3] + catchup[o : o + 3])
    m = abs(measure)
    x = min(abs(demand) / 0.05, 1.0)
    t1[0] = 1.0
    if reach * demand > 0.0:
        rate = cfg[MAX_MEAS_RATE] * grad_norm * x
        t1[1], t1[2], t1[3] = m + rate * dt, rate, 0.0
    elif reach * demand < 0.0:
        t1[1], t1[2], t1[3] = (1.0 - x) * m, 0.0, 0.0
    else:
        t1[1], t1[2], t1[3] = m, 0.0, 0.0


@njit(cache=True, error_model="numpy")
def filtered_type1_target(previous, s_d, sd_d, sdd_d, side, a_max, kp, kd, dt):
    """laws.targets.filtered_type1_target: (s_f, ṡ_f, s̈_f), the mapped Type 1 target
    (s_d, ṡ_d, s̈_d) followed from ``previous`` (zeros: none yet) with the acceleration's
    rate bounded by TYPE1_FILTER_JERK·a_max·k_d, not crossing the lock from ``side``."""
    s_f, v_f, a_f = previous[0], previous[1], previous[2]
    if s_f == 0.0 and v_f == 0.0 and a_f == 0.0:
        return s_d, sd_d, sdd_d
    a = sdd_d + kd * (sd_d - v_f) + kp * (s_d - s_f)
    step = TYPE1_FILTER_JERK * a_max * kd * dt
    a = min(max(a, a_f - step), a_f + step)
    v = v_f + a * dt
    s = s_f + v_f * dt + 0.5 * a * dt * dt
    if side * s_f >= 0.0 and side * s < 0.0:
        s, v, a = 0.0, 0.0, side * max(side * a, 0.0)
    return s, v, a


@njit(cache=True, error_model="numpy")
def target_side(s_d, measure, posture):
    """laws.chang_khatib._target_side: ±1, the side of s_d (at 0, the measure's; at the
    lock, the posture's)."""
    if s_d != 0.0:
        return 1.0 if s_d > 0.0 else -1.0
    if measure != 0.0:
        return 1.0 if measure > 0.0 else -1.0
    return 1.0 if posture >= 0.0 else -1.0
