"""The strategy task of each singularity (numba ``njit``): Type 1 and Type 2 (paper §4).

Mirrors the loop over singularities in ``strategy.singularity_torques``: a Type 1
measure sᵢ becomes a task coordinate with a target (s_d, ṡ_d, s̈_d) from the model's
task map or from rate control; a Type 2 direction is held or turned, and the
along-direction part of F* is faded inside its neighbourhood.
"""

import math

import numpy as np
from numba import njit

from drake_singular.kernels.blend import _axis
from drake_singular.kernels.coupled import (
    has_coupling,
    lost_rate,
    rate_limited,
    type2_demand,
    type2_induced,
)
from drake_singular.kernels.layout import (
    DT,
    KD_DIR,
    KD_MEAS,
    KD_ORI,
    KP_DIR,
    KP_MEAS,
    KP_ORI,
    MAX_MEAS_ACCEL,
    MAX_MEAS_RATE,
    MAX_TURN_RATE,
    SF_BIAS,
    SF_EPS,
    SF_HASTURN,
    SF_KIND,
    SF_MEAS,
    SF_REACH,
    SF_TURN,
    SF_TYPE,
    TURN_ANG_SPEED,
    TURN_LIN_SPEED,
)
from drake_singular.kernels.targets import (
    filtered_type1_target,
    smoothstep,
    target_side,
    turn_twist,
    type1_rate_targets,
    type2_target,
    withheld_fraction,
)


