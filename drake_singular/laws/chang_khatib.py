"""The control strategy at singularities (Chang & Khatib 1995, section 4) as plain functions.

Per control tick, given the plant terms (A, b, g, J, J̇v), the singularities of the
model and the desired motion, :func:`singularity_torques` returns the joint torques
(:class:`ChangKhatibLaw` is it as a :class:`~drake_singular.laws.base.TorqueLaw`):

- Outside every neighbourhood: operational-space control of the full task,
  ``Γ = Jᵀ(Λ F* + μ) + g``.
- For a set S of singularities treated as singular: J is rotated into the singular
  frame and the rows of S deleted (J_r); J_r is the top-priority task; each
  singularity of S then gets a task in the dynamically consistent null space of the
  levels above it — Type 1: its measure sᵢ(q) as a task coordinate; Type 2: its
  singular direction cᵢ(q), held or turned; a joint-damping task takes what is left.
- Hand-over: each singularity has a weight wᵢ(|sᵢ|) rising smoothly (C¹) from 0 at
  |sᵢ| = εᵢ to 1 at |sᵢ| = β εᵢ. The torque is the multilinear blend over the subsets
  S of the singularities with wᵢ > 0 — Σ_S Π_{i∈S} wᵢ Π_{j∉S}(1 − wⱼ) Γ(S) — so it is
  continuous across every boundary. Each Γ(S) realizes the same accelerations in
  the rows that S keeps, so the blend does too.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydrake.math import RigidTransform

from drake_singular.kernels.layout import DIRECTION_RCOND
from drake_singular.laws.base import (
    DesiredMotion,
    LawSetup,
    TickResult,
    TorqueLaw,
    finish_tick,
)
from drake_singular.laws.joint_space import (
    JointLimits,
    PostureTask,
    VelocityLimits,
    estimate_weight,
    limit_task,
    limit_weights,
    measure_rate_scale,
    posture_acceleration,
    speed_bounds,
    speed_brake_torques,
    speed_guard_speeds,
    speed_scale,
)
from drake_singular.laws.targets import (
    blend_weight,
    filtered_type1_target,
    induced_rotation,
    lost_rate,
    lost_row,
    reach_tracked,
    signed_type1_target,
    turn_twist,
    type1_rate_targets,
    type2_target,
    withheld_fraction,
)
from drake_singular.laws.tracking import (
    ControllerGains,
    checked_gains,
    desired_task_acceleration,
    per_row,
    pose_error,
    rotation_error,
    velocity_command,
)
from drake_singular.opspace import (
    OpSpaceTerms,
    Task,
    mass_matrix_inverse,
    osc_torques,
    prioritized_torques,
)
from drake_singular.singularities import ROTATIONAL, TRANSLATIONAL, Singularity, singular_frame

__all__ = [
    "ChangKhatibLaw",
    "ControllerGains",
    "StrategyConfig",
    "TickResult",
    "Type1Targets",
    "blend_weight",
    "desired_task_acceleration",
    "filtered_type1_target",
    "pose_error",
    "rotation_error",
    "signed_type1_target",
    "singularity_torques",
    "type1_rate_targets",
    "type2_target",
]

#: ``type1_targets(name, p_d, v_d, a_d, posture) -> (s_d, ṡ_d, s̈_d) or None``: a model's
#: map from the desired wrist-centre motion (m, m/s, m/s², in W) to a Type 1 measure's
#: target on the + side (SingularityModel.type1_targets).
Type1Targets = Callable[[str, np.ndarray, np.ndarray, np.ndarray, float], Any]
#: ``type1_reach(name, p_d) -> (p*, n, r/D) or None``: the reachable point nearest a
#: desired point beyond a Type 1 singularity (SingularityModel.type1_reach).
Type1Reach = Callable[[str, np.ndarray], Any]


@dataclass
class StrategyConfig:
    """The parameters of :func:`singularity_torques` besides the per-tick arrays.

    Attributes:
        gains: ControllerGains.
        postures: name → +1/−1, the sign of a Type 1 measure when leaving sᵢ = 0.
        dt: control period (s).
        excluded_rows: task rows of ``[ω; v]`` that are not controlled (e.g. ωx, ωy, vz
            of a planar arm): deleted from the task like a singular direction, with no
            strategy of their own.
        joint_limits: the top level's position limits (None: none).
        velocity_limits: joint speed limits the commanded motion is scaled to (None: none).
        posture: the lowest level's posture task (None: joint damping there).
        unsigned_type1: the model's measures are ≥ 0 (the numeric model's singular
            values): the law remembers each one's side (:func:`sided_singularities`).
    """

    gains: ControllerGains = field(default_factory=ControllerGains)
    postures: dict = field(default_factory=dict)
    dt: float = 1e-3
    excluded_rows: tuple = ()
    joint_limits: JointLimits | None = None
    velocity_limits: VelocityLimits | None = None
    posture: PostureTask | None = None
    unsigned_type1: bool = False


def singularity_torques(
    terms: OpSpaceTerms,
    v: np.ndarray,
    sings: Sequence[Singularity],
    X_desired: Any,
    V_desired: np.ndarray,
    A_desired: np.ndarray,
    held: np.ndarray,
    config: StrategyConfig,
    type1_targets: Type1Targets,
    effort_limits: np.ndarray,
    q_nominal: np.ndarray | None = None,
    sides: np.ndarray | None = None,
    type1_reach: Type1Reach | None = None,
) -> TickResult:
    """One control tick of the strategy (see the module docstring).

    Args:
        terms: plant terms at the current state.
        v: generalized velocities (rad/s).
        sings: the model's singularities at this state, in model order.
        X_desired, V_desired, A_desired: desired pose, twist ``[ω; v]`` and spatial
            acceleration ``[α; a]`` of the operational point, in W.
        held: k×3: the directions held by Type 2 singularities, and a mapped Type 1
            target's filter state (s_f, ṡ_f, s̈_f) (:func:`filtered_type1_target`); zeros
            if none yet.
        config: gains and postures.
        type1_targets: callable(name, p_d, v_d, a_d, posture) -> (s_d, ṡ_d, s̈_d) or None.
        effort_limits: |τᵢ| limits (N·m), generalized-force order.
        q_nominal: the posture level's nominal posture (rad); needed with
            ``config.posture`` (and ``terms.q`` with any joint-space level).
        sides: k×n remembered sides of unsigned measures (``config.unsigned_type1``;
            zeros: not yet known; None: not remembered — each tick takes its gradient's).
        type1_reach: callable(name, p_d) -> (p*, n, r/D) or None; where a Type 1
            singularity of weight w > 0 gives one (a desired point beyond full reach),
            the desired translational motion is moved by w towards the reachable point's
            (:func:`~drake_singular.laws.targets.reach_tracked`) for the tracking (F*,
            the strategies), not for the task error reported. Else the desired point's
            tangential velocity, D/r times the reachable point's on a reach sphere of
            radius r, led the hand on the sphere by k_d/k_p times the difference
            (2.3 mm ⟂ error at 0.28 m/s, 10 cm beyond reach).
    """
    gains = config.gains
    weights = np.array([blend_weight(s.measure, s.epsilon, gains.blend) for s in sings])
    lost = [
        (0 if s.kind == ROTATIONAL else 3, s.axis, float(w))
        for s, w in zip(sings, weights, strict=True)
        if w > 0.0 and s.type == 1
    ]
    X_track = X_desired
    if type1_reach is not None:
        for s, w in zip(sings, weights, strict=True):
            if s.type != 1 or w <= 0.0:
                continue
            p_d = np.asarray(X_desired.translation(), dtype=float)
            reach = type1_reach(s.name, p_d)
            if reach is not None:
                p_t, V_desired, A_desired = reach_tracked(p_d, V_desired, A_desired, reach, w)
                X_track = RigidTransform(X_desired.rotation(), p_t)
    e, catchup = velocity_command(terms, X_track, gains, lost)
    if X_track is not X_desired:  # the error reported is the desired point's
        e = e.copy()
        e[3:] = np.asarray(X_desired.translation()) - np.asarray(terms.X_WE.translation())
    Kd = per_row(gains.kd_orientation, gains.kd_position)
    if config.velocity_limits is not None:
        removed = [np.eye(6)[r] for r in config.excluded_rows]
        fades = [1.0] * len(removed)
        for s in sings:
            w = estimate_weight(s.measure, s.epsilon)
            if w > 0.0:
                removed.append(lost_row(s))
                fades.append(w)
        # The joint rates one time constant 1/K_v of the task PD ahead, to first order:
        # q̇ + q̈/K_v with q̇ = J⁺(V_d + catch-up) and the task's joint acceleration
        # q̈ = J⁺(A_d − J̇v), i.e. J⁺V_ahead with V_ahead = V_d + catch-up + (A_d − J̇v)/K_v;
        # they are held to the joint speed limits, every commanded term scaled alike
        # (speed, not path). Without −J̇v the look-ahead used the current J for the future
        # command: leaving the elbow lock, where J's gain changes fastest, it saw 3.8 rad/s
        # that the arm never reached (2.1) and slowed a soft-gain exit into a 3.8 mm error.
        V_ahead = V_desired + catchup + (A_desired - terms.Jdotv) / Kd
        scale = speed_scale(terms.J, V_ahead, removed, config.velocity_limits, fades)
        if scale < 1.0:
            V_desired, A_desired, catchup = scale * V_desired, scale * A_desired, scale * catchup
    Fstar = A_desired + Kd * (V_desired + catchup - terms.V_WE)
    desired = DesiredMotion(X_desired, V_desired, A_desired)
    sided, new_sides = sings, None
    if config.unsigned_type1 and sides is not None:
        sided, new_sides = sided_singularities(sings, sides)
    strategy_tasks, new_held, fade = _strategy_tasks(
        terms, v, sings, sided, weights, Fstar, desired, held, config, type1_targets
    )
    Fstar = Fstar + fade
    joint = JointLevels(terms.q, v, config, q_nominal)
    tau = _task_torques(terms, v, sings, weights, Fstar, strategy_tasks, config, joint)
    vel = config.velocity_limits
    if vel is not None and vel.guard:

        def resolve(bound: dict[int, float]) -> np.ndarray:
            joint = JointLevels(terms.q, v, config, q_nominal, bound)
            return _task_torques(terms, v, sings, weights, Fstar, strategy_tasks, config, joint)

        tau = _speed_guarded(terms, v, tau, vel, np.asarray(effort_limits, dtype=float), resolve)
    return finish_tick(
        tau + terms.g,
        terms.g,
        terms.A,
        v,
        effort_limits,
        gains.kd_null,
        e,
        sings,
        weights=weights,
        held=new_held,
        sides=new_sides,
    )


def sided_singularities(
    sings: Sequence[Singularity], sides: np.ndarray
) -> tuple[list[Singularity], np.ndarray]:
    """(signed copies, new sides): an unsigned measure σ ≥ 0 (a singular value) made
    signed by the side the arm was on.

    ``sides[i]`` is the unit gradient of the signed measure at the last tick (zeros: not
    known yet; then the current gradient). The sign is that of ∇σ · sides[i]: ∇σ flips
    when the arm passes through σ = 0, the remembered side does not, so the copy's
    measure, gradient and bias are continuous through the lock and negative on the other
    side — and the Type 1 rule (keep the side the arm is on; leaving from the lock, the
    posture's, +1 by default) brings it back instead of letting it flip (the iiwa's elbow
    stretched and brought back). The new side is sign · ∇σ/|∇σ|.
    """
    out, new = [], np.zeros_like(sides)
    for i, s in enumerate(sings):
        g = s.gradient
        gn = float(np.linalg.norm(g))
        if gn == 0.0:
            out.append(s)
            new[i] = sides[i]
            continue
        ref = sides[i]
        sign = -1.0 if float(g @ ref) < 0.0 else 1.0
        new[i] = sign * g / gn
        if sign > 0.0:
            out.append(s)
            continue
        out.append(
            dataclasses.replace(s, measure=-s.measure, gradient=-g, measure_bias=-s.measure_bias)
        )
    return out, new


def _strategy_tasks(
    terms: OpSpaceTerms,
    v: np.ndarray,
    sings: Sequence[Singularity],
    sided: Sequence[Singularity],
    weights: np.ndarray,
    Fstar: np.ndarray,
    desired: DesiredMotion,
    held: np.ndarray,
    config: StrategyConfig,
    type1_targets: Type1Targets,
) -> tuple[dict[int, list[Task]], np.ndarray, np.ndarray]:
    """(tasks, held, fade): the strategy task of each singularity with a positive weight
    (index → its null-space levels), the held directions to store (k×3), and the
    correction of F* by the Type 2 strategies (6). ``sided``: the singularities with
    their measures signed by side (:func:`sided_singularities`), for the Type 1 tasks."""
    gains = config.gains
    Kd = per_row(gains.kd_orientation, gains.kd_position)
    # the saturated error-driven twist in F* (K_p e/K_d), for rate-controlled Type 1
    # measures and the Type 2 residual turn
    catchup = (Fstar - desired.A) / Kd + terms.V_WE - desired.V
    new_held = np.zeros((len(sings), 3))
    fade = np.zeros(6)
    tasks = {}
    for i, s in enumerate(sings):
        if weights[i] <= 0.0:
            new_held[i] = 0.0 if s.type == 1 else s.axis  # type 2, or 0: not classified
            continue
        if s.type == 1:
            t1 = sided[i]
            target, mapped = _type1_target(t1, catchup, desired, config, type1_targets)
            if mapped:  # its filter's state (s_f, ṡ_f, s̈_f), in its held slot
                target = filtered_type1_target(
                    held[i],
                    target,
                    _target_side(t1, target[0], config.postures),
                    gains.max_measure_accel * float(np.linalg.norm(t1.gradient)),
                    gains.kp_measure,
                    gains.kd_measure,
                    config.dt,
                )
                new_held[i] = target
            tasks[i] = [_type1_task(t1, v, target, gains)]
        else:
            task, new_held[i], withheld, d_perp = _type2_task(
                s, held[i], v, desired.V, config, terms.J, catchup
            )
            tasks[i] = [task]
            _fade_type2(s, weights[i], withheld, d_perp, Fstar, terms.V_WE, Kd, fade)
    return tasks, new_held, fade


def _type1_target(
    s: Singularity,
    catchup: np.ndarray,
    desired: DesiredMotion,
    config: StrategyConfig,
    type1_targets: Type1Targets,
) -> tuple[tuple[float, float, float], bool]:
    """((s_d, ṡ_d, s̈_d), mapped) of a Type 1 measure: the model's target (mapped) or
    rate control, with F*'s error-driven twist ``catchup``, on the side of the posture,
    its rate and acceleration bounded (paper §4.2; see
    :func:`~drake_singular.laws.targets.signed_type1_target`)."""
    gains = config.gains
    X_d, V_d, A_d = desired.X, desired.V, desired.A
    tgt = type1_targets(s.name, X_d.translation(), V_d[3:], A_d[3:], 1.0)
    mapped = tgt is not None
    if tgt is None:
        tgt = type1_rate_targets(s, V_d, catchup, gains, config.dt)
    s_d, sd_d, sdd_d = signed_type1_target(s, tgt, gains, config.postures, mapped)
    if config.velocity_limits is not None:  # leaving at no more than the joints allow
        k = measure_rate_scale(s.gradient, sd_d, config.velocity_limits)
        if k < 1.0:
            sd_d, sdd_d = k * sd_d, k * k * sdd_d
    return (s_d, sd_d, sdd_d), mapped


def _target_side(s: Singularity, s_d: float, postures: dict) -> float:
    """±1: the side of the lock of a Type 1 target s_d (at s_d = 0, the arm's; at the
    lock, the posture's)."""
    for x in (s_d, s.measure):
        if x != 0.0:
            return 1.0 if x > 0.0 else -1.0
    return 1.0 if float(postures.get(s.name, 1.0)) >= 0.0 else -1.0


def _type1_task(
    s: Singularity, v: np.ndarray, target: tuple[float, float, float], gains: ControllerGains
) -> Task:
    """The measure sᵢ as a task coordinate: s̈ = s̈_d + k_d(ṡ_d − ṡ) + k_p(s_d − s)."""
    s_d, sd_d, sdd_d = target
    s_dot = float(s.gradient @ v)
    xdd = sdd_d + gains.kd_measure * (sd_d - s_dot) + gains.kp_measure * (s_d - s.measure)
    return Task(s.gradient.reshape(1, v.shape[0]), np.array([xdd]), np.array([s.measure_bias]))


def _type2_task(
    s: Singularity,
    held: np.ndarray,
    v: np.ndarray,
    V_desired: np.ndarray,
    config: StrategyConfig,
    J: np.ndarray | None = None,
    catchup: np.ndarray | None = None,
) -> tuple[Task, np.ndarray, float, np.ndarray | None]:
    """(task, target, withheld, d_perp): the singular direction cᵢ driven towards its
    target (held, or turning; see :func:`~drake_singular.laws.targets.type2_target`), and
    how much of the demanded motion along d_perp F* withholds meanwhile
    (:func:`~drake_singular.laws.targets.withheld_fraction`; d_perp None: none).

    A rotational c without a coupling turns for the rotation the joints that can rotate
    the hand along it leave to the rest (ω_d minus their
    :func:`~drake_singular.laws.targets.induced_rotation`), so that an arm leaving the
    elbow or overhead lock at a wrist lock does not turn the hand along c unopposed
    (``J``: the task Jacobian; None: the command alone). With a coupling the lost
    coordinate mixes in the other block, and an axis ⟂ c no longer marks a joint that
    cannot move it.

    Such a c also turns for the error left along it once the command is quiet
    (``catchup``: the saturated error-driven twist, K_p e/K_d): turn, then correct. Then
    the sense of the turn is the one whose null motion rotates the hand along c with the
    demand (:func:`~drake_singular.laws.targets.turn_twist`): off the lock the turning
    itself rotates the hand along c by about the measure per radian, and in the other
    sense it would grow the error it turns for (session 4's chase). While the command
    asks for more than ``turn_angular_speed`` it alone turns c, as before."""
    gains = config.gains
    if s.kind == ROTATIONAL:
        demand = V_desired[:3]
        turn_speed = gains.turn_angular_speed
    else:
        demand = V_desired[3:]
        turn_speed = gains.turn_linear_speed
    # While the command moves, only it (the trajectory's twist) turns c: an error along
    # c turning c in the nearer sense can make c chase its own error with large internal
    # motions, which holding c is there to prevent (§4.1). Once the command is quiet the
    # error along c turns it too, in the sense its turn twist says (below).
    c = s.axis
    if s.coupling is not None:
        # The demand along c is the lost coordinate's: with a coupling the rotation
        # (translation) along c that goes with the other block's motion is not lost.
        demand = demand + (lost_rate(s, V_desired) - float(c @ demand)) * c
    # Hold c against internal motion (the model's hold_jacobian: the part of ∂c/∂q in
    # the null space of the reduced Jacobian), else against all of it.
    Jc = s.hold_jacobian if s.hold_jacobian is not None else s.direction_jacobian
    assert Jc is not None, "a Type 2 singularity has a direction Jacobian"
    max_step = gains.max_turn_rate * config.dt
    target, alpha, d_perp = type2_target(s, held, demand, turn_speed, max_step)
    withheld = withheld_fraction(c, demand, turn_speed) if alpha > 0.0 else 0.0
    goal, twist = None, None  # a second target, with the sense of its turn from its twist
    if J is not None and s.kind == ROTATIONAL and s.coupling is None:
        # Not an error: the rotation the other joints are giving the hand now. It turns
        # c; what F* withholds while c turns (withheld, d_perp) stays the command's.
        induced = induced_rotation(c, J[:3], v, abs(s.measure), s.epsilon)
        goal = demand - induced
        if catchup is not None:
            # 1 − the command's own turning gate
            quiet = 1.0 - _smoothstep(float(np.linalg.norm(demand)) / turn_speed - 1.0)
            goal = goal + quiet * float(c @ catchup[:3]) * c
            if quiet > 0.0 and float(np.linalg.norm(goal)) > turn_speed:
                twist = turn_twist(c, Jc, J)
    elif J is not None and s.coupling is None and alpha > 0.0:
        # A translational c turning for the command: of the two senses, the one whose
        # turning moves the point along c with the demand (turn_twist), not the nearer by
        # a few degrees: at the PUMA's overhead lock the other one carried the arm plane
        # over the lock to the far side, lagging along c (BUILD_NOTES, session 13).
        goal, twist = demand, turn_twist(c, Jc, J, offset=3)
    if goal is not None:
        target = type2_target(s, held, goal, turn_speed, max_step, twist)[0]
    err = target - (c @ target) * c  # ⟂ c, magnitude sin(angle to target)
    kp, kd = _direction_gains(s, gains)
    cdd = kp * err - kd * (Jc @ v)
    return Task(Jc, cdd, np.zeros(3), rcond=DIRECTION_RCOND), target, withheld, d_perp


def _direction_gains(s: Singularity, gains: ControllerGains) -> tuple[float, float]:
    """(k_p, k_d) of a Type 2 direction task. A rotational direction without a coupling
    (a wrist) is turned at the orientation task's gains: its turn makes room for that
    task, and at the direction gains (a k_d/k_p = 0.2 s lag behind its moving target) the
    arm's rotation along c outran it (BUILD_NOTES, session 9). A translational one (the
    overhead's arm plane, turned by the base joint) and a coupled one keep
    ``kp_direction``/``kd_direction``: at the orientation gains the overhead's turn
    stepped its torques."""
    if s.kind == ROTATIONAL and s.coupling is None:
        return gains.kp_orientation, gains.kd_orientation
    return gains.kp_direction, gains.kd_direction


def _fade_type2(
    s: Singularity,
    weight: float,
    withheld: float,
    d_perp: np.ndarray | None,
    Fstar: np.ndarray,
    V: np.ndarray,
    Kd: np.ndarray,
    fade: np.ndarray,
) -> None:
    """Adds to ``fade`` the correction of F* of a Type 2 singularity of weight ``weight``.

    Turn first, then move (§4.1). Inside the neighbourhood the along-c part of F* is
    faded, so no subset that still controls c is asked to move along it. For a
    rotational c (the wrist), while turning, the demanded motion along d⊥ (its part
    orthogonal to c) is withheld too, by the fraction ``withheld`` (only damping stays):
    executing it rotates q5 and leaves the lock before c is orthogonal, with an error only
    the lost direction can correct. A translational c (overhead) leaves its lock by the
    in-plane motion itself, and withholding it only adds lag (see BUILD_NOTES). With a
    coupling (numeric model, offset wrist) "along c" means along the lost coordinate
    (``lost_rate``): the rest of c's component of F* is reachable through the coupling and
    stays.
    """
    blk = slice(0, 3) if s.kind == ROTATIONAL else slice(3, 6)
    kd = Kd[blk][0]
    damp = -kd * V[blk]
    withhold = weight * withheld if s.kind == ROTATIONAL else 0.0
    for lost, axis_, amount in ((True, s.axis, weight), (False, d_perp, withhold)):
        if axis_ is None or amount == 0.0:
            continue
        if lost and s.coupling is not None:
            # fade the lost coordinate's part of F* (damping excluded), not c's
            along = lost_rate(s, Fstar + Kd * V)
        else:
            along = (Fstar[blk] - damp) @ axis_
        fade[blk] -= amount * along * axis_


#: Where solving the hierarchy again below the joints the speed guard binds changes the
#: torque by more than this many times the joints' own brake does (A⁻¹-norm), the torque
#: fades to that brake, fully at twice it (smoothstep). Measured: 1.4–4.1 at an over-reach,
#: where the solution is right (it keeps the hand's orientation), 22–66 where a level below
#: needs the bound joint and the solution spikes ...
GUARD_RESOLVE_RATIO = 5.0
#: ... a change within this fraction of the effort limits counting as cheap whatever the
#: brake's (the brake of a joint that barely crosses its bound is ~0).
GUARD_CHEAP_FRACTION = 0.1
#: The solution below the bound joints takes over from the brake as the tick's excess
#: acceleration grows from 0 to this fraction of k_d·(guard speed) (smoothstep).
GUARD_PHASE_FRACTION = 0.1


def _speed_guarded(
    terms: OpSpaceTerms,
    v: np.ndarray,
    tau: np.ndarray,
    vel: VelocityLimits,
    effort_limits: np.ndarray,
    resolve: Callable[[dict[int, float]], np.ndarray],
) -> np.ndarray:
    """The tick's torque with each joint's acceleration within its speed bounds
    (:func:`~drake_singular.laws.joint_space.speed_bounds`; ``tau``: the tick's, gravity
    excluded; ``resolve(bound)``: the tick's torque with the joints of ``bound`` given
    those accelerations at the top).

    A joint that ``tau`` accelerates beyond its bounds gets a joint task at the top, the
    nearer bound, and the hierarchy is solved again below it: the task keeps what the
    other joints can give (braking the elbow alone at an over-reach turned the hand by
    22 mrad; solved below it, 1.6). That solution is not the tick's where a joint starts
    being bound if a level below is least-squares, so each crossing joint i is phased in
    by pᵢ = smoothstep(its excess acceleration / (:data:`GUARD_PHASE_FRACTION` k_d c)):
    the torque is Σ_S w_S τ_S over the subsets S of the crossing joints, w_S = Π_{i∈S} pᵢ
    Π_{i∉S} (1 − pᵢ), τ_S the solution below S with every joint it still leaves beyond
    its bounds (those of S's complement, or pushed over by S) braked by the joints' own
    torques (:func:`~drake_singular.laws.joint_space.speed_brake_torques`, continuous
    where a joint reaches its bound). So a second joint reaching its bound while the
    first is in (a wrist turn's q4 after q6) enters by its own phase: one solution with
    both at the top, switched in at once, stepped the torque 5.7 % of a limit. Where the
    task below needs the bound joints (the elbow's measure below a bound q3), a solution
    asks the others for torques at their limits, so where its torque change exceeds
    :data:`GUARD_RESOLVE_RATIO` times that of the brake alone (A⁻¹-norm; and
    :data:`GUARD_CHEAP_FRACTION` of the effort limits) it fades to the brake (at the
    sweep's spikes the ratio was 22–66, at an over-reach 1.4–4.1). Only the subsets of
    the joints still phasing in (0 < pᵢ < 1) differ in weight, one or two joints at a
    time. Every part is 0 where a joint reaches its bound, so the torque does not step
    where the guard starts or stops acting."""
    lo, hi = speed_bounds(v, vel)
    Ainv = mass_matrix_inverse(terms.A)
    qdd0 = Ainv @ (tau - terms.b)
    crossing = [
        i for i in range(v.shape[0]) if np.isfinite(qdd0[i]) and not lo[i] <= qdd0[i] <= hi[i]
    ]
    if not crossing:
        return tau
    target = {i: float(min(max(qdd0[i], lo[i]), hi[i])) for i in crossing}
    scale = GUARD_PHASE_FRACTION * vel.kd * speed_guard_speeds(vel)
    phase = {i: _smoothstep(abs(target[i] - float(qdd0[i])) / float(scale[i])) for i in crossing}
    brake = speed_brake_torques(terms.A, terms.b, tau, v, vel, Ainv=Ainv)
    d_brake = brake - tau
    floor = GUARD_CHEAP_FRACTION * effort_limits
    n_ref = max(float(d_brake @ Ainv @ d_brake), float(floor @ Ainv @ floor))
    full = [i for i in crossing if phase[i] >= 1.0]
    moving = [i for i in crossing if 0.0 < phase[i] < 1.0]
    out = np.zeros_like(tau)
    for r in range(len(moving) + 1):
        for extra in itertools.combinations(moving, r):
            S = sorted(full + list(extra))
            w = 1.0
            for i in moving:
                w *= phase[i] if i in extra else 1.0 - phase[i]
            term = brake
            if S:
                solved = resolve({i: target[i] for i in S})
                use = 1.0
                if n_ref > 0.0:  # judged before the brake below, which would hide a spike
                    d_solve = solved - tau
                    ratio = math.sqrt(max(float(d_solve @ Ainv @ d_solve), 0.0) / n_ref)
                    use = 1.0 - _smoothstep((ratio - GUARD_RESOLVE_RATIO) / GUARD_RESOLVE_RATIO)
                if use > 0.0:
                    solved = speed_brake_torques(terms.A, terms.b, solved, v, vel, Ainv=Ainv)
                    term = brake + use * (solved - brake)
            out += w * term
    return out


def _smoothstep(x: float) -> float:
    """0 for x ≤ 0, 1 for x ≥ 1, 3x² − 2x³ between (C¹)."""
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


def _task_torques(
    terms: OpSpaceTerms,
    v: np.ndarray,
    sings: Sequence[Singularity],
    weights: np.ndarray,
    Fstar: np.ndarray,
    strategy_tasks: dict[int, list[Task]],
    config: StrategyConfig,
    joint: JointLevels,
) -> np.ndarray:
    """The torque of the task hierarchy, gravity excluded: plain OSC outside every
    neighbourhood and limit buffer, else the blend over the subsets of candidates."""
    A, b, J, Jdotv = terms.A, terms.b, terms.J, terms.Jdotv
    candidates = [i for i in range(len(sings)) if weights[i] > 0.0]
    square = J.shape[0] == v.shape[0]
    if not candidates and not joint.limit_joints and not config.excluded_rows and square:
        # Outside every neighbourhood with a square task: plain OSC. (The general path
        # below gives the same: its damping level has no null space left.)
        try:
            return osc_torques(A, b, J, Fstar, Jdotv)
        except np.linalg.LinAlgError:
            pass
    return _blended_torques(
        A, b, J, Jdotv, Fstar, v, sings, weights, candidates, strategy_tasks, config, joint
    )


def _blended_torques(
    A: np.ndarray,
    b: np.ndarray,
    J: np.ndarray,
    Jdotv: np.ndarray,
    Fstar: np.ndarray,
    v: np.ndarray,
    sings: Sequence[Singularity],
    weights: np.ndarray,
    candidates: list[int],
    strategy_tasks: dict[int, list[Task]],
    config: StrategyConfig,
    joint: JointLevels,
) -> np.ndarray:
    """Σ_L Σ_S w_L w_S Γ(L, S) over the subsets L of the joints in a limit buffer and S
    of the candidate singularities (gravity excluded)."""
    n = v.shape[0]
    bottom = joint.bottom
    tau = np.zeros(n)
    Ainv = mass_matrix_inverse(A)  # one factorization for every subset
    for top, wL in joint.limit_subsets():
        for r in range(len(candidates) + 1):
            for S in itertools.combinations(candidates, r):
                wS = wL
                for i in candidates:
                    wS *= weights[i] if i in S else (1.0 - weights[i])
                if wS < 1e-12:
                    continue
                tasks, n_rot = _subset_tasks(J, Jdotv, Fstar, sings, S, strategy_tasks, config)
                if top:
                    # Below a joint level the task may lose a direction: never the exact
                    # inverse, and position before orientation, so what the held joints
                    # cost the task is orientation first. The strategies' levels too: the
                    # elbow's measure moves only q3, so below a bound q3 its mobility is
                    # rounding (1e-17), and Cholesky of it gave 1e18 N·m.
                    below = [_pseudo_inverted(t) for t in tasks[1:]]
                    tasks = top + _position_first(tasks[0], n_rot) + below
                tasks.append(bottom)
                tau += wS * prioritized_torques(A, b, tasks, Ainv=Ainv)
    return tau


#: The relative cut-off of every task level below a joint level (never the exact inverse:
#: the joints held above may leave a level a direction it cannot move).
BELOW_JOINT_RCOND = 1e-10


def _pseudo_inverted(task: Task) -> Task:
    """``task`` with its mobility pseudo-inverted (rcond at least
    :data:`BELOW_JOINT_RCOND`), not inverted exactly."""
    if task.rcond >= BELOW_JOINT_RCOND:
        return task
    return dataclasses.replace(task, rcond=BELOW_JOINT_RCOND)


def _position_first(task: Task, n_rot: int) -> list[Task]:
    """The task level as two: its translational rows above its ``n_rot`` rotational ones
    (the first rows: rows of Eᵀ J never mix the blocks, ω first; singularities.frame),
    both pseudo-inverted."""
    levels = []
    for rows in (slice(n_rot, None), slice(0, n_rot)):
        if task.J[rows].shape[0]:
            levels.append(
                Task(task.J[rows], task.xdd[rows], task.Jdotv[rows], rcond=BELOW_JOINT_RCOND)
            )
    return levels


def _subset_tasks(
    J: np.ndarray,
    Jdotv: np.ndarray,
    Fstar: np.ndarray,
    sings: Sequence[Singularity],
    S: tuple[int, ...],
    strategy_tasks: dict[int, list[Task]],
    config: StrategyConfig,
) -> tuple[list[Task], int]:
    """The levels of subset S below the joint limits: the task without the rows of S (and
    the uncontrolled rows), then each singularity's strategy, Type 1 first; and the
    number of rotational rows of the first level (its first rows)."""
    order = sorted(S, key=lambda i: (sings[i].type, i))
    if not S and not config.excluded_rows:  # the singular frame is the identity
        tasks = [Task(J, Fstar, Jdotv, rcond=0.0)]
        n_rot = 3
    else:
        rows = config.excluded_rows
        U, E = singular_frame(
            [np.eye(6)[r] for r in rows] + [sings[i].direction for i in order],
            [ROTATIONAL if r < 3 else TRANSLATIONAL for r in rows] + [sings[i].kind for i in order],
        )
        tasks = [Task(E.T @ J, E.T @ Fstar, E.T @ Jdotv, rcond=1e-10)]
        n_rot = int(np.count_nonzero(np.any(E[:3] != 0.0, axis=0)))
    for i in order:
        tasks.extend(strategy_tasks[i])
    return tasks, n_rot


class JointLevels:
    """The joint-space levels of one tick: the joints in a limit buffer with their weights
    and limit tasks (the top), and the bottom level (posture, or joint damping)."""

    def __init__(
        self,
        q: np.ndarray | None,
        v: np.ndarray,
        config: StrategyConfig,
        q_nominal: np.ndarray | None,
        bound: dict[int, float] | None = None,
    ):
        n = v.shape[0]
        lim = config.joint_limits
        # Each joint's top-level task: its position limit's, weighed by its weight, or,
        # for a joint whose acceleration the speed guard bounds (``bound``: joint → q̈ᵢ,
        # rad/s²), that acceleration at weight 1 (replacing the limit's: the bound was
        # taken from the tick that had it, so the torque is continuous where it starts).
        wp = np.zeros(n)
        self.limit_targets = np.zeros(n)
        if lim is not None:
            assert q is not None, "joint limits need the positions (OpSpaceTerms.q)"
            wp = limit_weights(q, lim)
        self.limit_weights = wp.copy()
        for i in range(n):
            if wp[i] > 0.0:
                assert q is not None and lim is not None
                self.limit_targets[i] = float(limit_task(q, v, [i], lim)[1][0])
        for i, qdd in (bound or {}).items():
            self.limit_weights[i] = 1.0
            self.limit_targets[i] = qdd
        self.limit_joints = [i for i in range(n) if self.limit_weights[i] > 0.0]
        if config.posture is not None and q_nominal is not None:
            assert q is not None, "the posture level needs the positions (OpSpaceTerms.q)"
            xdd = posture_acceleration(q, v, q_nominal, config.posture)
        else:
            xdd = -config.gains.kd_null * v
        self.bottom = Task(np.eye(n), xdd, np.zeros(n), rcond=1e-9)

    def limit_subsets(self) -> list[tuple[list[Task], float]]:
        """(top levels, weight) of each subset L of the joints in a limit buffer: their
        joint task (none for the empty subset) and
        Π_{i∈L} wᵢ Π_{j∉L} (1 − wⱼ)."""
        joints, w = self.limit_joints, self.limit_weights
        if not joints:
            return [([], 1.0)]
        out: list[tuple[list[Task], float]] = []
        for r in range(len(joints) + 1):
            for L in itertools.combinations(joints, r):
                wL = 1.0
                for i in joints:
                    wL *= w[i] if i in L else (1.0 - w[i])
                if wL < 1e-12:
                    continue
                if not L:
                    out.append(([], wL))
                    continue
                JL = np.zeros((len(L), self.limit_targets.shape[0]))
                for row, i in enumerate(L):
                    JL[row, i] = 1.0
                xdd = self.limit_targets[list(L)]
                out.append(([Task(JL, xdd, np.zeros(len(L)), rcond=0.0)], wL))
        return out


class ChangKhatibLaw(TorqueLaw):
    """The Chang–Khatib strategy (:func:`singularity_torques`) as a TorqueLaw.

    Args:
        effort_limits: |τ| limits (N·m) in generalized-velocity order.
        gains: ControllerGains (defaults if None).
        postures: name → +1/−1, the sign of a Type 1 measure when leaving sᵢ = 0.
        control_period: the period (s) of the held-direction update; bounds how far
            a Type 2 target turns per tick.
        excluded_rows: rows of ``[ω; v]`` not controlled.
        type1_targets: the model's Type 1 target map (SingularityModel.type1_targets);
            None: rate control for every Type 1 singularity.
        type1_reach: the model's reachable point beyond a Type 1 singularity
            (SingularityModel.type1_reach); None: the desired point tracked as it is.
        joint_limits, velocity_limits, posture: the joint-space levels
            (:mod:`drake_singular.laws.joint_space`); None: off.
    """

    uses_held = True

    def __init__(
        self,
        *,
        effort_limits: np.ndarray,
        gains: ControllerGains | None = None,
        postures: dict | None = None,
        control_period: float = 1e-3,
        excluded_rows: Sequence[int] = (),
        type1_targets: Type1Targets | None = None,
        type1_reach: Type1Reach | None = None,
        joint_limits: JointLimits | None = None,
        velocity_limits: VelocityLimits | None = None,
        posture: PostureTask | None = None,
        unsigned_type1: bool = False,
    ):
        self.config = StrategyConfig(
            gains=checked_gains(gains),
            postures=dict(postures or {}),
            dt=control_period,
            excluded_rows=tuple(excluded_rows),
            joint_limits=joint_limits,
            velocity_limits=velocity_limits,
            posture=posture,
            unsigned_type1=unsigned_type1,
        )
        #: whether the law remembers the sides of unsigned measures (a k×n state)
        self.uses_sides = unsigned_type1
        #: whether the law has a posture level (reads DesiredMotion.q_nominal)
        self.uses_nominal_posture = posture is not None
        self.type1_targets: Type1Targets = type1_targets or _no_type1_targets
        self.type1_reach: Type1Reach | None = type1_reach
        self.effort_limits = np.asarray(effort_limits, dtype=float)
        self.kd_null = self.config.gains.kd_null

    @classmethod
    def from_setup(cls, setup: LawSetup) -> ChangKhatibLaw:
        """The law a controller builds when it is given no law."""
        return cls(**cls.setup_kwargs(setup))

    @staticmethod
    def setup_kwargs(setup: LawSetup) -> dict[str, Any]:
        """The constructor's keyword arguments from a controller's checked setup."""
        return dict(
            effort_limits=setup.effort_limits,
            gains=setup.gains,
            postures=setup.postures,
            control_period=setup.control_period,
            excluded_rows=setup.excluded_rows,
            type1_targets=setup.singularities.type1_targets,
            type1_reach=setup.singularities.type1_reach,
            joint_limits=setup.joint_limits,
            velocity_limits=setup.velocity_limits,
            posture=setup.posture,
            unsigned_type1=not setup.singularities.signed_measures,
        )

    @property
    def gains(self) -> ControllerGains:
        return self.config.gains

    def compute(
        self,
        terms: OpSpaceTerms,
        v: np.ndarray,
        singularities: Sequence[Singularity],
        desired: DesiredMotion,
        held: np.ndarray,
        sides: np.ndarray | None = None,
    ) -> TickResult:
        return singularity_torques(
            terms,
            v,
            singularities,
            desired.X,
            desired.V,
            desired.A,
            held,
            self.config,
            self.type1_targets,
            self.effort_limits,
            q_nominal=desired.q_nominal,
            sides=sides,
            type1_reach=self.type1_reach,
        )

    def sides_without_torques(
        self, singularities: Sequence[Singularity], sides: np.ndarray
    ) -> np.ndarray:
        """The ``sides`` a tick would return (:func:`sided_singularities`), without torques."""
        return sided_singularities(singularities, sides)[1]

    def held_without_torques(self, singularities: Sequence[Singularity]) -> np.ndarray | None:
        """When no singularity has a positive strategy weight (|sᵢ| ≥ εᵢ for all), the
        tick's held directions are each Type 2 (or unclassified) direction's current
        axis (zeros for Type 1), independent of the held input and of the desired
        motion; else None."""
        beta = self.config.gains.blend
        held = np.zeros((len(singularities), 3))
        for i, s in enumerate(singularities):
            if blend_weight(s.measure, s.epsilon, beta) > 0.0:
                return None
            if s.type != 1:  # 2, or 0 (not classified)
                held[i] = s.axis
        return held


def _no_type1_targets(name: str, p_d: Any, v_d: Any, a_d: Any, posture: float) -> None:
    return None
