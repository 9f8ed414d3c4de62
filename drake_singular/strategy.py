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

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field, fields

import numpy as np

from drake_singular.opspace import OpSpaceTerms, Task, prioritized_torques
from drake_singular.singularities import ROTATIONAL, Singularity, singular_frame


@dataclass
class ControllerGains:
    """Gains of :class:`~drake_singular.controller.SingularityController`.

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
        turn_angular_speed, turn_linear_speed: a Type 2 direction starts turning when
            the demanded motion along it exceeds this (rad/s, m/s), fully at twice it.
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
    turn_angular_speed: float = 0.05
    turn_linear_speed: float = 0.01

    def validate(self) -> "ControllerGains":
        for f in fields(self):
            val = getattr(self, f.name)
            try:
                val = float(val)
            except (TypeError, ValueError):
                raise ValueError(f"ControllerGains.{f.name} must be a number, got {val!r}") from None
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


def _type2_target(
    s: Singularity, held: np.ndarray, demand: np.ndarray, turn_speed: float
) -> np.ndarray:
    """Direction the Type 2 singular direction should take (unit, W).

    Hold the direction it had on entering the neighbourhood; when the demanded
    motion ``demand`` (rad/s or m/s) has a component along it, turn it orthogonal to
    that motion first (paper §4.1). The switch between holding and turning is a
    smoothstep in |c·demand| / ``turn_speed``, so the target never jumps.
    """
    c = s.axis
    base = held if np.linalg.norm(held) > 0.5 else c
    if base @ c < 0:
        base = -base
    along = abs(float(c @ demand))
    x = min(max(along / turn_speed - 1.0, 0.0), 1.0)  # 0 below turn_speed, 1 above 2×
    alpha = x * x * (3.0 - 2.0 * x)
    if alpha == 0.0:
        return base
    d = demand / np.linalg.norm(demand)
    if s.turn_axis is not None:
        # Null-space motion turns c about turn_axis: aim for the reachable direction ⟂ d.
        turn = np.cross(s.turn_axis, d)
    else:
        turn = base - (base @ d) * d
    nt = float(np.linalg.norm(turn))
    if nt < 1e-6:
        return base
    turn /= nt
    if turn @ base < 0:
        turn = -turn
    target = (1.0 - alpha) * base + alpha * turn
    return target / np.linalg.norm(target)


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
    e = pose_error(X_desired, terms.X_WE)
    V = terms.V_WE
    Kp = np.r_[[gains.kp_orientation] * 3, [gains.kp_position] * 3]
    Kd = np.r_[[gains.kd_orientation] * 3, [gains.kd_position] * 3]
    Fstar = A_desired + Kd * (V_desired - V) + Kp * e

    measures = np.array([s.measure for s in sings])
    active = np.array([1.0 if s.active else 0.0 for s in sings])
    weights = np.array([blend_weight(s.measure, s.epsilon, gains.blend) for s in sings])
    directions = np.array([s.direction for s in sings]).reshape(k, 6)
    new_held = np.zeros((k, 3))

    # Strategy tasks for each singularity that may be treated as singular.
    strategy_tasks = {}
    for i, s in enumerate(sings):
        if weights[i] <= 0.0:
            new_held[i] = s.axis if s.type == 2 else 0.0
            continue
        if s.type == 1:
            if abs(s.measure) > 0.1 * s.epsilon:
                posture = 1.0 if s.measure > 0 else -1.0
            else:
                posture = float(config.postures.get(s.name, 1.0))
            tgt = type1_targets(
                s.name, X_desired.translation(), V_desired[3:], A_desired[3:], posture
            )
            if tgt is None:
                tgt = (0.0, 0.0, 0.0)
            s_d, sd_d, sdd_d = tgt
            rate_max = gains.max_measure_rate * float(np.linalg.norm(s.gradient))
            sd_d = float(np.clip(sd_d, -rate_max, rate_max))
            s_dot = float(s.gradient @ v)
            xdd = sdd_d + gains.kd_measure * (sd_d - s_dot) + gains.kp_measure * (s_d - s.measure)
            strategy_tasks[i] = [
                Task(s.gradient.reshape(1, n), np.array([xdd]), np.array([s.measure_bias]))
            ]
        else:
            if s.kind == ROTATIONAL:
                demand = V_desired[:3] + (gains.kp_orientation / gains.kd_orientation) * e[:3]
                turn_speed = gains.turn_angular_speed
            else:
                demand = V_desired[3:] + (gains.kp_position / gains.kd_position) * e[3:]
                turn_speed = gains.turn_linear_speed
            target = _type2_target(s, held[i], demand, turn_speed)
            new_held[i] = target
            c = s.axis
            Jc = s.direction_jacobian
            err = target - (c @ target) * c
            cdd = gains.kp_direction * err - gains.kd_direction * (Jc @ v)
            strategy_tasks[i] = [Task(Jc, cdd, np.zeros(3), rcond=1e-6)]

    damping = Task(np.eye(n), -gains.kd_null * v, np.zeros(n), rcond=1e-9)
    candidates = [i for i in range(k) if weights[i] > 0.0]
    tau = np.zeros(n)
    for r in range(len(candidates) + 1):
        for S in itertools.combinations(candidates, r):
            wS = 1.0
            for i in candidates:
                wS *= weights[i] if i in S else (1.0 - weights[i])
            if wS < 1e-12:
                continue
            order = sorted(S, key=lambda i: (sings[i].type, i))
            U, E = singular_frame(
                [sings[i].direction for i in order], [sings[i].kind for i in order]
            )
            tasks = [Task(E.T @ J, E.T @ Fstar, E.T @ Jdotv, rcond=0.0 if not S else 1e-10)]
            for i in order:
                tasks.extend(strategy_tasks[i])
            tasks.append(damping)
            tau += wS * prioritized_torques(A, b, tasks)
    tau = tau + g
    finite = bool(np.all(np.isfinite(tau)))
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
