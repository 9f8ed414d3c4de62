"""The whole control tick of Chang & Khatib (1995) in compiled code (numba ``njit``).

:func:`law` is :func:`drake_singular.laws.chang_khatib.singularity_torques` on arrays: pose
error and velocity-saturated F*, the Type 1 / Type 2 strategy tasks and the fade of F*,
the singular-frame reduction, the multilinear blend over the subsets of singularities
with wᵢ > 0, the prioritized dynamically consistent hierarchy (or plain OSC outside
every neighbourhood), gravity, the never-NaN fallback g − kd_null·A v and clipping.
:func:`puma_tick` runs the analytic PUMA analysis first, from the same plant terms.

Array layouts: :mod:`drake_singular.kernels.layout`. Torques in N·m (N for prismatic
joints), generalized-velocity order; everything else SI, in W.
"""

import numpy as np
from numba import njit

from drake_singular.kernels.blend import blended_torques
from drake_singular.kernels.joint_space import speed_bound_binds
from drake_singular.kernels.layout import (
    BLEND,
    KD_NULL,
    KD_ORI,
    KD_POS,
    SF_DIR,
    SF_EPS,
    SF_MEAS,
    SF_TYPE,
)
from drake_singular.kernels.linalg import mass_matrix_inverse
from drake_singular.kernels.opspace import osc_torques
from drake_singular.kernels.puma560 import elbow_reach, elbow_targets, puma_analysis
from drake_singular.kernels.targets import blend_weight, desired_task_acceleration, per_row
from drake_singular.kernels.tasks import strategy_tasks
from drake_singular.kernels.tick_check import (
    ANALYSED,
    FINITE,
    NEEDS_ORACLE,
    joint_check,
    split_poses,
)


@njit(cache=True, error_model="numpy")
def law(
    A,
    b,
    g,
    J,
    Jdotv,
    R,
    p,
    v,
    R_d,
    p_d,
    V_d,
    A_d,
    held,
    sf,
    grad,
    djac,
    t1,
    cfg,
    postures,
    excluded,
    limits,
    out,
    bottom=None,
):
    """One tick of the strategy from the plant terms and the model's singularities.

    Inputs: A (n×n), b = C v, g = −τ_g (n), J (6×n, [ω; v] of Ep in W), J̇v (6), the
    pose (R, p) of Ep, v (n), the desired pose (R_d, p_d), twist V_d and acceleration
    A_d, held (k×3), the singularities (sf, grad, djac), Type 1 targets t1 (k×4, row
    [0, …] = none: rate control), gains ``cfg``, postures (k, ±1), excluded task rows,
    |τ| limits (n). Writes ``out`` (layout.out_offsets) and returns whether the law's
    torque was finite (else it is g − kd_null·A v; a non-finite entry of that is 0).
    ``bottom``: the lowest level's joint accelerations (n, rad/s², the posture task of
    ``kernels.coupled.posture_acceleration``); None: joint damping −kd_null·v.
    """
    n, k = v.shape[0], sf.shape[0]
    o_me = 3 * n + 6  # measures, then active, weights, directions (6k), held (3k)
    o_ac, o_w, o_d, o_h = o_me + k, o_me + 2 * k, o_me + 3 * k, o_me + 9 * k
    V = J @ v
    e = np.empty(6)
    Fstar = np.empty(6)
    catchup = np.empty(6)
    weights = np.empty(k)
    for i in range(k):
        s, eps = sf[i, SF_MEAS], sf[i, SF_EPS]
        weights[i] = blend_weight(s, eps, cfg[BLEND])
        out[o_me + i] = s
        out[o_ac + i] = 1.0 if abs(s) < eps else 0.0
        out[o_w + i] = weights[i]
        out[o_d + 6 * i : o_d + 6 * i + 6] = sf[i, SF_DIR : SF_DIR + 6]
    desired_task_acceleration(cfg, R_d, p_d, V_d, A_d, R, p, V, e, Fstar, catchup, sf, weights)
    st_J = np.zeros((k, 3, n))
    st_x = np.zeros((k, 3))
    st_m = np.zeros(k, np.int64)
    new_held = np.zeros((k, 3))
    fade = np.zeros(6)
    Kd = per_row(cfg[KD_ORI], cfg[KD_POS])
    strategy_tasks(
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
    )
    for i in range(k):
        out[o_h + 3 * i : o_h + 3 * i + 3] = new_held[i]
    Fstar = Fstar + fade
    tau = np.empty(n)
    any_cand = False
    for i in range(k):
        any_cand = any_cand or weights[i] > 0.0
    done = False
    if not any_cand and excluded.shape[0] == 0 and n == 6:
        done = osc_torques(A, b, J, Fstar, Jdotv, tau)
    if not done:
        Ainv = np.empty((n, n))  # one factorization for every subset
        mass_matrix_inverse(A, Ainv)
        vb, kdb = v, cfg[KD_NULL]  # the bottom level's target is −kdb·vb
        if bottom is not None:
            vb, kdb = bottom, -1.0  # −(−1)·bottom = bottom, exactly
        blended_torques(
            Ainv, b, J, Jdotv, Fstar, vb, sf, weights, st_J, st_x, st_m, excluded, kdb, tau
        )
    return finish(tau, g, A, v, cfg[KD_NULL], limits, e, out)


