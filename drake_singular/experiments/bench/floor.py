"""The Python floor: a bare operational-space LeafSystem in the same closed loop.

:class:`BareOsc` makes only the Drake calls a tick of ours needs — set the state, then
A, C v, g, J, J̇v and X_WE of the operational point — and does plain OSC
(τ = Jᵀ Λ (ẍ* − J̇v) + C v + g, Λ = (J A⁻¹ Jᵀ + 10⁻⁶ I)⁻¹, ẍ* = ẍ_d + k_d (V_d − J v) + k_p e),
nothing else. Its closed-loop wall time over the C++ InverseDynamicsController's is the
ratio no Python controller of this design can beat (``python_floor_ratio_vs_cpp_idc``).
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput

from drake_singular.laws.tracking import pose_error
from drake_singular.robots import get_robot
from drake_singular.scenarios import Scenario
from drake_singular.systems.trajectory import PoseTrajectorySource

_KV = JacobianWrtVariable.kV
#: Λ = (J A⁻¹ Jᵀ + 1e-6 I)⁻¹: the loop starts at an exact singularity (elbow_wrist_exit)
_DAMPING = 1e-6 * np.eye(6)


class BareOsc(LeafSystem):
    """Plain OSC of frame E's origin (gains k_p = 400, k_d = 40), the controller's input
    ports and an ``actuation`` output; no checks, no singularity handling."""

    def __init__(self, plant: MultibodyPlant, frame_E: object):
        super().__init__()
        self._plant, self._E = plant, frame_E
        self._ctx = plant.CreateDefaultContext()
        n = plant.num_velocities()
        self._x = self.DeclareVectorInputPort("estimated_state", plant.num_positions() + n)
        self._X = self.DeclareAbstractInputPort(
            "X_WE_desired", AbstractValue.Make(RigidTransform())
        )
        self._V = self.DeclareVectorInputPort("V_WE_desired", 6)
        self._A = self.DeclareVectorInputPort("A_WE_desired", 6)
        self._B = plant.MakeActuationMatrix()
        self.DeclareVectorOutputPort("actuation", self._B.shape[1], self._calc)

    def _calc(self, context: object, output: object) -> None:
        plant, pc, E = self._plant, self._ctx, self._E
        x = self._x.Eval(context)
        plant.SetPositionsAndVelocities(pc, x)
        W = plant.world_frame()
        A = plant.CalcMassMatrix(pc)
        b = plant.CalcBiasTerm(pc)
        g = -plant.CalcGravityGeneralizedForces(pc)
        J = plant.CalcJacobianSpatialVelocity(pc, _KV, E, np.zeros(3), W, W)
        Jdotv = plant.CalcBiasSpatialAcceleration(pc, _KV, E, np.zeros(3), W, W).get_coeffs()
        X = plant.CalcRelativeTransform(pc, W, E)
        v = x[plant.num_positions() :]
        e = pose_error(self._X.Eval(context), X)
        xdd = self._A.Eval(context) + 40.0 * (self._V.Eval(context) - J @ v) + 400.0 * e
        AiJt = np.linalg.solve(A, J.T)
        Lam = np.linalg.inv(J @ AiJt + _DAMPING)
        tau = J.T @ (Lam @ (xdd - Jdotv)) + b + g
        output.SetFromVector(self._B.T @ tau)  # type: ignore[attr-defined]


def floor_wall_time(
    scenario: Scenario, q0: np.ndarray, trajectory: object, *, chunk: float = 0.05
) -> float:
    """Wall time (s) of the scenario's plant, from ``q0`` (rad), under :class:`BareOsc`
    following ``trajectory`` (X_WE(t)), with a state and an actuation logger, advanced
    in ``chunk``-s steps (as the C++ IDC run of :mod:`.tick`)."""
    robot = get_robot(scenario.robot)
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(scenario.time_step))
    instance = robot.add(plant, friction=scenario.friction)
    plant.Finalize()
    control_plant = robot.make_plant()
    ctrl = builder.AddSystem(BareOsc(control_plant, control_plant.GetFrameByName(robot.frame)))
    source = builder.AddSystem(PoseTrajectorySource(trajectory))
    builder.Connect(plant.get_state_output_port(instance), ctrl.GetInputPort("estimated_state"))
    for src, dst in (("X_WE", "X_WE_desired"), ("V_WE", "V_WE_desired"), ("A_WE", "A_WE_desired")):
        builder.Connect(source.GetOutputPort(src), ctrl.GetInputPort(dst))
    builder.Connect(ctrl.GetOutputPort("actuation"), plant.get_actuation_input_port(instance))
    LogVectorOutput(plant.get_state_output_port(instance), builder, 0.0)
    LogVectorOutput(ctrl.GetOutputPort("actuation"), builder, 0.0)
    sim = Simulator(builder.Build())
    root = sim.get_mutable_context()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(root), instance, np.asarray(q0, float))
    sim.Initialize()
    wall0 = time.perf_counter()
    t = 0.0
    while t < scenario.duration - 1e-12:
        t = min(t + chunk, scenario.duration)
        sim.AdvanceTo(t)
    return time.perf_counter() - wall0
