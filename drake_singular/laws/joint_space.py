"""Joint-space levels of the Chang–Khatib hierarchy: position limits, velocity limits and
a nominal posture, as plain functions on arrays (the numpy oracle).

The hierarchy of :func:`~drake_singular.laws.chang_khatib.singularity_torques`, strictly
dynamically consistent (each level acts through the null space of those above, J̄ =
A⁻¹JᵀΛ), from the top:

1. **Joint position limits** (:class:`JointLimits`): a joint closer than ``buffer`` to a
   limit gets a joint task ``q̈ᵢ = k_p(q_edge − qᵢ) − k_d q̇ᵢ`` pulling it back to the
   buffer's edge ``q_edge``. Its weight rises C¹ from 0 at the edge to 1 at half the buffer
   (:func:`limit_weights`), and the torque is blended over the subsets of weighted joints
   like the singularities' hand-over, so it never steps when a joint enters or leaves.
2. The task (the reduced task and the singularity strategies).
3. **Nominal posture** (:class:`PostureTask`): ``q̈ = k_d(sat(k_p/k_d (q_nom − q)) − q̇)`` in
   what the levels above leave (joint damping when it is off).

**Joint velocity limits** (:class:`VelocityLimits`): the commanded task motion (feedforward
twist, acceleration and the error's catch-up speed) is scaled by one factor once the joint
rates it implies pass ``fraction`` of a limit, C¹ there, so that they approach the guard
speeds below and never reach them (:func:`speed_scale`), which keeps the task's direction (no
joint is clipped alone). What the command does not show (the strategies'
internal motions and catch-ups) is bounded by the speed guard, a bound on each joint's
acceleration that falls to 0 as the joint nears its guard speed, halfway between
``fraction``·limit and the limit (:func:`speed_bounds`): a joint the tick would
accelerate beyond it gets the bound as a joint task at the top and the hierarchy is solved
again below it, or, where that would cost much more than braking the joint with its own
torque, that brake (:func:`speed_brake_torques`; the law's ``_speed_guarded``). The bound
is continuous in the state and taken where the tick meets it, so the torque does not step
where the guard starts to act.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from drake_singular.errors import ConfigurationError
from drake_singular.laws.base import check_positive
from drake_singular.laws.targets import blend_weight
from drake_singular.opspace import mass_matrix_inverse
from drake_singular.singularities.base import CONTROL_RADIUS

__all__ = [
    "DEFAULT_LIMIT_BUFFER",
    "DEFAULT_VELOCITY_LIMIT",
    "JointLimits",
    "PostureTask",
    "VelocityLimits",
    "limit_task",
    "kept_rows_map",
    "limit_weights",
    "measure_rate_scale",
    "soft_ratio",
    "posture_acceleration",
    "speed_bounds",
    "speed_guard_speeds",
    "speed_brake_torques",
    "speed_scale",
]

#: Default width of the joint position-limit buffer (rad): 5°.
DEFAULT_LIMIT_BUFFER = math.radians(5.0)
#: Joint speed bound (rad/s) where the plant declares none (the PUMA's file has none).
DEFAULT_VELOCITY_LIMIT = 3.0
#: The velocity estimate's band: a handed-over direction is fully out at |s| ≤ 2ε·this.
ESTIMATE_BLEND = 0.5
#: Full weight of a limit task at this fraction of the buffer from the limit.
LIMIT_BLEND = 0.5


def _positive(owner: str, name: str, value: object) -> float:
    """laws.base.check_positive, refusing bools and strings (which it would convert)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigurationError(f"{owner}.{name} must be a number > 0, got {value!r}")
    return check_positive(f"{owner}.{name}", value)


