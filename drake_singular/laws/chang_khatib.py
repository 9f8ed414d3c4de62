"""The control strategy at singularities (Chang & Khatib 1995, section 4) as plain functions.

Per control tick, given the plant terms (A, b, g, J, J̇v), the singularities of the
model and the desired motion, :func:`singularity_torques` returns the joint torques:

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

import itertools
import math
from dataclasses import dataclass, field, fields

import numpy as np

from drake_singular.opspace import (
    OpSpaceTerms,
    Task,
    mass_matrix_inverse,
    osc_torques,
    prioritized_torques,
)
from drake_singular.singularities import ROTATIONAL, TRANSLATIONAL, Singularity, singular_frame


@dataclass
class ControllerGains:
    """Gains of :class:`~drake_singular.systems.controller.SingularityController`.

    Task-space gains act on accelerations (the controller multiplies by Λ), so they
    are per unit mass: kp in 1/s², kd in 1/s. The defaults give a critically damped
    20 rad/s task bandwidth, well below the 1 kHz control rate.

    Attributes:
        kp_position, kd_position: wrist-centre position (1/s², 1/s).
        kp_orientation, kd_orientation: orientation, error as a rotation vector.
        kp_measure, kd_measure: Type 1 measure sᵢ as a task coordinate.
        kp_direction, kd_direction: Type 2 singular-direction task.
        kd_null: joint damping (1/s) in the null space left over by every task.
        blend: β in (0, 1): the singular strategy is fully on for |sᵢ| ≤ β εᵢ and
            blends into full operational-space control up to |sᵢ| = εᵢ.
        max_measure_accel: bound on the desired |s̈ᵢ| per unit |∂sᵢ/∂q| (rad/s²).
        turn_angular_speed, turn_linear_speed: a Type 2 direction starts turning when
            the demanded motion along it exceeds this (rad/s, m/s), fully at twice it.
        max_catchup_angular, max_catchup_linear: bound on the task speed (rad/s, m/s)
            the error terms may ask for (velocity saturation).
        max_turn_rate: bound on the rate (rad/s) at which a Type 2 direction is turned.
        max_measure_rate: bound on the desired |ṡᵢ| of a Type 1 measure, per unit
            |∂sᵢ/∂q| (rad/s), so leaving a singularity never asks for more joint speed.
    """

    kp_position: float = 400.0
    kd_position: float = 40.0
    kp_orientation: float = 400.0
    kd_orientation: float = 40.0
    kp_measure: float = 400.0
    kd_measure: float = 40.0
    kp_direction: float = 100.0
    kd_direction: float = 20.0
    kd_null: float = 20.0
    blend: float = 0.5
    max_measure_rate: float = 2.0
    max_measure_accel: float = 20.0
    turn_angular_speed: float = 0.02
    max_turn_rate: float = 2.0
    max_catchup_angular: float = 1.0
    max_catchup_linear: float = 0.25
    turn_linear_speed: float = 0.003

    def validate(self) -> "ControllerGains":
        for f in fields(self):
            val = getattr(self, f.name)
            try:
                val = float(val)
            except (TypeError, ValueError):
                raise ValueError(
                    f"ControllerGains.{f.name} must be a number, got {val!r}"
                ) from None
            if not math.isfinite(val) or val <= 0:
                raise ValueError(f"ControllerGains.{f.name} must be finite and > 0, got {val!r}")
        if not self.blend < 1.0:
            raise ValueError(f"ControllerGains.blend must be in (0, 1), got {self.blend!r}")
        return self


def rotation_error(R_desired: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Rotation vector (axis·angle, rad, in W) of R_desired Rᵀ."""
    Re = R_desired @ R.T
    cos = np.clip((np.trace(Re) - 1.0) / 2.0, -1.0, 1.0)
    angle = math.acos(cos)
    w = np.array([Re[2, 1] - Re[1, 2], Re[0, 2] - Re[2, 0], Re[1, 0] - Re[0, 1]])
    if angle < 1e-6:
        return 0.5 * w
    if math.pi - angle < 1e-4:
        # Near π: axis from the symmetric part.
        B = 0.5 * (Re + np.eye(3))
        k = int(np.argmax(np.diag(B)))
        axis = B[:, k] / math.sqrt(max(B[k, k], 1e-16))
        if axis @ w < 0:
            axis = -axis
        return angle * axis / np.linalg.norm(axis)
    return angle / (2.0 * math.sin(angle)) * w


