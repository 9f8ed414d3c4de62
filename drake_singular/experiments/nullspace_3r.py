"""The paper's first experiment (Chang & Khatib 1995, Figs. 1–2): null-space motion of a 3R arm.

A planar 3R arm (horizontal plane, so gravity does no work) holds the position of its
end-effector E (origin of body ``ee``, the tip of ``link3``) with operational-space
control of the 2-D task (x, y in the world frame W), while an undamped attractive
posture potential ``V₀ = ½ k₀ ‖q − q_post‖²`` drives the one-dimensional null space
through the torque of paper eq. 5 without dissipation, ``Γ₀ = −A ∇V₀ = −A k₀ (q − q_post)``.
``q_post`` is the posture with E at the held position and the last link turned by
0.5 rad from the start; the arm starts at rest, so with no dissipation the null space
keeps swinging about ``q_post`` (about 1 rad peak-to-peak).

The null-space torque is projected once with the dynamically consistent projector
``Nᵀ = I − Jᵀ J̄ᵀ`` (``"dyn"``) and once with the pseudo-inverse one ``I − Jᵀ J⁺ᵀ``
(``"pinv"``). With J̄ the null-space motion causes no task acceleration and E stays put
up to the time discretization of the plant (first order in the time step: 0.03 mm at
1 ms with the defaults, 0.015 mm at 0.5 ms); with J⁺ the coupling forces move E by
about 33 mm whatever the step, and only the task stiffness Kp limits how far.

Null-space coordinate: with the position of E held, the self-motion of the arm is
one-dimensional and is parametrized by φ = q1 + q2 + q3, the absolute orientation
of the last link in W (rad). The "swing" of a run is the peak-to-peak of φ.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem, ValueProducer
from pydrake.systems.primitives import LogVectorOutput

from drake_singular.opspace import (
    dynamically_consistent_inverse,
    lambda_,
    mu,
    null_space_projector,
    pinv_null_space_projector,
)
from drake_singular.robots import PLANAR_3R_JOINT_NAMES, add_planar_3r

PROJECTORS = ("dyn", "pinv")


class NullSpaceDemoController(LeafSystem):
    """Operational-space position control of a point plus a projected null-space torque.

    .. pydrake_system::

        name: NullSpaceDemoController
        input_ports:
        - estimated_state
        output_ports:
        - actuation

    With ``x`` the position of point E (origin of ``frame_E``) along the world axes
    ``task_axes``, ``J`` (m×n) the matching rows of its translational Jacobian in W and
    ``A, b, g`` the plant's mass matrix, Coriolis and gravity terms, the generalized
    force is (paper eqs. 3–5)::

        F* = Kp (x_d − x) − Kv ẋ
        Γ  = Jᵀ (Λ F* + μ) + Nᵀ Γ₀ + g,        Γ₀ = −A k₀ (q − q_post)

    with ``Λ = (J A⁻¹ Jᵀ)⁻¹``, ``μ = J̄ᵀ b − Λ J̇v`` and ``Nᵀ = I − Jᵀ J̄ᵀ`` for
    ``projector="dyn"`` or ``Nᵀ = I − Jᵀ J⁺ᵀ`` for ``projector="pinv"``. Γ₀ has no
    dissipation (the paper's Figs. 1–2). Gravity is compensated in full (``+g``,
    since ``Jᵀ p + Nᵀ g = g`` only holds for the dynamically consistent Nᵀ); for
    the horizontal 3R arm g = 0. ``actuation`` is Γ mapped to the plant's actuators.

    The controller's plant Context lives in a cache entry keyed on
    ``estimated_state``, so the system works with cloned contexts.

    Args:
        plant: the controller's model, a finalized ``MultibodyPlant`` (float) with one
            actuator per velocity (e.g. from :func:`drake_singular.add_planar_3r`).
        projector: ``"dyn"`` (dynamically consistent) or ``"pinv"`` (pseudo-inverse).
        frame_E: the frame whose origin is the operational point E.
        x_desired: desired position of E along ``task_axes`` in W (m).
        q_posture: q_post, the minimum of the posture potential (rad), size n.
        kp: task stiffness Kp per unit task mass (1/s²).
        kv: task damping Kv per unit task mass (1/s).
        k_posture: k₀ of the posture potential (1/s²); 0 switches Γ₀ off.
        task_axes: the world axes (0 = x, 1 = y, 2 = z) of the position task.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        *,
        projector: str = "dyn",
        frame_E: Frame,
        x_desired,
        q_posture,
        kp: float,
        kv: float,
        k_posture: float,
        task_axes=(0, 1),
    ):
        super().__init__()
        if not isinstance(plant, MultibodyPlant) or not plant.is_finalized():
            raise ValueError("plant must be a finalized MultibodyPlant (float)")
        if projector not in PROJECTORS:
            raise ValueError(f"projector must be one of {PROJECTORS}, got {projector!r}")
        if not isinstance(frame_E, Frame):
            raise ValueError(f"frame_E must be a Frame of plant, got {type(frame_E).__name__}")
        n = plant.num_velocities()
        if plant.num_positions() != n:
            raise ValueError("plant must have q̇ = v (revolute/prismatic joints only)")
        B = plant.MakeActuationMatrix()
        if B.shape != (n, n) or not np.array_equal(B @ B.T, np.eye(n)):
            raise ValueError("plant must have exactly one actuator per velocity")
        task_axes = tuple(int(a) for a in task_axes)
        if (
            not task_axes
            or any(a not in (0, 1, 2) for a in task_axes)
            or len(set(task_axes)) != len(task_axes)
        ):
            raise ValueError(f"task_axes must be distinct world axes in (0, 1, 2), got {task_axes}")
        if len(task_axes) > n:
            raise ValueError(f"a {len(task_axes)}-D task needs at least that many joints (n = {n})")
        x_desired = np.asarray(x_desired, dtype=float).reshape(-1)
        if x_desired.shape != (len(task_axes),):
            raise ValueError(f"x_desired must have {len(task_axes)} entries, got {x_desired.size}")
        q_posture = np.asarray(q_posture, dtype=float).reshape(-1)
        if q_posture.shape != (n,):
            raise ValueError(f"q_posture must have {n} entries, got {q_posture.size}")
        if not (kp > 0 and kv > 0 and k_posture >= 0):
            raise ValueError(f"need kp > 0, kv > 0, k_posture >= 0; got {kp}, {kv}, {k_posture}")
        if not all(np.isfinite([kp, kv, k_posture])) or not np.all(np.isfinite(x_desired)):
            raise ValueError("gains and x_desired must be finite")

        self._plant = plant
        self._frame_E = frame_E
        self._projector = projector
        self._rows = [3 + a for a in task_axes]  # translational rows of [ω; v]
        self._axes = list(task_axes)
        self._x_d = x_desired
        self._q_post = q_posture
        self._kp, self._kv, self._k0 = float(kp), float(kv), float(k_posture)
        self._B = B

        self._state_port = self.DeclareVectorInputPort(
            "estimated_state", plant.num_multibody_states()
        )
        state_ticket = {self.input_port_ticket(self._state_port.get_index())}
        self._plant_context_cache = self.DeclareCacheEntry(
            description="plant context at estimated_state",
            value_producer=ValueProducer(
                allocate=AbstractValue.Make(plant.CreateDefaultContext()).Clone,
                calc=self._CalcPlantContext,
            ),
            prerequisites_of_calc=state_ticket,
        )
        self._actuation_port = self.DeclareVectorOutputPort(
            "actuation",
            plant.num_actuated_dofs(),
            self._CalcActuation,
            prerequisites_of_calc=state_ticket,
        )

    def get_estimated_state_input_port(self):
        return self._state_port

    def get_actuation_output_port(self):
        return self._actuation_port

    def _CalcPlantContext(self, context, abstract_value):
        plant_context = abstract_value.get_mutable_value()
        self._plant.SetPositionsAndVelocities(plant_context, self._state_port.Eval(context))

    def _CalcActuation(self, context, output):
        output.SetFromVector(
            self._B.T @ self.CalcGeneralizedForce(self._plant_context_cache.Eval(context))
        )

    def CalcGeneralizedForce(self, plant_context) -> np.ndarray:
        """Γ (N·m) at the state of ``plant_context`` (a context of the controller's plant)."""
        plant = self._plant
        W = plant.world_frame()
        q = plant.GetPositions(plant_context)
        v = plant.GetVelocities(plant_context)
        A = plant.CalcMassMatrix(plant_context)
        b = plant.CalcBiasTerm(plant_context)
        g = -plant.CalcGravityGeneralizedForces(plant_context)
        origin = np.zeros(3)
        J = plant.CalcJacobianSpatialVelocity(
            plant_context, JacobianWrtVariable.kV, self._frame_E, origin, W, W
        )[self._rows]
        Jdotv = plant.CalcBiasSpatialAcceleration(
            plant_context, JacobianWrtVariable.kV, self._frame_E, origin, W, W
        ).get_coeffs()[self._rows]
        x = self._frame_E.CalcPoseInWorld(plant_context).translation()[self._axes]
        F_star = self._kp * (self._x_d - x) - self._kv * (J @ v)

        Lambda = lambda_(J, A)
        Jbar = dynamically_consistent_inverse(J, A, Lambda=Lambda)
        mu_ = mu(J, A, b, Jdotv, Lambda=Lambda, Jbar=Jbar)
        if self._projector == "dyn":
            NT = null_space_projector(J, A, Jbar=Jbar)
        else:
            NT = pinv_null_space_projector(J)
        Gamma0 = -A @ (self._k0 * (q - self._q_post))
        return J.T @ (Lambda @ F_star + mu_) + NT @ Gamma0 + g


