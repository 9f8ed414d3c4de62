"""The law's branches for the numeric model's extra singularity fields (numba ``njit``).

The numeric model (:mod:`.numeric`) reports, besides the columns of :mod:`.layout`, a
rotational direction's ``coupling`` (the lost coordinate is u·ω + k·v) and a Type 2
direction's ``hold_jacobian``; the controller's velocity limits also bound a Type 1
measure's rate. These mirror the numpy law's branches for them
(:func:`drake_singular.laws.targets.lost_rate`, ``lost_row``, ``_type2_task``,
``_fade_type2``, ``_type1_target``'s ``measure_rate_scale``, ``sided_singularities`` and
``posture_acceleration``):

- ``sf`` may have more columns than ``layout.SF_COLS``: :data:`SF_HASCOUP` / :data:`SF_COUP`
  (the coupling, W, 1/m) and :data:`SF_HASHOLD` (the hold_jacobian is in the caller's
  ``djac``); an sf of ``SF_COLS`` columns (the analytic PUMA model) has neither;
- ``cfg`` may have more entries than ``layout.CFG_SIZE``: the joints' velocity limits
  (rad/s) and the fraction beyond which the Type 1 rates are scaled; absent: no bound.
"""

import math

import numpy as np
from numba import njit

from drake_singular.kernels.layout import (
    CFG_SIZE,
    SF_BIAS,
    SF_COLS,
    SF_DIR,
    SF_EPS,
    SF_KIND,
    SF_MEAS,
)
from drake_singular.kernels.targets import induced_rotation

SF_HASCOUP = SF_COLS  # 1 if SF_COUP holds a coupling
SF_COUP = SF_COLS + 1  # 3 columns: coupling k (W, 1/m for a rotational direction)
SF_HASHOLD = SF_COLS + 4  # 1 if the direction has a hold_jacobian (Type 2)
NUM_SF_COLS = SF_COLS + 5
CFG_RATE_LIMITS = CFG_SIZE  # n + 1 entries, if present: the limits (rad/s), fraction


@njit(cache=True, error_model="numpy")
def has_coupling(sf, i):
    """Whether singularity i carries a coupling (numeric model, rotational, task with
    translational rows)."""
    return sf.shape[1] > SF_HASCOUP and sf[i, SF_HASCOUP] != 0.0


@njit(cache=True, error_model="numpy")
def lost_rate(sf, i, x):
    """laws.targets.lost_rate: axis · x[own block] + coupling · x[other block]."""
    rot = sf[i, SF_KIND] == 0.0
    o, other = (0, 3) if rot else (3, 0)
    axis = sf[i, SF_DIR + o : SF_DIR + o + 3].copy()
    rate = np.dot(axis, x[o : o + 3].copy())
    if has_coupling(sf, i):
        rate += np.dot(sf[i, SF_COUP : SF_COUP + 3].copy(), x[other : other + 3].copy())
    return rate


@njit(cache=True, error_model="numpy")
def type2_demand(sf, i, V_d, o):
    """The demand a Type 2 direction turns for (laws.chang_khatib._type2_task): the
    commanded twist's block, its component along c replaced by the lost rate when the
    direction has a coupling."""
    demand = V_d[o : o + 3].copy()
    if has_coupling(sf, i):
        c = sf[i, SF_DIR + o : SF_DIR + o + 3].copy()
        demand = demand + (lost_rate(sf, i, V_d) - np.dot(c, demand)) * c
    return demand


@njit(cache=True, error_model="numpy")
def type2_induced(sf, i, J, v):
    """(has, rotation): a rotational Type 2 direction without a coupling turns also for
    the rotation the joints that can rotate the hand along c give it
    (laws.chang_khatib._type2_task; kernels.targets.induced_rotation)."""
    if sf[i, SF_KIND] != 0.0 or has_coupling(sf, i):
        return False, np.zeros(3)
    c = sf[i, SF_DIR : SF_DIR + 3].copy()
    return True, induced_rotation(c, J, v, abs(sf[i, SF_MEAS]), sf[i, SF_EPS])


@njit(cache=True, error_model="numpy")
def rate_limited(gradient, sd_d, sdd_d, cfg):
    """(ṡ_d, s̈_d) scaled by laws.joint_space.measure_rate_scale when ``cfg`` carries the
    velocity limits and their fraction (k ṡ_d, k² s̈_d, k ≤ 1), else unchanged."""
    n = gradient.shape[0]
    if cfg.shape[0] < CFG_RATE_LIMITS + n + 1:
        return sd_d, sdd_d
    g = np.ascontiguousarray(gradient)
    g2 = np.dot(g, g)
    if not g2 > 0.0:
        return sd_d, sdd_d
    ratio = -np.inf
    for j in range(n):
        ratio = max(ratio, (abs(sd_d) * abs(g[j]) / g2) / cfg[CFG_RATE_LIMITS + j])
    knee = cfg[CFG_RATE_LIMITS + n]
    if ratio > knee:
        # laws.joint_space.soft_ratio towards the guard speeds, (1 + fraction)/2
        ceiling = 0.5 * (1.0 + knee)
        w = ceiling - knee
        k = (ceiling - w * w / (ratio - knee + w)) / ratio
        return k * sd_d, k * k * sdd_d
    return sd_d, sdd_d


@njit(cache=True, error_model="numpy")
def apply_sides(sf, grad, sides, new_sides):
    """laws.chang_khatib.sided_singularities in place on sf/grad: a measure whose gradient
    points against its remembered side (k×n, zeros: unknown) gets σ, ∇σ and vᵀ∇²σ v
    negated; the new sides (sign·∇σ/|∇σ|) into new_sides."""
    for i in range(sf.shape[0]):
        g = np.ascontiguousarray(grad[i])
        gn = math.sqrt(np.dot(g, g))
        if gn == 0.0:
            new_sides[i] = sides[i]
            continue
        sign = -1.0 if np.dot(g, np.ascontiguousarray(sides[i])) < 0.0 else 1.0
        new_sides[i] = sign * g / gn
        if sign < 0.0:
            sf[i, SF_MEAS] = -sf[i, SF_MEAS]
            sf[i, SF_BIAS] = -sf[i, SF_BIAS]
            grad[i] = -g


@njit(cache=True, error_model="numpy")
def lost_rows(sf, out):
    """laws.targets.lost_row of each singularity into out (k×6): the direction, or with a
    coupling unit([axis; coupling]) in its blocks' order."""
    for i in range(sf.shape[0]):
        out[i] = sf[i, SF_DIR : SF_DIR + 6]
        if has_coupling(sf, i):
            rot = sf[i, SF_KIND] == 0.0
            o, other = (0, 3) if rot else (3, 0)
            row = np.zeros(6)
            row[o : o + 3] = sf[i, SF_DIR + o : SF_DIR + o + 3]
            row[other : other + 3] = sf[i, SF_COUP : SF_COUP + 3]
            out[i] = row / math.sqrt(np.dot(row, row))


@njit(cache=True, error_model="numpy")
def posture_acceleration(q, v, q_nominal, kp, kd, max_speed):
    """laws.joint_space.posture_acceleration: k_d(sat(k_p/k_d (q_nom − q)) − q̇) (rad/s²)."""
    catchup = (kp / kd) * (q_nominal - q)
    nrm = math.sqrt(np.dot(catchup, catchup))
    if nrm > max_speed:
        catchup *= max_speed / nrm
    return kd * (catchup - v)