def _vector(owner: str, name: str, value: object, n: int | None = None) -> np.ndarray:
    try:
        a = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ConfigurationError(f"{owner}.{name} must be numbers, got {value!r}") from None
    if n is not None and a.shape != (n,):
        raise ConfigurationError(f"{owner}.{name} must have {n} values, got {a.shape[0]}: {a}")
    if np.isnan(a).any():
        raise ConfigurationError(f"{owner}.{name} has NaN: {a}")
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class JointLimits:
    """Joint position limits held at the top of the hierarchy.

    Attributes:
        lower, upper: limits (rad, or m for a prismatic joint) in generalized-position
            order; ±inf where a joint has none.
        buffer: width (rad) of the zone inside each limit where the limit task acts; it
            must be less than half of every finite range.
        kp, kd: gains of the limit task (1/s², 1/s), per unit joint inertia.
    """

    lower: Any
    upper: Any
    buffer: float = DEFAULT_LIMIT_BUFFER
    kp: float = 400.0
    kd: float = 40.0

    def __post_init__(self) -> None:
        lo = _vector("JointLimits", "lower", self.lower)
        hi = _vector("JointLimits", "upper", self.upper, lo.shape[0])
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        for name in ("buffer", "kp", "kd"):
            object.__setattr__(self, name, _positive("JointLimits", name, getattr(self, name)))
        for i in range(lo.shape[0]):
            lo_i, hi_i = float(lo[i]), float(hi[i])
            if lo_i > hi_i:
                raise ConfigurationError(
                    f"JointLimits: joint {i} has lower {lo_i!r} > upper {hi_i!r}"
                )
            span = hi_i - lo_i
            if math.isfinite(span) and not 2.0 * self.buffer < span:
                raise ConfigurationError(
                    f"JointLimits.buffer {self.buffer!r} rad must be less than half of joint "
                    f"{i}'s range [{lo_i!r}, {hi_i!r}]"
                )

    @classmethod
    def from_plant(cls, plant: Any, **kwargs: Any) -> JointLimits:
        """The position limits declared in ``plant``'s model (``kwargs``: buffer, kp, kd)."""
        return cls(
            lower=np.asarray(plant.GetPositionLowerLimits(), dtype=float),
            upper=np.asarray(plant.GetPositionUpperLimits(), dtype=float),
            **kwargs,
        )

    @property
    def size(self) -> int:
        return int(self.lower.shape[0])

    def distance(self, q: np.ndarray) -> np.ndarray:
        """Distance (rad) of each joint to its nearer limit (inf where none)."""
        return np.minimum(q - self.lower, self.upper - q)


@dataclass(frozen=True)
class VelocityLimits:
    """Joint speed limits the commanded task motion is scaled to respect.

    Attributes:
        limits: |q̇ᵢ| limits (rad/s) in generalized-velocity order (inf: none).
        fraction: the command is not scaled while the joint rates it implies are within
            this fraction of the limits; beyond, they approach the guard speeds
            (1 + fraction)/2·limit smoothly (:func:`speed_scale`), leaving the rest to the
            tracking transients (0 < fraction ≤ 1).
        damping: λ (m or rad) of the damped least-squares estimate of the joint rates a
            command implies, ``q̇ = J_rᵀ(J_r J_rᵀ + λ²I)⁻¹ v_r``: bounds the estimate where
            the kept rows are nearly singular.
        kd: gain (1/s) of the speed guard (:func:`speed_bounds`): each joint's
            acceleration is kept within ``k_d(±fraction·limitᵢ − q̇ᵢ)``, whatever asked
            for it (the strategies' internal motions and catch-ups are not in the
            command the scaling sees).
        guard: whether the speed guard acts (the scaling always does).
    """

    limits: Any
    fraction: float = 0.9
    damping: float = 1e-3
    kd: float = 40.0
    guard: bool = True

    def __post_init__(self) -> None:
        lim = _vector("VelocityLimits", "limits", self.limits)
        if not np.all(lim > 0):
            raise ConfigurationError(f"VelocityLimits.limits must be > 0 (rad/s), got {lim}")
        object.__setattr__(self, "limits", lim)
        for name in ("fraction", "damping", "kd"):
            value = _positive("VelocityLimits", name, getattr(self, name))
            object.__setattr__(self, name, value)
        if self.fraction > 1.0:
            raise ConfigurationError(
                f"VelocityLimits.fraction must be in (0, 1], got {self.fraction!r}"
            )
        if not isinstance(self.guard, bool):
            raise ConfigurationError(
                f"VelocityLimits.guard must be True or False, got {self.guard!r}"
            )

    @property
    def guard_fraction(self) -> float:
        """(1 + fraction)/2: the guard speeds' fraction of the limits, which the scaled
        command approaches (:func:`speed_guard_speeds`, :func:`soft_ratio`)."""
        return 0.5 * (1.0 + self.fraction)

    @classmethod
    def from_plant(
        cls, plant: Any, *, default: float = DEFAULT_VELOCITY_LIMIT, **kwargs: Any
    ) -> VelocityLimits:
        """The plant's velocity limits (``GetVelocityUpperLimits``; the smaller of |lower|
        and upper), ``default`` (rad/s) where it declares none."""
        hi = np.asarray(plant.GetVelocityUpperLimits(), dtype=float)
        lo = np.asarray(plant.GetVelocityLowerLimits(), dtype=float)
        lim = np.minimum(np.abs(lo), np.abs(hi))
        _positive("VelocityLimits", "default", default)
        lim = np.where(np.isfinite(lim) & (lim > 0), lim, float(default))
        return cls(limits=lim, **kwargs)