def pose_error(X_desired, X) -> np.ndarray:
    """Task error ``[rotation vector; position]`` in W (rad, m)."""
    e = np.empty(6)
    e[:3] = rotation_error(X_desired.rotation().matrix(), X.rotation().matrix())
    e[3:] = X_desired.translation() - X.translation()
    return e


def blend_weight(measure: float, epsilon: float, beta: float) -> float:
    """0 for |s| ≥ ε, 1 for |s| ≤ βε, C¹ smoothstep between."""
    x = (epsilon - abs(measure)) / ((1.0 - beta) * epsilon)
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    return x * x * (3.0 - 2.0 * x)


@dataclass
class TickResult:
    """What one control tick computed (all in SI units, W frame)."""

    tau: np.ndarray  # generalized forces after clipping (n)
    tau_unclipped: np.ndarray
    clipped: np.ndarray  # 0/1 per joint
    task_error: np.ndarray  # [rotation vector; position] (6)
    measures: np.ndarray
    active: np.ndarray
    weights: np.ndarray
    directions: np.ndarray  # k×6
    held: np.ndarray  # k×3, Type 2 directions to hold (zeros for Type 1)
    finite: bool = True
    fault: bool = False  # set by the controller when a bad input was replaced


@dataclass
class StrategyConfig:
    gains: ControllerGains = field(default_factory=ControllerGains)
    postures: dict = field(default_factory=dict)  # name -> +1/-1 when leaving sᵢ = 0
    dt: float = 1e-3  # control period (s)
    # Task rows of [ω; v] that are not controlled (e.g. ωx, ωy, vz of a planar arm):
    # deleted from the task like a singular direction, with no strategy of their own.
    excluded_rows: tuple = ()


