"""The held Type 2 directions of a tick without its torques, and the tick's joint-space
check (numba ``njit``).

:func:`held_without_torques` is the compiled counterpart of
``ChangKhatibLaw.held_without_torques``: outside every neighbourhood (no strategy weight
> 0) the held directions a tick returns follow from the singularities alone, so the
controller's periodic held-direction update need not compute the torques. It runs the
first part of :func:`drake_singular.kernels.chang_khatib.law` step for step (same calls,
same array layouts, so the same bits) and stops before the torques; where a weight is
> 0, or where the tick would hand over to the numpy law (a joint-space level acts), it
reports that the full tick is needed instead.

Layouts (float64, C order; packed by :mod:`.buffers`):

- ``ws`` (``buffers.ws_size``): per-call copies the kernels take in their compiled layouts:
  q (n_q), v (n), R_d (3×3, column-major), p_d (3), held (k×3), R_WE (3×3, column-major),
  p_WE (3);
- ``jc`` (``buffers.pack_joint_check``): the joint-space check's constants: [rate_binds,
  damping, len(limit_fraction), lo_edge (n), hi_edge (n), cat_gain (6), cat_max (2),
  kd_rows (6), eps (k), limit_fraction (0 or n)].
"""

import numpy as np
from numba import njit

from drake_singular.kernels.joint_space import needs_joint_levels
from drake_singular.kernels.layout import BLEND, KD_ORI, KD_POS, SF_DIR, SF_EPS, SF_MEAS
from drake_singular.kernels.targets import blend_weight, desired_task_acceleration, per_row
from drake_singular.kernels.tasks import strategy_tasks

#: puma_tick's ``mode`` bits.
HELD_ONLY = 1  # only the held directions (held_without_torques)
ANALYSED = 2  # sf/grad/djac hold this state's analysis already

#: Codes a puma_tick call returns (bits).
FINITE = 1  # the law's torque was finite
NEEDS_ORACLE = 2  # a joint-space level acts: the numpy law runs this tick
HELD_READY = 4  # held_without_torques wrote the held directions


@njit(cache=True, error_model="numpy")
def joint_check(jc, q, J, Jdotv, V_d, A_d, out, n, k):
    """Whether the tick in ``out`` needs the joint-space levels (``needs_oracle`` of
    laws.compiled: the Type 1 rate bound with a weight > 0, a joint in its limit
    buffer, or a command to scale to the velocity limits)."""
    o_me = 3 * n + 6
    if jc[0] != 0.0:
        for i in range(k):
            if out[o_me + 2 * k + i] > 0.0:
                return True
    nlf = int(jc[2])
    a = 3
    lo, hi = jc[a : a + n], jc[a + n : a + 2 * n]
    a += 2 * n
    cat_gain, cat_max, kd = jc[a : a + 6], jc[a + 6 : a + 8], jc[a + 8 : a + 14]
    a += 14
    eps, lf = jc[a : a + k], jc[a + k : a + k + nlf]
    e = out[3 * n : 3 * n + 6]
    dirs = out[o_me + 3 * k : o_me + 9 * k].reshape((k, 6))
    measures = out[o_me : o_me + k]
    return needs_joint_levels(
        q, lo, hi, J, Jdotv, V_d, A_d, e, cat_gain, cat_max, kd, dirs, measures, eps, lf, jc[1]
    )


@njit(cache=True, error_model="numpy")
def held_without_torques(J, Jdotv, R, p, q, v, R_d, p_d, V_d, A_d, held, sf, grad, djac, t1,
                         cfg, postures, jc, out):  # fmt: skip
    """The held directions of the tick into ``out`` (its layout; also the measures,
    directions, weights and task error) after the analysis is in sf/grad/djac/t1;
    returns HELD_READY, or 0 where the full tick is needed (a weight > 0, or
    :func:`joint_check`). Mirrors the start of kernels.chang_khatib.law."""
    n, k = v.shape[0], sf.shape[0]
    o_me = 3 * n + 6
    o_ac, o_w, o_d, o_h = o_me + k, o_me + 2 * k, o_me + 3 * k, o_me + 9 * k
    V = J @ v
    e = np.empty(6)
    Fstar = np.empty(6)
    catchup = np.empty(6)
    desired_task_acceleration(cfg, R_d, p_d, V_d, A_d, R, p, V, e, Fstar, catchup)
    weights = np.empty(k)
    for i in range(k):
        s, eps = sf[i, SF_MEAS], sf[i, SF_EPS]
        weights[i] = blend_weight(s, eps, cfg[BLEND])
        if weights[i] > 0.0:
            return 0
        out[o_me + i] = s
        out[o_ac + i] = 1.0 if abs(s) < eps else 0.0
        out[o_w + i] = weights[i]
        out[o_d + 6 * i : o_d + 6 * i + 6] = sf[i, SF_DIR : SF_DIR + 6]
    st_J = np.zeros((k, 3, n))
    st_x = np.zeros((k, 3))
    st_m = np.zeros(k, np.int64)
    new_held = np.zeros((k, 3))
    fade = np.zeros(6)
    Kd = per_row(cfg[KD_ORI], cfg[KD_POS])
    strategy_tasks(sf, grad, djac, t1, weights, v, V, V_d, A_d, Fstar, Kd, held, cfg,
                   postures, st_J, st_x, st_m, new_held, fade)  # fmt: skip
    for i in range(k):
        out[o_h + 3 * i : o_h + 3 * i + 3] = new_held[i]
    out[3 * n : 3 * n + 6] = e
    if joint_check(jc, q, J, Jdotv, V_d, A_d, out, n, k):
        return 0
    return HELD_READY
