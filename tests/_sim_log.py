"""A real (if simple) simulation log of the PUMA 560, for the replay and plot tests.

The arm follows a smooth joint-space path with Drake's InverseDynamicsController;
the path takes q5 (the wrist) through 0, so the wrist measure crosses its ε band.
The log has the layout the scenario runner produces (see ``make_puma_log``); the
singularity measures and directions are computed here in the simplest closed form,
independent of the library's own singularity code.
"""

from __future__ import annotations

import functools

import numpy as np
from _robots import puma_dh
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_singular.robots import add_puma560, joint_effort_limits

TIME_STEP = 1e-3
DURATION = 1.5
# DH constants used by the closed-form measures (m), read from the model file.
_DH = puma_dh()
A2, A3, D4 = _DH.a2, _DH.a3, _DH.d4
EPSILONS = (0.04, 0.04, 0.1)
MEASURE_NAMES = ("elbow", "overhead", "wrist")

#: Knots of the commanded joint path (rad); q5 goes from +0.6 through 0 to -0.5.
Q_KNOTS = np.array(
    [
        [0.0, 0.70, -2.90, 0.0, 0.60, 0.0],
        [0.4, 0.55, -2.70, 0.4, 0.05, 0.5],
        [0.7, 0.45, -2.55, 0.7, -0.50, 0.9],
    ]
).T
T_KNOTS = np.array([0.0, 0.75, DURATION])