@njit(cache=True, error_model="numpy")
def finish(tau, g, A, v, kd_null, limits, e, out):
    """τ + g, the never-NaN fallback g − kd_null·A v (non-finite entries of that → 0),
    clipping to ±limits; writes τ, τ unclipped, clipped flags, task error, finite."""
    n = v.shape[0]
    finite = True
    for i in range(n):
        tau[i] += g[i]
        finite = finite and np.isfinite(tau[i])
    if not finite:
        tau[:] = g - kd_null * (A @ v)
        for i in range(n):
            if not np.isfinite(tau[i]):
                tau[i] = 0.0
    for i in range(n):
        out[n + i] = tau[i]
        lim = limits[i]
        out[2 * n + i] = 1.0 if abs(tau[i]) > lim else 0.0
        out[i] = min(max(tau[i], -lim), lim)
    out[3 * n : 3 * n + 6] = e
    out[out.shape[0] - 1] = 1.0 if finite else 0.0
    return finite


@njit(cache=True, error_model="numpy")
def puma_tick(x, X_d, V_d, A_d, held_in, A, b, g, J, Jdotv, X_WE, pc, idx, cfg, postures,
              excluded, limits, jc, guard, ws, sf, grad, djac, t1, out, mode):  # fmt: skip
    """One controller tick with the analytic PUMA model, from the controller's arrays as
    Drake gives them: the state x = [q; v], the desired pose X_d and the pose X_WE of Ep
    (4×4), V_d, A_d, the held directions (3k, flat), the plant terms A, b = C v,
    g = −τ_g, J, J̇v; constants pc, idx, cfg, postures, excluded, limits, ``jc``
    (kernels.buffers.pack_joint_check) and ``guard`` (the speed guard's [k_d, guard
    speeds], empty: off; :func:`~.joint_space.speed_bound_binds`); scratch ``ws``
    (kernels.buffers.ws_size), sf, grad, djac, t1; outputs into ``out``.

    Runs the analysis (:func:`~drake_singular.kernels.puma560.puma_analysis`) from J and
    X_WE into sf/grad/djac (unless ``mode`` has ANALYSED: they hold it for this state
    already), the elbow's Type 1 target from the desired wrist-centre motion, then
    :func:`law`, the joint-space check and the speed guard's (returns FINITE | NEEDS_ORACLE bits of
    kernels.tick_check)."""
    n, k = grad.shape[1], sf.shape[0]
    nq = x.shape[0] - n
    q, v = ws[0:nq], ws[nq : nq + n]
    a = nq + n
    R_d = ws[a : a + 9].reshape((3, 3)).T  # column-major, as Drake's matrices
    p_d = ws[a + 9 : a + 12]
    held = ws[a + 12 : a + 12 + 3 * k].reshape((k, 3))
    a += 12 + 3 * k
    R = ws[a : a + 9].reshape((3, 3)).T
    p = ws[a + 9 : a + 12]
    q[:] = x[0:nq]
    v[:] = x[nq : nq + n]
    split_poses(X_d, X_WE, R_d, p_d, R, p)
    for i in range(k):
        for j in range(3):
            held[i, j] = held_in[3 * i + j]
    if not mode & ANALYSED:
        puma_analysis(pc, idx, J, R, p, q, v, sf, grad, djac)
    t1[:, :] = 0.0
    elbow_targets(pc, p_d, V_d[3:6].copy(), A_d[3:6].copy(), t1[0])
    # A desired point beyond full reach: the law tracks the reach sphere's nearest point
    # (laws.targets.reach_tracked), blended by the elbow's weight
    p_t, V_t, A_t = p_d, V_d, A_d
    w0 = blend_weight(sf[0, SF_MEAS], sf[0, SF_EPS], cfg[BLEND])
    tracked = False
    if w0 > 0.0 and sf[0, SF_TYPE] == 1.0:  # inside the elbow's neighbourhood only
        reach = np.empty(7)
        tracked = elbow_reach(pc, p_d, reach)
        if tracked:
            p_t = p_d + w0 * (reach[0:3] - p_d)
            f = w0 * (1.0 - reach[6])
            n_r = reach[3:6].copy()
            V_t, A_t = V_d.copy(), A_d.copy()
            for X in (V_t, A_t):
                t = X[3:6] - (n_r @ X[3:6]) * n_r
                X[3:6] -= f * t
    finite = law(A, b, g, J, Jdotv, R, p, v, R_d, p_t, V_t, A_t, held, sf, grad, djac, t1, cfg,
                 postures, excluded, limits, out)  # fmt: skip
    code = FINITE if finite else 0
    if joint_check(jc, q, v, J, Jdotv, V_t, A_t, out, n, k):
        code |= NEEDS_ORACLE
    elif speed_bound_binds(A, b, g, out[n : 2 * n], v, guard):
        code |= NEEDS_ORACLE
    if tracked:  # the error reported is the desired point's
        out[3 * n + 3 : 3 * n + 6] = p_d - p
    return code