@dataclass
class NullSpace3RConfig:
    """Scenario of :func:`run_nullspace_3r` (SI units).

    The defaults: a task of 3.2 Hz bandwidth, critically damped (Kp = 400 s⁻²,
    Kv = 2√Kp = 40 s⁻¹); a posture "spring" of about 0.64 Hz (k₀ = 16 s⁻², five
    times slower than the task) — ordinary gains for a light arm, well inside its
    effort limits. The start has both elbows bent (far from the stretched, singular
    configurations). q_post is the self-motion posture of the start turned by
    ``posture_offset`` = 0.5 rad in φ (same end-effector position, see
    :func:`self_motion_posture`), so V₀ has its constrained minimum 0.5 rad away and
    the undamped null space swings by about 1 rad peak-to-peak. ``q_posture``, if
    given, replaces that q_post.
    """

    q_start: tuple = (-0.3, 1.4, 1.3)
    posture_offset: float = 0.5
    q_posture: tuple | None = None
    kp: float = 400.0
    kv: float = 40.0
    k_posture: float = 16.0
    time_step: float = 1e-3
    duration: float = 5.0
    projectors: tuple = field(default=PROJECTORS)


def make_planar_3r_plant(time_step: float = 0.0) -> MultibodyPlant:
    """A finalized plant holding only the 3R arm (the controller's model)."""
    plant = MultibodyPlant(time_step)
    add_planar_3r(plant)
    plant.Finalize()
    return plant


