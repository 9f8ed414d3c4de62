"""The targets of the singular strategy (Chang & Khatib 1995, §4): the hand-over weight,
the Type 1 measure targets without a closed-form map, and the Type 2 direction target."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from drake_singular.kernels.layout import (
    NULL_RCOND,
    PLANE_RCOND,
    PLANE_TINY,
    TWIST_NEGLIGIBLE,
    TYPE1_FILTER_JERK,
    WITHHELD_FULL_RATIO,
)
from drake_singular.singularities import ROTATIONAL, Singularity


def lost_rate(s: Singularity, x: np.ndarray) -> float:
    """The rate of the coordinate singularity ``s`` loses in the twist-like 6-vector x
    ``[ω; v]`` (a velocity, an acceleration, F*): ``axis · x[own block]``, plus
    ``coupling · x[other block]`` when the model gives a coupling (the lost combination
    of an offset-wrist arm's rotational direction, see
    :attr:`~drake_singular.singularities.Singularity.coupling`)."""
    own, other = (slice(0, 3), slice(3, 6)) if s.kind == ROTATIONAL else (slice(3, 6), slice(0, 3))
    rate = float(s.axis @ x[own])
    if s.coupling is not None:
        rate += float(s.coupling @ x[other])
    return rate


def lost_row(s: Singularity) -> np.ndarray:
    """The unit 6-vector ℓ (``[ω; v]`` order) with ``lost_rate(s, x) ∝ ℓ · x``: the
    singularity's ``direction``, or with a coupling the normalized [axis; coupling] in its
    blocks' order (the row of the task the arm loses)."""
    if s.coupling is None:
        return s.direction
    row = np.zeros(6)
    own, other = (slice(0, 3), slice(3, 6)) if s.kind == ROTATIONAL else (slice(3, 6), slice(0, 3))
    row[own] = s.axis
    row[other] = s.coupling
    return row / float(np.linalg.norm(row))