def _type2_target(
    s: Singularity, held: np.ndarray, demand: np.ndarray, turn_speed: float, max_step: float
) -> np.ndarray:
    """(target, alpha, d_perp): the direction the Type 2 singular direction should
    take (unit, W), how much it is turning (0…1), and the unit part of the demanded
    motion orthogonal to it (or None).

    Hold the direction it had on entering the neighbourhood; when the demanded
    motion ``demand`` (rad/s or m/s) has a component along it, turn it orthogonal to
    that motion first (paper §4.1). The switch between holding and turning is a
    smoothstep in |c·demand| / ``turn_speed``, and the target moves from the held
    direction by at most ``max_step`` (rad) per tick, so it never jumps.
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
    if turn @ base < 0:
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


def _per_row(angular: float, linear: float) -> np.ndarray:
    """[a, a, a, l, l, l] (np.r_ costs ~20 µs a call; this ~1 µs)."""
    return np.array((angular, angular, angular, linear, linear, linear), dtype=float)


def desired_task_acceleration(terms: OpSpaceTerms, X_desired, V_desired, A_desired, gains):
    """(e, F*): the pose error ``[rotation vector; position]`` (rad, m) and the desired
    task acceleration F* = ẍ_d + K_v (ẋ_d + sat(K_p/K_v e) − ẋ) (rad/s², m/s²), in W.

    The error-driven part is velocity-saturated (Khatib 1987): a large error is caught
    up at a bounded task speed (``max_catchup_*``) instead of a burst.
    """
    e = pose_error(X_desired, terms.X_WE)
    Kp = _per_row(gains.kp_orientation, gains.kp_position)
    Kd = _per_row(gains.kd_orientation, gains.kd_position)
    catchup = (Kp / Kd) * e
    for blk, vmax in (
        (slice(0, 3), gains.max_catchup_angular),
        (slice(3, 6), gains.max_catchup_linear),
    ):
        c = catchup[blk]
        nrm = math.sqrt(float(c @ c))  # = np.linalg.norm, without its overhead
        if nrm > vmax:
            catchup[blk] *= vmax / nrm
    return e, A_desired + Kd * (V_desired + catchup - terms.V_WE)


def _type1_rate_targets(s: Singularity, V_desired, catchup, gains, dt):
    """(s_d, ṡ_d, s̈_d) on the + side for a Type 1 singularity without a map from the
    task to sᵢ (the generic model): rate control (paper §4.2).

    The demanded motion along the direction (commanded twist plus the saturated error
    term) either points where null-space motion can take the operational point
    (``reach_sign``): leave the singularity at a rate that grows with the demand, up to
    ``max_measure_rate``; or beyond it: drive sᵢ to 0. With no demand, hold sᵢ.
    """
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


def singularity_torques(
    terms: OpSpaceTerms,
    v: np.ndarray,
    sings: "list[Singularity]",
    X_desired,
    V_desired: np.ndarray,
    A_desired: np.ndarray,
    held: np.ndarray,
    config: StrategyConfig,
    type1_targets,
    effort_limits: np.ndarray,
) -> TickResult:
    """One control tick of the strategy (see the module docstring).

    Args:
        terms: plant terms at the current state.
        v: generalized velocities (rad/s).
        sings: the model's singularities at this state, in model order.
        X_desired, V_desired, A_desired: desired pose, twist ``[ω; v]`` and spatial
            acceleration ``[α; a]`` of the operational point, in W.
        held: k×3 directions held by Type 2 singularities (zeros if none yet).
        config: gains and postures.
        type1_targets: callable(name, p_d, v_d, a_d, posture) -> (s_d, ṡ_d, s̈_d) or None.
        effort_limits: |τᵢ| limits (N·m), generalized-force order.
    """
    gains = config.gains
    n = v.shape[0]
    k = len(sings)
    A, b, g, J, Jdotv = terms.A, terms.b, terms.g, terms.J, terms.Jdotv
    V = terms.V_WE
    Kd = _per_row(gains.kd_orientation, gains.kd_position)
    e, Fstar = desired_task_acceleration(terms, X_desired, V_desired, A_desired, gains)

    measures = np.array([s.measure for s in sings])
    active = np.array([1.0 if s.active else 0.0 for s in sings])
    weights = np.array([blend_weight(s.measure, s.epsilon, gains.blend) for s in sings])
    directions = np.array([s.direction for s in sings]).reshape(k, 6)
    new_held = np.zeros((k, 3))
    fade = np.zeros(6)  # correction of F* by the Type 2 strategies (see below)

    # Strategy tasks for each singularity that may be treated as singular.
    strategy_tasks = {}
    for i, s in enumerate(sings):
        if weights[i] <= 0.0:
            new_held[i] = s.axis if s.type == 2 else 0.0
            continue
        if s.type == 1:
            tgt = type1_targets(s.name, X_desired.translation(), V_desired[3:], A_desired[3:], 1.0)
            if tgt is None:
                catchup = (Fstar - A_desired) / Kd + terms.V_WE - V_desired
                tgt = _type1_rate_targets(s, V_desired, catchup, gains, config.dt)
            # The targets are odd in the posture sign. Keep the side the arm is on,
            # unless the desired motion leaves sᵢ = 0 (ṡ_d > 0 on the + side) from
            # within 0.1 ε of it: then the requested posture picks the side (§4.2).
            leaving = tgt[1] > 0.0 and abs(s.measure) < 0.1 * s.epsilon
            if leaving or s.measure == 0.0:
                sign = float(config.postures.get(s.name, 1.0))
            else:
                sign = 1.0 if s.measure > 0 else -1.0
            tgt = (sign * tgt[0], sign * tgt[1], sign * tgt[2])
            s_d, sd_d, sdd_d = tgt
            rate_max = gains.max_measure_rate * float(np.linalg.norm(s.gradient))
            sd_d = float(np.clip(sd_d, -rate_max, rate_max))
            # s_d ∝ √(distance to the lock), so s̈_d grows without bound as s_d → 0:
            # bound it (joint acceleration per unit |∂sᵢ/∂q|), and fade the bound to
            # 0 within 0.1 εᵢ of the lock so the feedforward starts and ends smoothly.
            acc_max = gains.max_measure_accel * float(np.linalg.norm(s.gradient))
            acc_max *= min(1.0, abs(s_d) / (0.1 * s.epsilon))
            sdd_d = float(np.clip(sdd_d, -acc_max, acc_max))
            if sd_d * s_d < 0.0:
                # Approaching the lock: fade the rate too, so a target that reaches or
                # crosses full reach mid-motion (s_d clamped at 0) does not step it.
                sd_d *= min(1.0, abs(s_d) / (0.1 * s.epsilon))
            s_dot = float(s.gradient @ v)
            xdd = sdd_d + gains.kd_measure * (sd_d - s_dot) + gains.kp_measure * (s_d - s.measure)
            strategy_tasks[i] = [
                Task(s.gradient.reshape(1, n), np.array([xdd]), np.array([s.measure_bias]))
            ]
        else:
            if s.kind == ROTATIONAL:
                demand = V_desired[:3]
                turn_speed = gains.turn_angular_speed
            else:
                demand = V_desired[3:]
                turn_speed = gains.turn_linear_speed
            # Only the *commanded* motion (the trajectory's twist) turns c: an error
            # along c alone would make c chase its own error with large internal
            # motions, which holding c is there to prevent (§4.1).
            target, alpha, d_perp = _type2_target(
                s, held[i], demand, turn_speed, gains.max_turn_rate * config.dt
            )
            new_held[i] = target
            c = s.axis
            Jc = s.direction_jacobian
            err = target - (c @ target) * c  # ⟂ c, magnitude sin(angle to target)
            cdd = gains.kp_direction * err - gains.kd_direction * (Jc @ v)
            strategy_tasks[i] = [Task(Jc, cdd, np.zeros(3), rcond=1e-6)]
            # Turn first, then move (§4.1). Inside the neighbourhood the along-c part
            # of F* is faded, so no subset that still controls c is asked to move
            # along it. For a rotational c (the wrist), while turning, the demanded
            # motion along d⊥ (its part orthogonal to c) is withheld too (only
            # damping stays): executing it rotates q5 and leaves the lock before c
            # is orthogonal, with an error only the lost direction can correct. A
            # translational c (overhead) leaves its lock by the in-plane motion
            # itself, and withholding it only adds lag (sweep: 3.5-11 → 2.2-9 mm).
            blk = slice(0, 3) if s.kind == ROTATIONAL else slice(3, 6)
            kd = Kd[blk][0]
            damp = -kd * V[blk]
            withhold = weights[i] * alpha if s.kind == ROTATIONAL else 0.0
            for axis_, amount in ((s.axis, weights[i]), (d_perp, withhold)):
                if axis_ is None or amount == 0.0:
                    continue
                along = (Fstar[blk] - damp) @ axis_
                fade[blk] -= amount * along * axis_
    Fstar = Fstar + fade
    candidates = [i for i in range(k) if weights[i] > 0.0]
    tau = None
    if not candidates and not config.excluded_rows and J.shape[0] == n:
        # Outside every neighbourhood with a square task: plain OSC. (The general path
        # below gives the same: its damping level has no null space left.)
        try:
            tau = osc_torques(A, b, J, Fstar, Jdotv)
        except np.linalg.LinAlgError:
            tau = None
    if tau is None:
        tau = _blended_torques(
            A, b, J, Jdotv, Fstar, v, sings, weights, candidates, strategy_tasks, config
        )
    tau = tau + g
    finite = bool(np.isfinite(tau).all())
    if not finite:
        # Never emit NaN: fall back to gravity compensation and joint damping.
        tau = g - gains.kd_null * (A @ v)
    tau_unclipped = tau.copy()
    tau = np.clip(tau, -effort_limits, effort_limits)
    clipped = (np.abs(tau_unclipped) > effort_limits).astype(float)
    return TickResult(
        tau=tau,
        tau_unclipped=tau_unclipped,
        clipped=clipped,
        task_error=e,
        measures=measures,
        active=active,
        weights=weights,
        directions=directions,
        held=new_held,
        finite=finite,
    )


def _blended_torques(A, b, J, Jdotv, Fstar, v, sings, weights, candidates, strategy_tasks, config):
    """Σ_S w_S Γ(S) over the subsets S of the candidate singularities (gravity excluded)."""
    n = v.shape[0]
    damping = Task(np.eye(n), -config.gains.kd_null * v, np.zeros(n), rcond=1e-9)
    excluded_dirs = [np.eye(6)[r] for r in config.excluded_rows]
    excluded_kinds = [ROTATIONAL if r < 3 else TRANSLATIONAL for r in config.excluded_rows]
    tau = np.zeros(n)
    Ainv = mass_matrix_inverse(A)  # one factorization for every subset
    for r in range(len(candidates) + 1):
        for S in itertools.combinations(candidates, r):
            wS = 1.0
            for i in candidates:
                wS *= weights[i] if i in S else (1.0 - weights[i])
            if wS < 1e-12:
                continue
            order = sorted(S, key=lambda i: (sings[i].type, i))
            if S or config.excluded_rows:
                U, E = singular_frame(
                    excluded_dirs + [sings[i].direction for i in order],
                    excluded_kinds + [sings[i].kind for i in order],
                )
            exact = not S and not config.excluded_rows
            if exact:  # the singular frame is the identity: the full task as it is
                tasks = [Task(J, Fstar, Jdotv, rcond=0.0)]
            else:
                tasks = [Task(E.T @ J, E.T @ Fstar, E.T @ Jdotv, rcond=1e-10)]
            for i in order:
                tasks.extend(strategy_tasks[i])
            tasks.append(damping)
            tau += wS * prioritized_torques(A, b, tasks, Ainv=Ainv)
    return tau