def _unit(x: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(x)
    return x / n if n > 1e-12 else np.zeros_like(x)


def _measures(q: np.ndarray) -> np.ndarray:
    """(elbow, overhead, wrist) measures: m, m, dimensionless."""
    q2, q3, q5 = q[1], q[2], q[4]
    s_e = D4 * np.cos(q3) + A3 * np.sin(q3)
    s_o = A2 * np.cos(q2) + A3 * np.cos(q2 + q3) - D4 * np.sin(q2 + q3)
    s_w = np.sin(q5)
    return np.array([s_e, s_o, s_w])


def _directions(plant: MultibodyPlant, context) -> np.ndarray:
    """Unit [ω; v] singular directions (3×6) in world at the current plant state."""

    def axis_W(body: str) -> np.ndarray:
        # Each link's body frame has its z along the joint axis that moves it.
        return plant.GetBodyByName(body).EvalPoseInWorld(context).rotation().matrix()[:, 2]

    def origin_W(body: str) -> np.ndarray:
        return plant.GetBodyByName(body).EvalPoseInWorld(context).translation()

    zero = np.zeros(3)
    # Elbow: the arm cannot stretch further along the shoulder → wrist line.
    elbow = np.concatenate([zero, _unit(origin_W("link6") - origin_W("link2"))])
    # Overhead: joint 1 no longer moves the wrist sideways, normal to the arm plane.
    overhead = np.concatenate([zero, axis_W("link2")])
    # Wrist: z3 ∥ z5, the rotation about z3 × z4 is lost.
    wrist = np.concatenate([_unit(np.cross(axis_W("link4"), axis_W("link5"))), zero])
    return np.stack([elbow, overhead, wrist])


@functools.lru_cache(maxsize=1)
def _cached_log() -> dict:
    return _simulate()


def make_puma_log() -> dict:
    """Simulates the PUMA for 1.5 s and returns the log dict (a fresh copy each call).

    Keys: ``t`` (N,), ``q``/``v``/``tau`` (N,6), ``p_WE``/``p_WE_desired`` (N,3),
    ``R_WE``/``R_WE_desired`` (N,3,3) at the wrist centre (origin of ``link6``),
    ``measures``/``active`` (N,3), ``directions`` (N,3,6), ``measure_names``,
    ``epsilons``, ``effort_limits``, and the strings ``robot``, ``scenario``,
    ``controller``.
    """
    return {key: np.copy(value) for key, value in _cached_log().items()}


def _simulate() -> dict:
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=TIME_STEP)
    plant.set_name("plant")
    scene_graph.set_name("scene_graph")
    add_puma560(plant)
    plant.Finalize()

    controller_plant = MultibodyPlant(time_step=0.0)
    add_puma560(controller_plant)
    controller_plant.Finalize()

    n = plant.num_positions()
    path = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
        T_KNOTS, Q_KNOTS, np.zeros(n), np.zeros(n)
    )
    state_source = builder.AddSystem(TrajectorySource(path, output_derivative_order=1))
    state_source.set_name("desired_state_source")
    accel_source = builder.AddSystem(TrajectorySource(path.derivative(2)))
    accel_source.set_name("desired_acceleration_source")
    controller = builder.AddSystem(
        InverseDynamicsController(
            controller_plant,
            kp=np.full(n, 100.0),
            ki=np.full(n, 1.0),
            kd=np.full(n, 20.0),
            has_reference_acceleration=True,
        )
    )
    controller.set_name("inverse_dynamics_controller")
    builder.Connect(plant.get_state_output_port(), controller.GetInputPort("estimated_state"))
    builder.Connect(state_source.get_output_port(), controller.GetInputPort("desired_state"))
    builder.Connect(accel_source.get_output_port(), controller.GetInputPort("desired_acceleration"))
    builder.Connect(controller.GetOutputPort("actuation"), plant.get_actuation_input_port())
    state_log = LogVectorOutput(plant.get_state_output_port(), builder, publish_period=TIME_STEP)
    state_log.set_name("state_logger")
    tau_log = LogVectorOutput(
        controller.GetOutputPort("actuation"), builder, publish_period=TIME_STEP
    )
    tau_log.set_name("actuation_logger")
    diagram = builder.Build()
    diagram.set_name("puma_joint_space_sim")

    context = diagram.CreateDefaultContext()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(context), Q_KNOTS[:, 0])
    simulator = Simulator(diagram, context)
    simulator.AdvanceTo(DURATION)

    states = state_log.FindLog(context)
    taus = tau_log.FindLog(context)
    t = states.sample_times()
    x = states.data().T
    tau = taus.data().T
    # The two loggers sample the same steps; align defensively on the state times.
    tau = np.stack([np.interp(t, taus.sample_times(), tau[:, i]) for i in range(n)], axis=1)
    q, v = x[:, :n], x[:, n:]

    fk_plant = controller_plant
    fk_context = fk_plant.CreateDefaultContext()
    E = fk_plant.GetBodyByName("link6")
    N = t.size
    p_WE = np.empty((N, 3))
    R_WE = np.empty((N, 3, 3))
    p_WE_desired = np.empty((N, 3))
    R_WE_desired = np.empty((N, 3, 3))
    measures = np.empty((N, 3))
    directions = np.empty((N, 3, 6))
    q_desired = np.asarray(path.vector_values(t)).T
    for i in range(N):
        fk_plant.SetPositions(fk_context, q_desired[i])
        X = E.EvalPoseInWorld(fk_context)
        p_WE_desired[i], R_WE_desired[i] = X.translation(), X.rotation().matrix()
        fk_plant.SetPositions(fk_context, q[i])
        X = E.EvalPoseInWorld(fk_context)
        p_WE[i], R_WE[i] = X.translation(), X.rotation().matrix()
        measures[i] = _measures(q[i])
        directions[i] = _directions(fk_plant, fk_context)
    epsilons = np.array(EPSILONS)
    return {
        "t": t,
        "q": q,
        "v": v,
        "tau": tau,
        "p_WE_desired": p_WE_desired,
        "R_WE_desired": R_WE_desired,
        "p_WE": p_WE,
        "R_WE": R_WE,
        "measures": measures,
        "active": (np.abs(measures) < epsilons).astype(np.int8),
        "directions": directions,
        "measure_names": np.array(MEASURE_NAMES),
        "epsilons": epsilons,
        "effort_limits": np.array(joint_effort_limits(plant)),
        "robot": np.array("puma560"),
        "scenario": np.array("wrist_pass_joint_space"),
        "controller": np.array("inverse_dynamics_controller"),
    }