def link_lengths_3r(plant: MultibodyPlant) -> list:
    """Lengths (m) of the 3R arm's links, read from the joint origins in the plant.

    Link i runs from joint i to the next joint (joint2, joint3, then the weld of
    body ``ee``), so its length is the offset of that joint's frame on its parent.
    """
    joints = [plant.GetJointByName(n) for n in PLANAR_3R_JOINT_NAMES[1:]]
    ee = plant.GetBodyByName("ee")
    (weld,) = [
        plant.get_joint(i) for i in plant.GetJointIndices() if plant.get_joint(i).child_body() is ee
    ]
    return [
        float(np.linalg.norm(j.frame_on_parent().GetFixedPoseInBodyFrame().translation()))
        for j in joints + [weld]
    ]


def self_motion_posture(plant: MultibodyPlant, q, dphi: float) -> np.ndarray:
    """The posture of the 3R arm with E where it is at ``q`` and φ = q1+q2+q3 turned by ``dphi``.

    Closed-form inverse kinematics of the first two links for the wrist point
    ``p_WE − l3 (cos φ, sin φ)``, keeping the elbow sign of ``q`` (link lengths from
    the plant). Raises ValueError if the wrist point is out of reach.
    """
    l1, l2, l3 = link_lengths_3r(plant)
    q = np.asarray(q, dtype=float)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    frame_E = plant.GetFrameByName("ee")
    p = frame_E.CalcPoseInWorld(context).translation()
    phi = q.sum() + dphi
    w = p[:2] - l3 * np.array([math.cos(phi), math.sin(phi)])
    c2 = (w @ w - l1**2 - l2**2) / (2 * l1 * l2)
    if abs(c2) > 1:
        raise ValueError(f"no posture with φ turned by {dphi} rad: wrist point out of reach")
    q2 = math.copysign(math.acos(c2), q[1])
    q1 = math.atan2(w[1], w[0]) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
    q_new = np.array([q1, q2, phi - q1 - q2])
    plant.SetPositions(context, q_new)
    if np.linalg.norm(frame_E.CalcPoseInWorld(context).translation() - p) > 1e-9:
        raise ValueError("self_motion_posture: the model is not the planar 3R arm it assumes")
    return q_new


