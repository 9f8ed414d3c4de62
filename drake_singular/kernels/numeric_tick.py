"""The Chang–Khatib tick with the numeric singularity model (numba ``njit``).

:func:`numeric_tick` is what ``SingularityController`` computes with
``GenericSingularities`` and the numpy ``ChangKhatibLaw``: the model's closed-form
analysis from J and Ep (:func:`~drake_singular.kernels.numeric.numeric_analysis`), the
measures signed by their remembered sides (``sided_singularities``), each Type 2
direction held with its ``hold_jacobian``, the couplings read by the law
(:mod:`.coupled`), the posture task as the lowest level when the arm has one, then
:func:`~drake_singular.kernels.chang_khatib.law`. Returns :data:`FALLBACK` where the
analysis kernel does not apply (the caller runs the numpy model and law for the tick).
"""

import numpy as np
from numba import njit

from drake_singular.kernels.chang_khatib import law
from drake_singular.kernels.coupled import SF_HASHOLD, apply_sides, lost_rows, posture_acceleration
from drake_singular.kernels.joint_space import needs_joint_levels, speed_bound_binds
from drake_singular.kernels.layout import SF_MEAS
from drake_singular.kernels.numeric import numeric_analysis
from drake_singular.kernels.tick_check import joint_check_constants, split_poses

#: numeric_tick's return values
NOT_FINITE, FINITE, FALLBACK = 0, 1, 2
#: numeric_step's bit on top of them: a joint-space level acts (the numpy law runs the tick)
NEEDS_ORACLE = 4
#: ``pp`` (posture parameters): [on, k_p, k_d, max_speed]
PP_SIZE = 4


@njit(cache=True, error_model="numpy")
def numeric_tick(
    A,
    b,
    g,
    J,
    Jdotv,
    R,
    p,
    q,
    v,
    R_d,
    p_d,
    V_d,
    A_d,
    held,
    sides,
    q_nominal,
    rows,
    tpos,
    rpos,
    chain,
    nf,
    ni,
    pp,
    cfg,
    postures,
    excluded,
    limits,
    sf,
    grad,
    djac,
    hold,
    t1,
    new_sides,
    lost,
    out,
):
    """One tick (module docstring). Inputs as :func:`~.chang_khatib.law`'s plus q, the
    remembered sides (k×n), the nominal posture (n; read when pp[0] ≠ 0), the model's
    constants (rows, tpos, rpos, chain, nf, ni: :mod:`.numeric`) and the posture
    parameters ``pp``. Writes the unsigned analysis into sf/grad/djac/hold, the new sides,
    the lost rows (k×6, for the velocity-limit check) and ``out``."""
    status = numeric_analysis(J, p, v, rows, tpos, rpos, chain, nf, ni, sf, grad, djac, hold)
    if status != 0:
        return FALLBACK
    lost_rows(sf, lost)
    k = sf.shape[0]
    sfs = sf.copy()
    gs = grad.copy()
    apply_sides(sfs, gs, sides, new_sides)
    dj = djac.copy()
    for i in range(k):
        if sf[i, SF_HASHOLD] != 0.0:
            dj[i] = hold[i]
    t1[:, :] = 0.0
    if pp[0] != 0.0:
        bottom = posture_acceleration(q, v, q_nominal, pp[1], pp[2], pp[3])
        finite = law(A, b, g, J, Jdotv, R, p, v, R_d, p_d, V_d, A_d, held, sfs, gs, dj, t1,
                     cfg, postures, excluded, limits, out, bottom)  # fmt: skip
    else:
        finite = law(A, b, g, J, Jdotv, R, p, v, R_d, p_d, V_d, A_d, held, sfs, gs, dj, t1,
                     cfg, postures, excluded, limits, out)  # fmt: skip
    n = v.shape[0]
    o_me = 3 * n + 6
    for i in range(k):  # the outputs report the unsigned measures, as the numpy law
        out[o_me + i] = sf[i, SF_MEAS]
    return FINITE if finite else NOT_FINITE


@njit(cache=True, error_model="numpy")
def numeric_step(
    x,
    X_d,
    V_in,
    A_in,
    held_in,
    sides_in,
    q_nominal,
    A,
    b,
    g,
    J,
    Jdotv,
    X_WE,
    rows,
    tpos,
    rpos,
    chain,
    nf,
    ni,
    pp,
    cfg,
    postures,
    excluded,
    limits,
    jc,
    guard,
    check_dirs,
    check_meas,
    sf,
    grad,
    djac,
    hold,
    t1,
    new_sides,
    lost,
    out,
):
    """The controller's whole compiled tick with the numeric model, on Drake's arrays as
    they come (any layout): the state x = [q; v], the 4×4 poses X_d and X_WE (Ep), the
    held directions and remembered sides as flat vectors, the plant terms. Copies them
    into the layouts :func:`numeric_tick` is compiled for, runs it, then the checks of
    ``CompiledNumericLaw.needs_oracle`` (the speed guard, ``guard``; the joint-space
    levels, ``jc`` in :mod:`.tick_check`'s layout with εᵢ of the uncontrolled rows and
    then of the singularities, whose lost rows and measures fill check_dirs/check_meas
    after the uncontrolled rows). Returns numeric_tick's code, | :data:`NEEDS_ORACLE`
    where a check binds (never with :data:`FALLBACK`)."""
    n = limits.shape[0]
    k = sf.shape[0]
    q = x[:n].copy()
    v = x[n : 2 * n].copy()
    V_d = V_in.copy()
    A_d = A_in.copy()
    R_d = np.empty((3, 3)).T  # column-major, as Drake's matrices
    R = np.empty((3, 3)).T
    p_d = np.empty(3)
    p = np.empty(3)
    split_poses(X_d, X_WE, R_d, p_d, R, p)
    held = np.empty((k, 3))
    for i in range(k):
        for j in range(3):
            held[i, j] = held_in[3 * i + j]
    sides = np.empty((k, n))
    for i in range(k):
        for j in range(n):
            sides[i, j] = sides_in[n * i + j]
    code = numeric_tick(
        A, b, g, J, Jdotv, R, p, q, v, R_d, p_d, V_d, A_d, held, sides, q_nominal, rows, tpos,
        rpos, chain, nf, ni, pp, cfg, postures, excluded, limits, sf, grad, djac, hold, t1,
        new_sides, lost, out,
    )  # fmt: skip
    if code == FALLBACK:
        return code
    if speed_bound_binds(A, b, g, out[n : 2 * n], v, guard):
        return code | NEEDS_ORACLE
    ne = check_dirs.shape[0] - k
    o_me = 3 * n + 6
    for i in range(k):
        check_dirs[ne + i] = lost[i]
        check_meas[ne + i] = out[o_me + i]
    lo, hi, cat_gain, cat_max, kd, eps, lf = joint_check_constants(jc, n, ne + k)
    e = out[3 * n : 3 * n + 6]
    if needs_joint_levels(q, v, lo, hi, J, Jdotv, V_d, A_d, e, cat_gain, cat_max, kd,
                          check_dirs, check_meas, eps, lf, jc[1]):  # fmt: skip
        return code | NEEDS_ORACLE
    return code
