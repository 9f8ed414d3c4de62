"""The compiled tick's joint-space check and the bits of its ``mode`` and return code
(numba ``njit``).

:func:`joint_check` tells whether a tick needs the joint-space levels the kernels do not
compute (then the controller runs the numpy law for that tick).

Layouts (float64, C order; packed by :mod:`.buffers`):

- ``ws`` (``buffers.ws_size``): per-call copies the kernels take in their compiled layouts:
  q (n_q), v (n), R_d (3×3, column-major), p_d (3), held (k×3), R_WE (3×3, column-major),
  p_WE (3);
- ``jc`` (``buffers.pack_joint_check``): the joint-space check's constants: [rate_binds,
  damping, len(limit_fraction), lo_edge (n), hi_edge (n), cat_gain (6), cat_max (2),
  kd_rows (6), eps (k), limit_fraction (0 or n)].
"""

from numba import njit

from drake_singular.kernels.joint_space import needs_joint_levels

#: puma_tick's ``mode`` bit.
ANALYSED = 2  # sf/grad/djac hold this state's analysis already

#: Codes a puma_tick call returns (bits).
FINITE = 1  # the law's torque was finite
NEEDS_ORACLE = 2  # a joint-space level acts: the numpy law runs this tick


@njit(cache=True, error_model="numpy")
def joint_check_constants(jc, n, m):
    """Views of ``jc`` (module docstring) for n joints and m directions: (lo_edge, hi_edge,
    cat_gain, cat_max, kd_rows, eps, limit_fraction)."""
    nlf = int(jc[2])
    a = 3
    lo, hi = jc[a : a + n], jc[a + n : a + 2 * n]
    a += 2 * n
    cat_gain, cat_max, kd = jc[a : a + 6], jc[a + 6 : a + 8], jc[a + 8 : a + 14]
    a += 14
    return lo, hi, cat_gain, cat_max, kd, jc[a : a + m], jc[a + m : a + m + nlf]


@njit(cache=True, error_model="numpy")
def split_poses(X_d, X_WE, R_d, p_d, R, p):
    """The rotations and translations of the 4×4 poses X_d and X_WE into R_d, p_d, R, p."""
    for i in range(3):
        p_d[i] = X_d[i, 3]
        p[i] = X_WE[i, 3]
        for j in range(3):
            R_d[i, j] = X_d[i, j]
            R[i, j] = X_WE[i, j]


@njit(cache=True, error_model="numpy")
def joint_check(jc, q, v, J, Jdotv, V_d, A_d, out, n, k):
    """Whether the tick in ``out`` needs the joint-space levels (``needs_oracle`` of
    laws.compiled: the Type 1 rate bound with a weight > 0, a joint in its limit
    buffer, or a command to scale to the velocity limits; the speed guard is the
    kernels' own)."""
    o_me = 3 * n + 6
    if jc[0] != 0.0:
        for i in range(k):
            if out[o_me + 2 * k + i] > 0.0:
                return True
    lo, hi, cat_gain, cat_max, kd, eps, lf = joint_check_constants(jc, n, k)
    e = out[3 * n : 3 * n + 6]
    dirs = out[o_me + 3 * k : o_me + 9 * k].reshape((k, 6))
    measures = out[o_me : o_me + k]
    return needs_joint_levels(
        q, v, lo, hi, J, Jdotv, V_d, A_d, e, cat_gain, cat_max, kd, dirs, measures, eps, lf, jc[1]
    )  # fmt: skip