def reach_tracked(
    p_d: np.ndarray,
    V_d: np.ndarray,
    A_d: np.ndarray,
    reach: tuple[np.ndarray, np.ndarray, float],
    weight: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(p, V, A): the desired position, twist and acceleration moved by ``weight`` w (the
    Type 1 singularity's hand-over) towards the reachable point's, ``reach`` = (p*, n, k)
    (:meth:`~drake_singular.singularities.base.SingularityModel.type1_reach`): p + w(p* − p),
    and the translational blocks' parts ⟂ n scaled by 1 − w(1 − k).

    k = r/D is exact for the velocity of the reachable point ⟂ n. For its acceleration
    ⟂ n it is first order: the exact one has also −2k ṅ (n·ṗ_d) of a point moving along n,
    which is not 0 where p_d crosses the sphere (k = 1) and stepped the torque there
    (3.5 → 9.1 % in an over-reach). Along n (the lost direction) nothing changes."""
    p_s, n, k = reach
    f = weight * (1.0 - k)
    V, A = np.array(V_d, dtype=float), np.array(A_d, dtype=float)
    for X in (V, A):
        t = X[3:] - float(n @ X[3:]) * n
        X[3:] -= f * t
    p = np.asarray(p_d, dtype=float)
    return p + weight * (p_s - p), V, A


def blend_weight(measure: float, epsilon: float, beta: float) -> float:
    """0 for |s| ≥ ε, 1 for |s| ≤ βε, C¹ smoothstep between."""
    x = (epsilon - abs(measure)) / ((1.0 - beta) * epsilon)
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    return x * x * (3.0 - 2.0 * x)


def induced_rotation(
    c: np.ndarray, J_w: np.ndarray, v: np.ndarray, lean: float, epsilon: float
) -> np.ndarray:
    """The hand's rotation (rad/s, W) by the joints that can rotate it along the
    rotational lost direction ``c``: Σⱼ wⱼ J_ω[:, j] q̇ⱼ with
    wⱼ = smoothstep((|c·ẑⱼ| − ``lean``)/``epsilon``) (ẑⱼ the unit column; 0 for a zero
    column): 0 for an axis leaning out of the plane ⟂ c by no more than ``lean`` (the
    singularity's |measure|), 1 from ``epsilon`` (its ε) beyond.

    At a wrist lock the wrist's own axes are ⟂ c; off it they lean out of that plane by
    the measure (|c·ẑ₆| = |sin q₅| on the PUMA, whose measure is sin q₅): they cannot
    rotate the hand along c by more than the lock's distance. The others (the arm's) can,
    and the rotation they give the hand is what the wrist must take back. Its part along
    c the wrist can take back only after turning c away from it, so it belongs in the
    Type 2 demand with the commanded twist (Chang & Khatib §4.1: turn first, then move).
    """
    out = [0.0, 0.0, 0.0]
    c0, c1, c2 = float(c[0]), float(c[1]), float(c[2])
    for j in range(J_w.shape[1]):
        a0, a1, a2 = float(J_w[0, j]), float(J_w[1, j]), float(J_w[2, j])
        nc = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        if nc == 0.0:
            continue
        x = min(max((abs(c0 * a0 + c1 * a1 + c2 * a2) / nc - lean) / epsilon, 0.0), 1.0)
        w = x * x * (3.0 - 2.0 * x) * float(v[j])
        out[0] += w * a0
        out[1] += w * a1
        out[2] += w * a2
    return np.array(out)


def turn_twist(c: np.ndarray, Jc: np.ndarray, J: np.ndarray, offset: int = 0) -> np.ndarray:
    """k (3, ⟂ c): how the hand moves along a lost direction ``c`` when the reduced task's
    null motions turn c: turning c by a small δc ⟂ c with the least such motion moves the
    hand along c by k·δc (rad/rad for a rotational c, ``offset`` 0; m/rad for a
    translational one, ``offset`` 3: its rows of ``J``).

    The null motions N are those of ``J`` (6×n, ``[ω; v]`` rows) with its row along c
    removed (the right singular vectors beyond its rank, numpy's SVD); D = ``Jc`` N is
    how they turn c and ρ = c·J_c N (J_c the 3 rows of c's block) how they move the hand
    along c, so k = ρ D⁺, with D⁺ taken in the plane ⟂ c (:func:`plane_pinv_rows`). At the
    wrist's lock ρ = 0 for its own counter-rotation (it moves nothing); at a distance σ
    from it that counter-rotation rotates the hand along c by about σ per radian c turns,
    in a sense that depends on which way c turns. At the PUMA's overhead lock with its
    shoulder offset, the base joint turning the arm plane moves the wrist centre along c
    by about the measure per radian, outwards for one sense. Zero where nothing turns c."""
    rows = slice(offset, offset + 3)
    M = np.array(J, dtype=float)
    M[rows] -= np.outer(c, c @ M[rows])
    _, sv, Vt = np.linalg.svd(M)
    rank = int(np.sum(sv > NULL_RCOND * sv[0])) if sv[0] > 0.0 else 0
    N = Vt[rank:].T
    if N.shape[1] == 0:
        return np.zeros(3)
    return plane_pinv_rows(c, Jc @ N, c @ (J[rows] @ N))


def plane_pinv_rows(c: np.ndarray, D: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """ρ D⁺ (3) for D (3×m) whose columns are ⟂ the unit ``c``: in the orthonormal pair
    e₁, e₂ ⟂ c, with D₂ = [e₁ e₂]ᵀ D and H = D₂ D₂ᵀ (2×2), ρ D⁺ = [e₁ e₂] H⁺ D₂ ρ; H⁺
    is H⁻¹, or H/tr(H)² where H has rank one (det H ≤ ``PLANE_RCOND``·tr(H)²), or 0."""
    a = np.zeros(3)
    a[int(np.argmin(np.abs(c)))] = 1.0
    e1 = np.cross(c, a)
    e1 = e1 / math.sqrt(float(e1 @ e1))
    e2 = np.cross(c, e1)
    d1, d2 = e1 @ D, e2 @ D
    h11, h12, h22 = float(d1 @ d1), float(d1 @ d2), float(d2 @ d2)
    w1, w2 = float(d1 @ rho), float(d2 @ rho)
    tr = h11 + h22
    det = h11 * h22 - h12 * h12
    if tr <= PLANE_TINY:  # nothing turns c (rounding)
        return np.zeros(3)
    if det > PLANE_RCOND * tr * tr:
        k1, k2 = (h22 * w1 - h12 * w2) / det, (h11 * w2 - h12 * w1) / det
    else:
        k1, k2 = (h11 * w1 + h12 * w2) / (tr * tr), (h12 * w1 + h22 * w2) / (tr * tr)
    return k1 * e1 + k2 * e2


def type2_target(
    s: Singularity,
    held: np.ndarray,
    demand: np.ndarray,
    turn_speed: float,
    max_step: float,
    twist: np.ndarray | None = None,
) -> tuple[np.ndarray, float, np.ndarray | None]:
    """(target, alpha, d_perp): the direction the Type 2 singular direction should
    take (unit, W), how much it is turning (0…1), and the unit part of the demanded
    motion orthogonal to it (or None).

    Hold the direction it had on entering the neighbourhood; when the demanded
    motion ``demand`` (rad/s or m/s) has a component along it, turn it orthogonal to
    that motion first (paper §4.1). The switch between holding and turning is a
    smoothstep in |c·demand| / ``turn_speed``, and the target moves from the held
    direction by at most ``max_step`` (rad) per tick, so it never jumps. Of the two
    senses of turn, the nearer one; with a ``twist`` (:func:`turn_twist`) that is not
    negligible, the one whose turning rotates the hand along c with the demand.
    """
    c = s.axis
    base = held if np.linalg.norm(held) > 0.5 else c
    if base @ c < 0:
        base = -base
    nd = float(np.linalg.norm(demand))
    # Turn while the demanded motion is significant (|demand| ≳ turn_speed) and has a
    # component along c (|cos| ≳ 0.1); both gates are smoothsteps, so no jumps.
    x = min(max(nd / turn_speed - 1.0, 0.0), 1.0)
    gate = x * x * (3.0 - 2.0 * x)
    if gate == 0.0:
        return base, 0.0, None
    y = min(max(abs(float(c @ demand)) / (0.1 * nd) - 1.0, 0.0), 1.0)
    alpha = gate * y * y * (3.0 - 2.0 * y)
    if alpha == 0.0:
        return base, 0.0, None
    d = demand / np.linalg.norm(demand)
    if s.turn_axis is not None:
        # Null-space motion turns c about turn_axis: aim for the reachable direction ⟂ d.
        turn = np.cross(s.turn_axis, d)
    else:
        turn = base - (base @ d) * d
    nt = float(np.linalg.norm(turn))
    if nt < 1e-6:
        return base, 0.0, None
    d_perp = d - (d @ c) * c
    d_perp = d_perp / np.linalg.norm(d_perp) if np.linalg.norm(d_perp) > 1e-9 else None
    turn /= nt
    helps = 0.0
    if twist is not None and abs(float(twist @ turn)) > TWIST_NEGLIGIBLE:
        helps = float(twist @ turn) * float(c @ demand)
    if helps < 0.0 or (helps == 0.0 and turn @ base < 0):
        turn = -turn
    goal = (1.0 - alpha) * base + alpha * turn
    goal /= np.linalg.norm(goal)
    angle = math.acos(min(max(float(base @ goal), -1.0), 1.0))
    if angle <= max_step:
        return goal, alpha, d_perp
    # Rotate base towards goal by max_step (slerp on the unit sphere).
    ortho = goal - (base @ goal) * base
    ortho /= np.linalg.norm(ortho)
    return math.cos(max_step) * base + math.sin(max_step) * ortho, alpha, d_perp


def withheld_fraction(c: np.ndarray, demand: np.ndarray, turn_speed: float) -> float:
    """How much (0…1) of the demanded motion ⟂ a rotational Type 2 direction c F* withholds
    while c turns (turn first, then move; :func:`type2_target`'s alpha with a wider gate on
    the speed): smoothstep(|c·d|/(0.1|d|) − 1), alpha's own, times smoothstep((|d|/
    ``turn_speed`` − 1)/9), open from ``turn_speed`` and fully at ``WITHHELD_FULL_RATIO``
    (10) times it.

    The turning itself switches off as the demand falls from 2× to 1× ``turn_speed``; at the
    end of a minimum-jerk move that takes a few ticks (the speed ∝ (T − t)²), and what had
    been withheld came back at once: a 5–12 % torque step in a third of the wrist_random
    cases. Over the speed's last decade the release takes about three times as long."""
    nd = float(np.linalg.norm(demand))
    if nd <= turn_speed:
        return 0.0
    x = min(max((nd / turn_speed - 1.0) / (WITHHELD_FULL_RATIO - 1.0), 0.0), 1.0)
    y = min(max(abs(float(c @ demand)) / (0.1 * nd) - 1.0, 0.0), 1.0)
    return (x * x * (3.0 - 2.0 * x)) * (y * y * (3.0 - 2.0 * y))


def type1_rate_targets(
    s: Singularity, V_desired: np.ndarray, catchup: np.ndarray, gains: Any, dt: float
) -> tuple[float, float, float]:
    """(s_d, ṡ_d, s̈_d) on the + side for a Type 1 singularity without a map from the
    task to sᵢ (the generic model): rate control (paper §4.2).

    The demanded motion along the direction (commanded twist plus the saturated error
    term) either points where null-space motion can take the operational point
    (``reach_sign``): leave the singularity at a rate that grows with the demand, up to
    ``max_measure_rate``; or beyond it: drive sᵢ to 0. With no demand, hold sᵢ.
    """
    # The demand on the direction's own block, with or without a coupling: the lost
    # coordinate's rate (coupling · v, up to 9/m on the iiwa's elbow) would feed the
    # position catch-up into the exit rate ninefold — a limit cycle stepping the torque
    # by 5-6 % on the iiwa elbow lines (BUILD_NOTES, "numeric_crossings").
    blk = slice(0, 3) if s.kind == ROTATIONAL else slice(3, 6)
    demand = float(s.axis @ (V_desired[blk] + catchup[blk]))
    m = abs(s.measure)
    ref = 0.05  # m/s or rad/s: the demand at which the full exit rate is used
    x = min(abs(demand) / ref, 1.0)
    if s.reach_sign * demand > 0.0:
        rate = gains.max_measure_rate * float(np.linalg.norm(s.gradient)) * x
        return m + rate * dt, rate, 0.0
    if s.reach_sign * demand < 0.0:
        return (1.0 - x) * m, 0.0, 0.0
    return m, 0.0, 0.0


def signed_type1_target(
    s: Singularity,
    tgt: tuple[float, float, float],
    gains: Any,
    postures: dict,
    mapped: bool = False,
) -> tuple[float, float, float]:
    """(s_d, ṡ_d, s̈_d) of a Type 1 measure from its + side target ``tgt``: on the side
    the arm is on (or, leaving sᵢ = 0, the posture's), rate bounded by
    ``max_measure_rate`` and acceleration by ``max_measure_accel`` per unit |∂sᵢ/∂q|
    (1/s, 1/s² times the measure's unit), both faded to 0 within 0.1 εᵢ of the lock.

    ``mapped``: ``tgt`` is the model's map of the desired motion (not rate control). Its
    s_d ∝ √(distance to the lock) has an infinite slope there, so approaching the lock
    both feedforward terms are also faded by the time the target has left before it,
    |s_d|/|ṡ_d| (the map's own rate), over two time constants of the measure task: a
    target crossing the reach sphere at speed moves by millimetres of s in its last tick,
    past any fade in s_d, and its (ṡ_d, s̈_d) dropped from their clips to 0 at once — a
    limit's worth of torque in a tick. (Leaving, the same fade cut exact-start exits'
    steps 5 → 2.6 % but tripled their tracking error, so it is not applied.)

    Leaving the lock, a mapped target's |ṡ_d| is bounded by √(2 a_max |s_d|),
    a_max = ``max_measure_accel`` |∂sᵢ/∂q|: the rate a start from rest at the lock reaches
    at the bounded acceleration by the time it is |s_d| out. The map's own rate is
    unbounded as s_d → 0, so a target that comes back into reach at speed (an over-reach,
    a joint-space line through the lock) stepped ṡ_d from 0 to its clip in a tick.

    One derivative up, a mapped target's |s̈_d| is bounded by √(a_max k_d |ṡ_d|)
    (k_d = ``kd_measure``): the acceleration a start from rest at the jerk a_max k_d / 2
    reaches by the rate |ṡ_d|. Near the lock the map's s̈_d ∝ a/s has a gain of k/(2s) on
    the desired point's acceleration a, so a motion starting towards the lock from inside
    the neighbourhood took s̈_d to its clip in the first tick.
    """
    # The targets are odd in the posture sign. Keep the side the arm is on,
    # unless the desired motion leaves sᵢ = 0 (ṡ_d > 0 on the + side) from
    # within 0.1 ε of it: then the requested posture picks the side (§4.2).
    leaving = tgt[1] > 0.0 and abs(s.measure) < 0.1 * s.epsilon
    if leaving or s.measure == 0.0:
        sign = float(postures.get(s.name, 1.0))
    else:
        sign = 1.0 if s.measure > 0 else -1.0
    s_d, sd_d, sdd_d = (sign * tgt[0], sign * tgt[1], sign * tgt[2])
    gn = float(np.linalg.norm(s.gradient))
    rate_max = gains.max_measure_rate * gn
    sd_d = float(np.clip(sd_d, -rate_max, rate_max))
    # s_d ∝ √(distance to the lock), so s̈_d grows without bound as s_d → 0:
    # bound it (joint acceleration per unit |∂sᵢ/∂q|), and fade the bound to
    # 0 within 0.1 εᵢ of the lock so the feedforward starts and ends smoothly.
    a_max = gains.max_measure_accel * gn
    acc_max = a_max * min(1.0, abs(s_d) / (0.1 * s.epsilon))
    sdd_d = float(np.clip(sdd_d, -acc_max, acc_max))
    rate = abs(float(tgt[1]))
    if mapped:
        # No faster than a start from rest at the lock reaches by |s_d| at a_max (the
        # map's rate is unbounded there), leaving; and s̈_d no larger than one from rest
        # at the jerk a_max·k_d/2 reaches by the rate |ṡ_d| (the map's s̈_d ∝ a/s jumps to
        # its clip as a motion starts).
        if sd_d * s_d > 0.0:
            cap = math.sqrt(2.0 * a_max * abs(s_d))
            sd_d = float(np.clip(sd_d, -cap, cap))
        jcap = math.sqrt(a_max * gains.kd_measure * abs(sd_d))
        sdd_d = float(np.clip(sdd_d, -jcap, jcap))
    if sd_d * s_d < 0.0:
        # Approaching the lock: fade the rate too, so a target that reaches or
        # crosses full reach mid-motion (s_d clamped at 0) does not step it.
        sd_d *= min(1.0, abs(s_d) / (0.1 * s.epsilon))
        if mapped and rate > 0.0:
            fade = min(1.0, 0.5 * gains.kd_measure * abs(s_d) / rate)
            sd_d, sdd_d = fade * sd_d, fade * sdd_d
    return s_d, sd_d, sdd_d


def filtered_type1_target(
    previous: np.ndarray,
    target: tuple[float, float, float],
    side: float,
    a_max: float,
    kp: float,
    kd: float,
    dt: float,
) -> tuple[float, float, float]:
    """(s_f, ṡ_f, s̈_f): a mapped Type 1 target ``target`` (s_d, ṡ_d, s̈_d) followed by a
    second-order filter with memory, ``previous`` being the last tick's (s_f, ṡ_f, s̈_f)
    (zeros: none yet, entering the neighbourhood; then ``target`` itself). Its
    acceleration tracks the target at the measure task's gains ``kp``, ``kd`` with s̈_d
    fed forward, and changes by at most :data:`TYPE1_FILTER_JERK` ``a_max k_d`` per
    second (``a_max``: :func:`signed_type1_target`'s bound, max_measure_accel·|∇sᵢ|).

    The bounds of :func:`signed_type1_target` are functions of the current target alone,
    and the map's s_d ∝ √(distance to the lock) has an unbounded slope. A target coming
    back into reach at speed jumped by millimetres of s in a tick; one touching the lock
    and turning back (a joint-space line through it) flipped ṡ_d from 0 to √(2 a_max
    |s_d|) at once; a motion starting from inside the neighbourhood took s̈_d to its
    jerk cap in the first tick (the cap reads the map's ṡ_d, not a bounded one). Each
    stepped the torque by 5-30 % of a limit in a tick. Where the target's own
    derivatives change slowly the filter follows it, one tick ahead: the PD compares this
    tick's target with the last tick's state, so the state it returns is where the target
    will be at the end of the tick the torque acts over (a ramp at rate ṡ: ṡ·dt ahead).
    (Comparing with the last state carried to this tick tracked the target itself and
    lagged the arm more: on puma_space's double and triple exits, 6 more cases stepped
    the torque by 5.6-5.7 % of a limit.)

    ``side`` (±1): the side of the lock the target is on. A filter on that side does
    not cross the lock (the arm would change posture): it stops at s = 0. One coming
    from the other side (the posture chosen when leaving the lock) passes."""
    s_f, v_f, a_f = float(previous[0]), float(previous[1]), float(previous[2])
    if s_f == 0.0 and v_f == 0.0 and a_f == 0.0:
        return target
    s_d, sd_d, sdd_d = target
    a = sdd_d + kd * (sd_d - v_f) + kp * (s_d - s_f)
    step = TYPE1_FILTER_JERK * a_max * kd * dt
    a = min(max(a, a_f - step), a_f + step)
    v = v_f + a * dt
    s = s_f + v_f * dt + 0.5 * a * dt * dt
    if side * s_f >= 0.0 and side * s < 0.0:
        s, v, a = 0.0, 0.0, side * max(side * a, 0.0)
    return s, v, a
