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
up to the time discretization of the plant (an error first order in the time step);
with J⁺ the coupling forces move E whatever the step, and only the task stiffness Kp
limits how far (measured figures: see BUILD_NOTES.md).

Null-space coordinate: with the position of E held, the self-motion of the arm is
one-dimensional and is parametrized by φ = q1 + q2 + q3, the absolute orientation
of the last link in W (rad). The "swing" of a run is the peak-to-peak of φ.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from drake_singular.errors import ConfigurationError
from drake_singular.experiments.nullspace_3r.controller import PROJECTORS, NullSpaceDemoController
from drake_singular.robots import PLANAR_3R_JOINT_NAMES, get_robot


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
    """A finalized plant holding only the 3R arm (the controller's model; ``time_step`` s)."""
    return get_robot("planar_3r").make_plant(time_step)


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


def self_motion_posture(plant: MultibodyPlant, q: np.ndarray, dphi: float) -> np.ndarray:
    """The posture of the 3R arm with E where it is at ``q`` and φ = q1+q2+q3 turned by ``dphi``.

    Closed-form inverse kinematics of the first two links for the wrist point
    ``p_WE − l3 (cos φ, sin φ)``, keeping the elbow sign of ``q`` (link lengths from
    the plant). Raises ConfigurationError if the wrist point is out of reach.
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
        raise ConfigurationError(
            f"no posture with φ turned by {dphi} rad: wrist point out of reach"
        )
    q2 = math.copysign(math.acos(c2), q[1])
    q1 = math.atan2(w[1], w[0]) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
    q_new = np.array([q1, q2, phi - q1 - q2])
    plant.SetPositions(context, q_new)
    if np.linalg.norm(frame_E.CalcPoseInWorld(context).translation() - p) > 1e-9:
        raise ConfigurationError(
            "self_motion_posture: the model is not the planar 3R arm it assumes"
        )
    return q_new


def simulate_nullspace_3r(projector: str, config: NullSpace3RConfig) -> dict:
    """One closed-loop run; returns its figures and logs (see :func:`run_nullspace_3r`)."""
    if projector not in PROJECTORS:
        raise ConfigurationError(f"projector must be one of {PROJECTORS}, got {projector!r}")
    if not (config.duration > 0 and math.isfinite(config.duration)):
        raise ConfigurationError(
            f"duration must be a positive number of seconds, got {config.duration}"
        )
    if not (config.time_step > 0):
        raise ConfigurationError(
            f"time_step must be > 0 (a discrete plant), got {config.time_step}"
        )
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
    controller = NullSpaceDemoController(
        control_plant,
        projector=projector,
        frame_E=frame_E,
        x_desired=p_WE0[:2],
        q_posture=q_post,
        kp=config.kp,
        kv=config.kv,
        k_posture=config.k_posture,
    )
    plant, root, logs, wall = _simulate(controller, projector, q0, config)
    t = logs[0].sample_times().copy()
    q = logs[0].data()[: plant.num_positions()].T.copy()
    u = logs[1].data().T.copy()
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


def _simulate(
    controller: NullSpaceDemoController, projector: str, q0: np.ndarray, config: NullSpace3RConfig
):
    """Simulates the 3R arm (discrete plant + SceneGraph) under ``controller`` from q0 at
    rest; returns (plant, root context, (state log, actuation log), wall time in s)."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=config.time_step)
    plant.set_name("plant")
    get_robot("planar_3r").add(plant)
    plant.Finalize()
    builder.AddSystem(controller)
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
    return plant, root, (state_log.FindLog(root), actuation_log.FindLog(root)), wall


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