def simulate_nullspace_3r(projector: str, config: NullSpace3RConfig) -> dict:
    """One closed-loop run; returns its figures and logs (see :func:`run_nullspace_3r`)."""
    if projector not in PROJECTORS:
        raise ValueError(f"projector must be one of {PROJECTORS}, got {projector!r}")
    if not (config.duration > 0 and math.isfinite(config.duration)):
        raise ValueError(f"duration must be a positive number of seconds, got {config.duration}")
    if not (config.time_step > 0):
        raise ValueError(f"time_step must be > 0 (a discrete plant), got {config.time_step}")

    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=config.time_step)
    plant.set_name("plant")
    add_planar_3r(plant)
    plant.Finalize()

    control_plant = make_planar_3r_plant()
    ctx = control_plant.CreateDefaultContext()
    q0 = np.asarray(config.q_start, dtype=float)
    control_plant.SetPositions(ctx, q0)
    frame_E = control_plant.GetFrameByName("ee")
    p_WE0 = frame_E.CalcPoseInWorld(ctx).translation().copy()
    if config.q_posture is not None:
        q_post = np.asarray(config.q_posture, dtype=float)
    else:
        q_post = self_motion_posture(control_plant, q0, config.posture_offset)

    controller = builder.AddSystem(
        NullSpaceDemoController(
            control_plant,
            projector=projector,
            frame_E=frame_E,
            x_desired=p_WE0[:2],
            q_posture=q_post,
            kp=config.kp,
            kv=config.kv,
            k_posture=config.k_posture,
        )
    )
    controller.set_name(f"controller_{projector}")
    builder.Connect(plant.get_state_output_port(), controller.get_estimated_state_input_port())
    builder.Connect(controller.get_actuation_output_port(), plant.get_actuation_input_port())
    state_log = LogVectorOutput(plant.get_state_output_port(), builder, publish_period=0)
    state_log.set_name("state_log")
    actuation_log = LogVectorOutput(
        controller.get_actuation_output_port(), builder, publish_period=0
    )
    actuation_log.set_name("actuation_log")
    diagram = builder.Build()
    diagram.set_name(f"nullspace_3r_{projector}")

    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(root), q0)
    simulator.Initialize()
    wall = time.perf_counter()
    simulator.AdvanceTo(config.duration)
    wall = time.perf_counter() - wall

    log = state_log.FindLog(root)
    t = log.sample_times().copy()
    n = plant.num_positions()
    q = log.data()[:n].T.copy()
    u = actuation_log.FindLog(root).data().T.copy()
    p_WE = np.empty((len(t), 3))
    for k, qk in enumerate(q):
        control_plant.SetPositions(ctx, qk)
        p_WE[k] = frame_E.CalcPoseInWorld(ctx).translation()
    deviation = np.linalg.norm(p_WE - p_WE0, axis=1)
    phi = q.sum(axis=1)
    limits = [plant.get_joint_actuator(i).effort_limit() for i in plant.GetJointActuatorIndices()]
    return {
        "projector": projector,
        "max_ee_deviation_m": float(deviation.max()),
        "rms_ee_deviation_m": float(np.sqrt(np.mean(deviation**2))),
        "null_space_swing_rad": float(phi.max() - phi.min()),
        "max_abs_actuation_Nm": [float(x) for x in np.abs(u).max(axis=0)],
        "effort_limits_Nm": [float(x) for x in limits],
        "duration_s": float(t[-1]),
        "time_step_s": float(config.time_step),
        "num_steps": int(len(t) - 1),
        "wall_time_s": float(wall),
        "t": t,
        "q": q,
        "phi": phi,
        "p_WE": p_WE,
        "p_WE_desired": p_WE0,
        "q_posture": q_post,
        "actuation": u,
        "link_lengths": link_lengths_3r(plant),
        "config": asdict(config),
    }


