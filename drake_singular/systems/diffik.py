"""``diffik``: Drake's differential IK + inverse dynamics, with our ports and diagnostics."""

from __future__ import annotations

from typing import Any

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem, ValueProducer

from drake_singular.errors import ConfigurationError, InputPortError
from drake_singular.laws.base import check_positive, fallback_torque, finish_tick
from drake_singular.laws.tracking import pose_error
from drake_singular.opspace import check_operational_point, check_plant
from drake_singular.singularities import SingularityModel
from drake_singular.systems.arguments import (
    check_effort_limits,
    check_invalid_input_mode,
    resolve_singularity_model,
)
from drake_singular.systems.controller import TickScratch, declare_controller_outputs
from drake_singular.systems.ports import INPUT_NAMES, OUTPUT_NAMES


class _DiffIkOutputs(LeafSystem):
    """Clips the inverse-dynamics torque and computes the diagnostics of the diffik diagram.

    .. pydrake_system::

        name: _DiffIkOutputs
        input_ports:
        - estimated_state
        - X_WE_desired
        - V_WE_desired
        - A_WE_desired
        - raw_actuation
        output_ports:
        - actuation
        - singularity_measures
        - singularity_active
        - singular_directions
        - task_error
        - actuation_clipped
        - input_fault
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        frame_E: Frame,
        model: SingularityModel,
        limits: np.ndarray,
        on_invalid_input: str,
        kd_null: float,
    ):
        super().__init__()
        self._plant, self._frame_E, self._model = plant, frame_E, model
        self._limits = limits
        self._on_invalid = on_invalid_input
        self._kd_null = kd_null
        self._nq, self._n = plant.num_positions(), plant.num_velocities()
        self._B = plant.MakeActuationMatrix()
        nu = self._B.shape[1]
        self._state = self.DeclareVectorInputPort("estimated_state", self._nq + self._n)
        self._X = self.DeclareAbstractInputPort(
            "X_WE_desired", AbstractValue.Make(RigidTransform())
        )
        self._V = self.DeclareVectorInputPort("V_WE_desired", 6)
        self._A = self.DeclareVectorInputPort("A_WE_desired", 6)
        self._raw = self.DeclareVectorInputPort("raw_actuation", nu)
        self._tick = self.DeclareCacheEntry(
            "diffik outputs",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(TickScratch(plant.CreateDefaultContext())),
                calc=self._calc,
            ),
            {p.ticket() for p in (self._state, self._X, self._V, self._A, self._raw)},
        )
        declare_controller_outputs(
            self,
            self._B,
            len(model.names),
            lambda c: self._tick.Eval(c).result,
            {self._tick.ticket()},
        )

    def _bad_inputs(self, context: Any, x: np.ndarray, X_d: Any) -> list[str]:
        return [
            name
            for name, val in (
                ("estimated_state", x),
                ("V_WE_desired", self._V.Eval(context)),
                ("A_WE_desired", self._A.Eval(context)),
                ("X_WE_desired", X_d.GetAsMatrix4()),
            )
            if not np.all(np.isfinite(val))
        ]

    def _calc(self, context: Any, value: Any) -> None:
        holder = value.get_mutable_value()
        plant, pc = self._plant, holder.plant_context
        x = np.asarray(self._state.Eval(context))
        X_d = self._X.Eval(context)
        bad = self._bad_inputs(context, x, X_d)
        if bad and self._on_invalid == "raise":
            raise InputPortError(f"input port {bad[0]!r} has non-finite values")
        plant.SetPositionsAndVelocities(pc, np.where(np.isfinite(x), x, 0.0))
        v = plant.GetVelocities(pc)
        g = -plant.CalcGravityGeneralizedForces(pc)
        sings = self._model.analyze(plant, pc, v)
        X = plant.CalcRelativeTransform(pc, plant.world_frame(), self._frame_E)
        if bad:
            A = plant.CalcMassMatrix(pc)
            tau = fallback_torque(g, A, v, self._kd_null)
            e = np.zeros(6)
        else:
            A = None
            tau = self._B @ np.asarray(self._raw.Eval(context))
            e = pose_error(X_d, X)
        if not np.all(np.isfinite(tau)) and A is None:
            A = plant.CalcMassMatrix(pc)
        r = finish_tick(tau, g, A, v, self._limits, self._kd_null, e, sings)
        r.fault = bool(bad)
        holder.result = r


class DiffIkController(Diagram):
    """``diffik``: Drake's DifferentialInverseKinematicsIntegrator + InverseDynamicsController.

    The integrator solves, every ``time_step``, Drake's differential-IK QP (maximize
    the scaling α ∈ [0, 1] of the twist that closes the pose error of its internal
    joint command in one step, subject to joint position limits and joint speed
    limits) and integrates the joint command q_c. Discrete derivatives give v_c and
    v̇_c; Drake's C++ InverseDynamicsController tracks them:
    τ = M (v̇_c + k_p (q_c − q) + k_d (v_c − v)) + C v − τ_g. The torque is clipped,
    and diagnostics computed, by a small Python system. The integrator starts from the
    measured state (its ``robot_state`` input) and then runs open loop on its own
    command (Drake's default; closing it on the measured q oscillates, drake#9773).
    Near a singularity α → 0 when the command has a component along a lost
    direction: the command stalls (method.md). Why the defaults are what they are is
    in BUILD_NOTES.md.

    .. pydrake_system::

        name: DiffIkController
        input_ports:
        - estimated_state
        - X_WE_desired
        - V_WE_desired
        - A_WE_desired
        output_ports:
        - actuation
        - singularity_measures
        - singularity_active
        - singular_directions
        - task_error
        - actuation_clipped
        - input_fault

    ``V_WE_desired`` and ``A_WE_desired`` are only checked (the integrator works from
    poses).

    Args:
        plant: finalized control plant; frame_E: the operational frame (its origin
            is the operational point).
        time_step: period of the integrator and the derivatives (s).
        kp, kd: joint-space gains (1/s², 1/s), scalars or n-vectors; default 400, 40.
        max_joint_speed: |v_c| bound of the QP (rad/s), default 1.5.
        singularities: SingularityModel for the diagnostics (default as ours).
        reference_acceleration: feed the second difference of the command as v̇_c
            (default False).
        effort_limits: |τ| limits in generalized-velocity order.
        kd_null: joint damping (1/s) of the fallback torque on bad input.
        on_invalid_input: ``"raise"`` or ``"hold"`` as SingularityController.
    """

    kind = "diffik"

    def __init__(
        self,
        plant: MultibodyPlant,
        frame_E: Frame,
        *,
        time_step: float = 1e-3,
        kp: Any = 400.0,
        kd: Any = 40.0,
        max_joint_speed: float = 1.5,
        singularities: SingularityModel | None = None,
        reference_acceleration: bool = False,
        effort_limits: Any = None,
        kd_null: float = 20.0,
        on_invalid_input: str = "raise",
    ):
        super().__init__()
        plant = check_plant(plant)
        check_operational_point(plant, frame_E, (0.0, 0.0, 0.0))
        check_invalid_input_mode(on_invalid_input)
        dt = check_positive("time_step", time_step)
        vmax = check_positive("max_joint_speed", max_joint_speed)
        nq, n = plant.num_positions(), plant.num_velocities()
        if nq != n:
            raise ConfigurationError("DiffIkController needs q̇ = v (revolute/prismatic joints)")
        kp = np.broadcast_to(np.asarray(kp, float), (n,)).copy()
        kd = np.broadcast_to(np.asarray(kd, float), (n,)).copy()
        if not (np.all(kp > 0) and np.all(kd > 0)):
            raise ConfigurationError(f"kp and kd must be > 0, got {kp}, {kd}")
        model = resolve_singularity_model(
            plant, frame_E, np.zeros(3), singularities, tuple(range(6))
        )
        limits = check_effort_limits(effort_limits, plant)
        self._plant, self._model, self._limits = plant, model, limits
        outputs = _DiffIkOutputs(plant, frame_E, model, limits, on_invalid_input, kd_null)
        _build_diffik(self, plant, frame_E, outputs, dt, vmax, kp, kd, reference_acceleration)

    def plant(self) -> MultibodyPlant:
        return self._plant

    def singularity_names(self) -> tuple:
        return tuple(self._model.names)

    def singularity_model(self) -> SingularityModel:
        return self._model

    def effort_limits(self) -> np.ndarray:
        return self._limits.copy()

    def epsilons(self) -> np.ndarray:
        return np.array([self._model.epsilons[n] for n in self._model.names])


def _build_diffik(
    diagram: Diagram,
    plant: MultibodyPlant,
    frame_E: Frame,
    outputs: _DiffIkOutputs,
    dt: float,
    vmax: float,
    kp: np.ndarray,
    kd: np.ndarray,
    reference_acceleration: bool,
) -> None:
    """Builds the integrator → derivatives → inverse dynamics → outputs chain into
    ``diagram``, exporting the controller ports."""
    from pydrake.multibody.inverse_kinematics import DifferentialInverseKinematicsIntegrator
    from pydrake.systems.controllers import InverseDynamicsController
    from pydrake.systems.primitives import DiscreteDerivative, Multiplexer

    nq, n = plant.num_positions(), plant.num_velocities()
    params = _diffik_parameters(plant, dt, vmax)
    builder = DiagramBuilder()
    ik = builder.AddNamedSystem(
        "diff_ik_integrator",
        DifferentialInverseKinematicsIntegrator(
            robot=plant,
            frame_E=frame_E,
            time_step=dt,
            parameters=params,
            log_only_when_result_state_changes=True,
        ),
    )
    vel = builder.AddNamedSystem(
        "command_velocity",
        DiscreteDerivative(num_inputs=nq, time_step=dt, suppress_initial_transient=True),
    )
    mux = builder.AddNamedSystem("desired_state", Multiplexer([nq, n]))
    idc = builder.AddNamedSystem(
        "inverse_dynamics_controller",
        InverseDynamicsController(
            robot=plant,
            kp=kp,
            ki=np.zeros(n),
            kd=kd,
            has_reference_acceleration=reference_acceleration,
        ),
    )
    if reference_acceleration:
        acc = builder.AddNamedSystem(
            "command_acceleration",
            DiscreteDerivative(num_inputs=n, time_step=dt, suppress_initial_transient=True),
        )
        builder.Connect(vel.get_output_port(), acc.get_input_port())
        builder.Connect(acc.get_output_port(), idc.GetInputPort("desired_acceleration"))
    builder.AddNamedSystem("clip_and_diagnostics", outputs)

    builder.Connect(ik.GetOutputPort("joint_positions"), vel.get_input_port())
    builder.Connect(ik.GetOutputPort("joint_positions"), mux.get_input_port(0))
    builder.Connect(vel.get_output_port(), mux.get_input_port(1))
    builder.Connect(mux.get_output_port(0), idc.GetInputPort("desired_state"))
    builder.Connect(idc.GetOutputPort("actuation"), outputs.GetInputPort("raw_actuation"))

    _export_ports(builder, ik, idc, outputs)
    builder.BuildInto(diagram)


def _diffik_parameters(plant: MultibodyPlant, dt: float, vmax: float) -> Any:
    """The QP's parameters: time step (s), |v| ≤ vmax (rad/s), the plant's position
    limits when all are finite."""
    from pydrake.multibody.inverse_kinematics import DifferentialInverseKinematicsParameters

    nq, n = plant.num_positions(), plant.num_velocities()
    params = DifferentialInverseKinematicsParameters(num_positions=nq, num_velocities=n)
    params.set_time_step(dt)
    params.set_joint_velocity_limits((-np.full(n, vmax), np.full(n, vmax)))
    lo, hi = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    if np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)):
        params.set_joint_position_limits((lo, hi))
    return params


def _export_ports(builder: DiagramBuilder, ik: Any, idc: Any, outputs: _DiffIkOutputs) -> None:
    """Exports the controller ports (systems.ports): the state feeds the inverse
    dynamics, the integrator and the outputs; the pose the integrator and the outputs."""
    state, X_d, V_d, A_d = INPUT_NAMES
    builder.ExportInput(idc.GetInputPort(state), state)
    builder.ConnectInput(state, ik.GetInputPort("robot_state"))
    builder.ConnectInput(state, outputs.GetInputPort(state))
    builder.ExportInput(ik.GetInputPort("X_AE_desired"), X_d)
    builder.ConnectInput(X_d, outputs.GetInputPort(X_d))
    builder.ExportInput(outputs.GetInputPort(V_d), V_d)
    builder.ExportInput(outputs.GetInputPort(A_d), A_d)
    for name in OUTPUT_NAMES:
        builder.ExportOutput(outputs.GetOutputPort(name), name)