@dataclass(frozen=True)
class PostureTask:
    """The lowest level: a joint-space posture, in what the task leaves.

    Attributes:
        kp, kd: gains (1/s², 1/s), per unit joint inertia.
        max_speed: bound (rad/s) on the joint speed the posture error may ask for.
    """

    kp: float = 25.0
    kd: float = 10.0
    max_speed: float = 0.5

    def __post_init__(self) -> None:
        for name in ("kp", "kd", "max_speed"):
            object.__setattr__(self, name, _positive("PostureTask", name, getattr(self, name)))


def limit_weights(q: np.ndarray, limits: JointLimits) -> np.ndarray:
    """Weight (0…1) of each joint's limit task: 0 outside the buffer, 1 within half of it,
    C¹ between (the singularities' smoothstep on the distance to the nearer limit; a joint
    at or beyond its limit weighs 1)."""
    d = limits.distance(q)
    w = np.zeros(q.shape[0])
    for i in range(q.shape[0]):
        if d[i] < limits.buffer:
            w[i] = blend_weight(max(float(d[i]), 0.0), limits.buffer, LIMIT_BLEND)
    return w


def speed_guard_speeds(limits: VelocityLimits) -> np.ndarray:
    """Each joint's guard speed (rad/s), ``(1 + fraction)/2 · limit``: halfway between the
    speed where the command's scaling starts and the limit, and the speed it approaches."""
    return limits.guard_fraction * limits.limits


def speed_bounds(v: np.ndarray, limits: VelocityLimits) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) bounds (rad/s²) of each joint's acceleration under the speed guard.

    Towards the guard speed (cap = (1 + ``fraction``)/2·limit, halfway between the speed
    the command is scaled to and the limit, so that the guard does not act on a command
    the scaling already bounds; margin x = cap − |q̇ᵢ| ≥ 0) the bound is
    ``k_d(√(2·cap·x + x₀²) − x₀)``, x₀ = cap/10: the acceleration a joint can shed at the
    jerk j = k_d²·cap by the time it reaches the cap (√(2 j x)), less x₀, which makes its
    slope finite there (10 k_d). It is above the exponential approach k_d·x for x ≤ 1.8 cap,
    so the guard binds only late; a joint above its cap is brought back at rate k_d
    (bound k_d·x < 0). The lower bound is the same for −q̇ᵢ. The bounds are continuous in
    q̇; where a tick's acceleration meets one, it falls at most at the jerk j."""
    cap = speed_guard_speeds(limits)
    x0 = 0.1 * cap

    def bound(margin: np.ndarray) -> np.ndarray:
        inside = limits.kd * (np.sqrt(2.0 * cap * np.maximum(margin, 0.0) + x0 * x0) - x0)
        return np.where(margin >= 0.0, inside, limits.kd * margin)

    return -bound(cap + v), bound(cap - v)


