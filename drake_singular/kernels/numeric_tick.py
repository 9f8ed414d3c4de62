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

from numba import njit

from drake_singular.kernels.chang_khatib import law
from drake_singular.kernels.coupled import SF_HASHOLD, apply_sides, lost_rows, posture_acceleration
from drake_singular.kernels.layout import SF_MEAS
from drake_singular.kernels.numeric import numeric_analysis

#: numeric_tick's return values
NOT_FINITE, FINITE, FALLBACK = 0, 1, 2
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