@njit(cache=True, error_model="numpy")
def strategy_tasks(
    sf,
    grad,
    djac,
    t1,
    weights,
    J,
    v,
    V,
    V_d,
    A_d,
    Fstar,
    Kd,
    held,
    cfg,
    postures,
    st_J,
    st_x,
    st_m,
    new_held,
    fade,
):
    """Each singularity's strategy task (Type 1: sᵢ as a coordinate, 1 row; Type 2: its
    direction held or turned, 3 rows) into st_J/st_x/st_m, the held directions into
    new_held and the Type 2 fade of F* into ``fade`` (strategy.singularity_torques)."""
    k = sf.shape[0]
    dt = cfg[DT]
    catchup = (Fstar - A_d) / Kd + V - V_d  # F*'s error-driven twist, K_p e/K_d
    for i in range(k):
        c = _axis(sf, i)
        rot = sf[i, SF_KIND] == 0.0
        new_held[i] = 0.0
        st_m[i] = 0
        if weights[i] <= 0.0:
            if sf[i, SF_TYPE] != 1.0:  # Type 2, or 0: not classified
                new_held[i] = c
            continue
        s, eps = sf[i, SF_MEAS], sf[i, SF_EPS]
        if sf[i, SF_TYPE] == 1.0:
            gn = math.sqrt(grad[i] @ grad[i])
            tgt = t1[i].copy()
            mapped = tgt[0] != 0.0
            if not mapped:
                type1_rate_targets(c, rot, s, gn, sf[i, SF_REACH], V_d, catchup, cfg, dt, tgt)
            leaving = tgt[2] > 0.0 and abs(s) < 0.1 * eps
            if leaving or s == 0.0:
                sign = postures[i]
            else:
                sign = 1.0 if s > 0 else -1.0
            s_d, sd_d, sdd_d = sign * tgt[1], sign * tgt[2], sign * tgt[3]
            rate_max = cfg[MAX_MEAS_RATE] * gn
            sd_d = min(max(sd_d, -rate_max), rate_max)
            a_max = cfg[MAX_MEAS_ACCEL] * gn
            acc_max = a_max * min(1.0, abs(s_d) / (0.1 * eps))
            sdd_d = min(max(sdd_d, -acc_max), acc_max)
            if mapped:  # leaving at most √(2 a_max |s_d|); |s̈_d| ≤ √(a_max k_d |ṡ_d|)
                if sd_d * s_d > 0.0:
                    cap = math.sqrt(2.0 * a_max * abs(s_d))
                    sd_d = min(max(sd_d, -cap), cap)
                jcap = math.sqrt(a_max * cfg[KD_MEAS] * abs(sd_d))
                sdd_d = min(max(sdd_d, -jcap), jcap)
            if sd_d * s_d < 0.0:
                sd_d *= min(1.0, abs(s_d) / (0.1 * eps))
                rate = abs(tgt[2])  # the map's: the time the target has left to the lock
                if mapped and rate > 0.0:
                    ff = min(1.0, 0.5 * cfg[KD_MEAS] * abs(s_d) / rate)
                    sd_d, sdd_d = ff * sd_d, ff * sdd_d
            sd_d, sdd_d = rate_limited(grad[i], sd_d, sdd_d, cfg)
            if mapped:  # its filter's state (s_f, ṡ_f, s̈_f), in its held slot
                side = target_side(s_d, s, postures[i])
                s_d, sd_d, sdd_d = filtered_type1_target(
                    held[i], s_d, sd_d, sdd_d, side, a_max, cfg[KP_MEAS], cfg[KD_MEAS], dt
                )
                new_held[i, 0], new_held[i, 1], new_held[i, 2] = s_d, sd_d, sdd_d
            s_dot = grad[i] @ v
            st_J[i, 0] = grad[i]
            st_x[i, 0] = sdd_d + cfg[KD_MEAS] * (sd_d - s_dot) + cfg[KP_MEAS] * (s_d - s)
            st_x[i, 1] = sf[i, SF_BIAS]  # the row's J̇v, kept next to its ẍ
            st_m[i] = 1
            continue
        o = 0 if rot else 3
        turn_speed = cfg[TURN_ANG_SPEED] if rot else cfg[TURN_LIN_SPEED]
        target = np.empty(3)
        d_perp = np.zeros(3)
        demand = type2_demand(sf, i, V_d, o)
        turn_axis, has_turn = sf[i, SF_TURN : SF_TURN + 3], sf[i, SF_HASTURN] != 0.0
        max_step = cfg[MAX_TURN_RATE] * dt
        twist = np.zeros(3)
        alpha, has_dp = type2_target(
            c, held[i], turn_axis, has_turn, demand, turn_speed, max_step, target, d_perp,
            twist, False,
        )  # fmt: skip
        has_ind, induced = type2_induced(sf, i, J, v)
        # the target again, with the sense of its turn from its twist (alpha and d_perp
        # stay the command's; laws.chang_khatib._type2_task)
        retarget = has_ind or (not rot and not has_coupling(sf, i) and alpha > 0.0)
        goal, has_twist = demand, True
        if has_ind:  # for the induced rotation and, the command quiet, for the error left
            # along c, in the sense that rotates the hand with it
            quiet = 1.0 - smoothstep(math.sqrt(demand @ demand) / turn_speed - 1.0)
            goal = demand - induced + quiet * (c @ catchup[0:3]) * c
            has_twist = quiet > 0.0 and math.sqrt(goal @ goal) > turn_speed
            if has_twist:
                turn_twist(c, djac[i], J, 0, twist)
        elif retarget:  # a translational c turning for the command: the sense whose turn
            # moves the point along c with the demand
            turn_twist(c, djac[i], J, 3, twist)
        if retarget:
            scratch = np.zeros(3)
            type2_target(
                c, held[i], turn_axis, has_turn, goal, turn_speed, max_step, target, scratch,
                twist, has_twist,
            )  # fmt: skip
        new_held[i] = target
        err = target - (c @ target) * c
        Jc = djac[i]
        if has_ind:  # rotational, no coupling (a wrist): the orientation gains
            cdd = cfg[KP_ORI] * err - cfg[KD_ORI] * (Jc @ v)
        else:
            cdd = cfg[KP_DIR] * err - cfg[KD_DIR] * (Jc @ v)
        for r in range(3):
            st_J[i, r] = Jc[r]
            st_x[i, r] = cdd[r]
        st_m[i] = 3
        damp = -Kd[o] * V[o : o + 3]
        withheld = withheld_fraction(c, demand, turn_speed) if alpha > 0.0 else 0.0
        wk = weights[i] * withheld if rot else 0.0
        for which in range(2):
            amount = weights[i] if which == 0 else wk
            if amount == 0.0 or (which == 1 and not has_dp):
                continue
            ax = c if which == 0 else d_perp
            if which == 0 and has_coupling(sf, i):
                along = lost_rate(sf, i, Fstar + Kd * V)
            else:
                along = (Fstar[o : o + 3] - damp) @ ax
            fade[o : o + 3] -= amount * along * ax