def speed_brake_torques(
    A: np.ndarray,
    b: np.ndarray,
    tau: np.ndarray,
    v: np.ndarray,
    limits: VelocityLimits,
    *,
    Ainv: np.ndarray | None = None,
) -> np.ndarray:
    """The tick's torque ``tau`` (gravity excluded: A q̈ + b = τ) with each joint's
    acceleration brought within its :func:`speed_bounds` by the joints' own torques.

    A joint that ``tau`` accelerates beyond its bounds is brought onto the nearer one by
    its own torque and those of the other joints so bound, the least change in the
    metric of A (Δτ_K = ((A⁻¹)_KK)⁻¹ δ_K, δ the accelerations' excess): no task is asked
    of the other joints, so the change is as well conditioned as A. A joint this pushes
    past its own bound joins (at most n rounds). The change is 0 where a joint reaches
    its bound, so the torque does not step when one starts or stops being bound.
    Non-finite accelerations are left to the never-NaN fallback. ``Ainv``: A⁻¹ if the
    caller has it."""
    lo, hi = speed_bounds(v, limits)
    if Ainv is None:
        Ainv = mass_matrix_inverse(A)
    qdd = Ainv @ (tau - b)
    bound: list[int] = []
    for _ in range(v.shape[0]):
        new = [
            i
            for i in range(v.shape[0])
            if i not in bound and np.isfinite(qdd[i]) and not lo[i] <= qdd[i] <= hi[i]
        ]
        if not new:
            break
        bound = sorted(bound + new)
        K = np.array(bound)
        delta = np.clip(qdd[K], lo[K], hi[K]) - qdd[K]
        try:
            force = np.linalg.solve(Ainv[np.ix_(K, K)], delta)
        except np.linalg.LinAlgError:
            break
        tau = tau.copy()
        tau[K] += force
        qdd = Ainv @ (tau - b)
    return tau


def limit_task(
    q: np.ndarray, v: np.ndarray, joints: Sequence[int], limits: JointLimits
) -> tuple[np.ndarray, np.ndarray]:
    """(J, q̈*) of the limit task of ``joints``: rows of the identity and
    ``q̈ᵢ = k_p(q_edge − qᵢ) − k_d q̇ᵢ`` towards the buffer's edge of the nearer limit."""
    n = q.shape[0]
    J = np.zeros((len(joints), n))
    xdd = np.zeros(len(joints))
    for row, i in enumerate(joints):
        J[row, i] = 1.0
        near_lower = q[i] - limits.lower[i] <= limits.upper[i] - q[i]
        edge = limits.lower[i] + limits.buffer if near_lower else limits.upper[i] - limits.buffer
        xdd[row] = limits.kp * (edge - q[i]) - limits.kd * v[i]
    return J, xdd


def posture_acceleration(
    q: np.ndarray, v: np.ndarray, q_nominal: np.ndarray, posture: PostureTask
) -> np.ndarray:
    """``q̈ = k_d(sat(k_p/k_d (q_nom − q)) − q̇)`` (rad/s²), the catch-up speed saturated at
    ``max_speed`` (rad/s) as a vector, so its direction is kept."""
    catchup = (posture.kp / posture.kd) * (q_nominal - q)
    nrm = math.sqrt(float(catchup @ catchup))
    if nrm > posture.max_speed:
        catchup *= posture.max_speed / nrm
    return posture.kd * (catchup - v)


def kept_rows_map(directions: Sequence[np.ndarray], weights: Sequence[float]) -> np.ndarray:
    """``I − Σ wᵢ rᵢrᵢᵀ`` (6×6), rᵢ the Gram–Schmidt orthonormalization of ``directions``
    (unit 6-vectors ``[ω; v]``, in order; one within 1e-9 of the span of those before it
    adds nothing): the projector onto their complement where every weight is 1, and
    continuous in the weights, so a direction handed over fades out of the estimate."""
    P = np.eye(6)
    W = np.eye(6)
    for d, w in zip(directions, weights, strict=True):
        r = P @ d
        nrm = math.sqrt(float(r @ r))
        if nrm > 1e-9:
            r = r / nrm
            P = P - np.outer(r, r)
            W = W - w * np.outer(r, r)
    return W