def run_nullspace_3r(
    duration: float = 5.0, config: NullSpace3RConfig | None = None, **overrides
) -> dict:
    """Runs the experiment with each projector and returns ``{projector: run}``.

    Each run is a dict with figures ``max_ee_deviation_m`` (max ‖p_WE(t) − p_WE(0)‖, m),
    ``rms_ee_deviation_m``, ``null_space_swing_rad`` (peak-to-peak of φ = q1+q2+q3),
    ``max_abs_actuation_Nm`` (per actuator), ``effort_limits_Nm``, ``duration_s``,
    ``time_step_s``, ``num_steps``, ``wall_time_s``, and logs: ``t`` (N), ``q`` (N×3, rad),
    ``phi`` (N), ``p_WE`` (N×3, m, position of E in W), ``p_WE_desired`` (3),
    ``actuation`` (N×3, N·m), ``link_lengths`` (3, m, read from the plant).

    Args:
        duration: simulated time (s).
        config: the scenario; default :class:`NullSpace3RConfig`.
        overrides: fields of the config to replace (e.g. ``kp=900.0``).
    """
    config = NullSpace3RConfig(
        **{**asdict(config or NullSpace3RConfig()), "duration": duration, **overrides}
    )
    return {p: simulate_nullspace_3r(p, config) for p in config.projectors}


def figures(results: dict) -> dict:
    """The JSON-serializable figures of ``run_nullspace_3r``'s results (no logs)."""
    out = {}
    for projector, run in results.items():
        out[projector] = {k: v for k, v in run.items() if not isinstance(v, np.ndarray)}
    if "dyn" in results and "pinv" in results:
        out["deviation_ratio_pinv_over_dyn"] = (
            results["pinv"]["max_ee_deviation_m"] / results["dyn"]["max_ee_deviation_m"]
        )
    return out


def nullspace_3r_add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``drake-singular nullspace-3r``."""
    parser.add_argument("--json", type=Path, metavar="PATH", help="write the figures as JSON here")
    parser.add_argument(
        "--plot", type=Path, metavar="PATH", help="write the figure (PNG, PDF, …) here"
    )
    parser.add_argument(
        "--duration", type=float, default=5.0, metavar="S", help="simulated time in s (default 5)"
    )


def _check_output_path(path: Path | None, option: str) -> None:
    from drake_singular.cli import UsageError

    if path is None:
        return
    if path.is_dir():
        raise UsageError(f"{option} {path}: is a directory")
    if not path.parent.is_dir():
        raise UsageError(f"{option} {path}: directory {path.parent} does not exist")


def nullspace_3r_cli(args: argparse.Namespace) -> int:
    """``drake-singular nullspace-3r``: runs both projectors, prints and writes the figures."""
    from drake_singular.cli import UsageError

    if not (math.isfinite(args.duration) and args.duration > 0):
        raise UsageError(f"--duration must be a positive number of seconds, got {args.duration}")
    _check_output_path(args.json, "--json")
    _check_output_path(args.plot, "--plot")
    if args.plot is not None:  # import before the simulation, so a broken install fails fast
        from drake_singular.viz.plots import plot_nullspace_3r
    results = run_nullspace_3r(duration=args.duration)
    summary = figures(results)
    for projector in PROJECTORS:
        run = results[projector]
        print(
            f"{projector:>4}: max end-effector deviation {run['max_ee_deviation_m'] * 1e3:.4f} mm, "
            f"null-space swing {run['null_space_swing_rad']:.3f} rad"
        )
    print(f"ratio pinv/dyn: {summary['deviation_ratio_pinv_over_dyn']:.1f}")
    if args.json is not None:
        args.json.write_text(json.dumps(summary, indent=2) + "\n")
        print(f"wrote {args.json}")
    if args.plot is not None:
        plot_nullspace_3r(results, args.plot)
        print(f"wrote {args.plot}")
    return 0