def estimate_weight(measure: float, epsilon: float) -> float:
    """How much of a singularity's lost direction :func:`speed_scale` leaves out of its
    estimate: 1 within the neighbourhood (|s| ≤ ε, where the strategy bounds its own
    motion), 0 from 2ε on (``singularities.CONTROL_RADIUS``), the strategies' C¹ smoothstep
    between (on the band [ε, 2ε]).

    The band lies outside the neighbourhood so that the estimate never includes a
    nearly lost direction at a small weight: its damped least-squares rate peaks where
    (1 − w)σ ≈ λ, and a weight moving with the hand-over made the scale, and the torque,
    change by 5.6 % of a limit in one tick (the PUMA's elbow-wrist exit in 0.5 s)."""
    return blend_weight(measure, CONTROL_RADIUS * epsilon, ESTIMATE_BLEND)


def speed_scale(
    J: np.ndarray,
    V_command: np.ndarray,
    removed: Sequence[np.ndarray],
    limits: VelocityLimits,
    weights: Sequence[float] | None = None,
) -> float:
    """The factor s ∈ (0, 1] of the commanded task speed: 1 while the joint rates the
    command ``V_command`` (``[ω; v]``, rad/s and m/s, in W) implies are within ``fraction``
    of the limits; beyond, their largest ratio ρ to the limits is mapped to
    :func:`soft_ratio` (ρ up to ``fraction``, then C¹ towards the speed guard's
    (1 + fraction)/2, :func:`speed_guard_speeds`), so the scaled rates stay below what the
    guard allows and the scale's slope grows from 0. (A hard clip at ``fraction``,
    s = fraction/ρ, stopped the command's growth within one tick: a step of 5–7 % of a
    limit in the torques of fast elbow exits.)

    The rates are the damped least-squares solution ``q̇ = J_rᵀ(J_r J_rᵀ + λ²I)⁻¹ W V`` on
    the rows the law keeps, ``J_r = W J`` (:func:`kept_rows_map`): ``removed`` are the
    directions it does not realize by the task — the singular directions being handed
    over, with their hand-over ``weights`` (default 1), and the uncontrolled rows —
    whose motion the singularity strategies bound themselves.
    """
    w = [1.0] * len(removed) if weights is None else list(weights)
    P = kept_rows_map(removed, w)
    Jr = P @ J
    M = Jr @ Jr.T + (limits.damping**2) * np.eye(6)
    qdot = Jr.T @ np.linalg.solve(M, P @ V_command)
    return _scale_beyond_fraction(float(np.max(np.abs(qdot) / limits.limits)), limits)


def _scale_beyond_fraction(ratio: float, limits: VelocityLimits) -> float:
    """1 while the largest joint rate's ``ratio`` to its limit is within ``fraction``
    (also for NaN: nothing is scaled by garbage), else the factor that maps it to
    :func:`soft_ratio` towards the guard speeds."""
    if not ratio > limits.fraction:
        return 1.0
    return soft_ratio(ratio, limits.fraction, limits.guard_fraction) / ratio


def soft_ratio(ratio: float, knee: float, ceiling: float) -> float:
    """ρ up to ``knee``; beyond, c − w²/(ρ − k + w) with c = ``ceiling``, w = c − k: C¹ at
    ρ = k (value k, slope 1), increasing, below c for every ρ and → c as ρ → ∞
    (c = k: min(ρ, k))."""
    if not ratio > knee:
        return ratio
    w = ceiling - knee
    return ceiling - w * w / (ratio - knee + w)


def measure_rate_scale(gradient: np.ndarray, rate: float, limits: VelocityLimits) -> float:
    """The factor (≤ 1) of a Type 1 measure's desired rate ``rate`` (units of s per
    second): 1 while the joint rates along its gradient, ``rate ∇s/|∇s|²``, are within
    ``fraction`` of the limits; beyond, their largest ratio to the limits is mapped as
    the command's (:func:`speed_scale`, :func:`soft_ratio`: C¹ towards the guard speeds),
    not clipped at ``fraction``."""
    g2 = float(gradient @ gradient)
    if not g2 > 0.0:
        return 1.0
    qdot = abs(rate) * np.abs(gradient) / g2
    return _scale_beyond_fraction(float(np.max(qdot / limits.limits)), limits)
