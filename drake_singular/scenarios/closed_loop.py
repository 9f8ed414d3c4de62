"""The one closed-loop Diagram of drake-singular: a scenario's plant, controller and loggers.

:func:`build_closed_loop` is used by :func:`~drake_singular.scenarios.run.run_scenario`,
by the benchmark and by the stress tests::

    trajectory ──X_WE, V_WE, A_WE──▶ [input fault injector] ──▶ controller ──actuation──▶ plant
                                                                   ▲                       │
                                                                   └── [sensor noise] ◀────┘ state

The simulated plant is the scenario's robot with its model error and faults
(``friction``, ``payload_kg``, sensor noise, ``torque_limit_scale``); the controller's
model is a separate, nominal plant (continuous, frictionless). Optional: an
:class:`~drake_singular.systems.disturbances.InputFaultInjector` between the trajectory
source and the controller, a :class:`~drake_singular.scenarios.monitor.RunMonitor`, and
per-step loggers of the state and of chosen controller outputs.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, ModelInstanceIndex, SpatialInertia, UnitInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem, OutputPort
from pydrake.systems.primitives import LogVectorOutput, VectorLogSink
from pydrake.trajectories import PiecewisePose

from drake_singular.errors import UnknownNameError
from drake_singular.robots import RobotSpec, get_robot
from drake_singular.scenarios.controllers import CONTROLLERS
from drake_singular.scenarios.monitor import RunMonitor
from drake_singular.scenarios.schema import Scenario
from drake_singular.scenarios.trajectory import build_trajectory
from drake_singular.systems.controller import effort_limits_of
from drake_singular.systems.disturbances import InputFaultInjector, StateNoise
from drake_singular.systems.ports import LOGGED_OUTPUTS
from drake_singular.systems.trajectory import MinJerkPoseTrajectory, PoseTrajectorySource

#: The desired-motion ports: source output name → controller input ``<name>_desired``.
DESIRED = ("X_WE", "V_WE", "A_WE")


@dataclass(frozen=True)
class ClosedLoop:
    """A built closed loop and its parts (from :func:`build_closed_loop`).

    Attributes:
        scenario: the scenario it was built for; ``controller_kind``: its controller kind.
        diagram: the Diagram; ``plant``, ``instance``: the simulated plant and its robot.
        control_plant, frame: the controller's model and its operational frame.
        controller, source: the controller and the trajectory source.
        trajectory: the desired pose trajectory X_WE(t).
        q0: the start configuration (rad), after the scenario's ``snap_to``.
        effort_limits: |τ| limits (N·m) the controller clips to, per velocity.
        loggers: logger per logged output (``state`` and controller port names).
        monitor: the RunMonitor, or None.
    """

    scenario: Scenario
    controller_kind: str
    diagram: Diagram
    plant: MultibodyPlant
    instance: ModelInstanceIndex
    control_plant: MultibodyPlant
    frame: Frame
    controller: LeafSystem
    source: PoseTrajectorySource
    trajectory: PiecewisePose | MinJerkPoseTrajectory
    q0: np.ndarray
    effort_limits: np.ndarray
    loggers: Mapping[str, VectorLogSink]
    monitor: RunMonitor | None = None

    def make_simulator(self) -> Simulator:
        """A Simulator of the diagram with the plant at :attr:`q0` (v = 0), initialized."""
        simulator = Simulator(self.diagram)
        root = simulator.get_mutable_context()
        plant_context = self.plant.GetMyMutableContextFromRoot(root)
        self.plant.SetPositions(plant_context, self.instance, self.q0)
        simulator.Initialize()
        return simulator


def build_closed_loop(
    scenario: Scenario,
    *,
    controller: str = "singularity",
    on_invalid_input: str | None = None,
    fault: Mapping[str, Any] | None = None,
    log_ports: Sequence[str] | None = LOGGED_OUTPUTS,
    monitor_window: float | None = None,
) -> ClosedLoop:
    """Builds the closed loop of ``scenario`` (a validated Scenario) with ``controller``.

    Args:
        controller: a key of :data:`~drake_singular.scenarios.controllers.CONTROLLERS`.
        on_invalid_input: the controller's ``on_invalid_input`` mode; None = its default.
        fault: keyword arguments of an InputFaultInjector put between the trajectory
            source and the controller; None = none.
        log_ports: controller outputs to log every step, with the plant state
            (``state``); None = no loggers (memory stays flat).
        monitor_window: if given, a RunMonitor with error windows of this length (s).

    Raises:
        UnknownNameError: unknown controller kind or robot.
    """
    if controller not in CONTROLLERS:
        raise UnknownNameError("controller", controller, sorted(CONTROLLERS))
    robot = get_robot(scenario.robot)
    builder = DiagramBuilder()
    plant, instance = _add_simulated_plant(builder, robot, scenario)
    control_plant, frame, q0, trajectory = _control_side(robot, scenario)
    limits = effort_limits_of(control_plant) * scenario.torque_limit_scale
    kwargs = {} if on_invalid_input is None else {"on_invalid_input": on_invalid_input}
    ctrl = builder.AddSystem(
        CONTROLLERS[controller](control_plant, frame, scenario, limits, **kwargs)
    )
    ctrl.set_name(f"{controller}_controller")
    source = builder.AddSystem(PoseTrajectorySource(trajectory))
    source.set_name("trajectory")
    _connect_desired(builder, source, ctrl, fault)
    state_port = _sensed_state(builder, plant, instance, scenario)
    builder.Connect(state_port, ctrl.GetInputPort("estimated_state"))
    builder.Connect(ctrl.GetOutputPort("actuation"), plant.get_actuation_input_port(instance))
    loggers = _add_loggers(builder, plant, instance, ctrl, log_ports)
    monitor = None
    if monitor_window is not None:
        monitor = _add_monitor(builder, plant, instance, ctrl, scenario, monitor_window)
    diagram = builder.Build()
    diagram.set_name(f"scenario_{scenario.name}")
    return ClosedLoop(
        scenario=scenario,
        controller_kind=controller,
        diagram=diagram,
        plant=plant,
        instance=instance,
        control_plant=control_plant,
        frame=frame,
        controller=ctrl,
        source=source,
        trajectory=trajectory,
        q0=q0,
        effort_limits=limits,
        loggers=loggers,
        monitor=monitor,
    )


def _control_side(robot: RobotSpec, scenario: Scenario):
    """The controller's nominal plant, its operational frame, the start q0 (rad, snapped
    onto the scenario's ``snap_to``) and the desired trajectory from there."""
    control_plant = robot.make_plant()
    frame = robot.operational_frame(control_plant)
    q0 = np.array(scenario.q0, dtype=float)
    if scenario.snap_to:
        q0 = robot.make_singularity_model(control_plant).snap_to(q0, scenario.snap_to)
    return control_plant, frame, q0, build_trajectory(scenario, control_plant, q0)


def _add_simulated_plant(builder: DiagramBuilder, robot: RobotSpec, scenario: Scenario):
    """The simulated plant: the robot (with friction if asked) and the payload, finalized."""
    plant = builder.AddSystem(MultibodyPlant(scenario.time_step))
    plant.set_name("plant")
    instance = robot.add(plant, friction=scenario.friction)
    if scenario.payload_kg > 0:
        flange = robot.operational_frame(plant).body()
        # A 1 kg class payload: a 5 cm-radius solid sphere 5 cm beyond the wrist centre.
        body = plant.AddRigidBody(
            "payload",
            instance,
            SpatialInertia(scenario.payload_kg, np.zeros(3), UnitInertia.SolidSphere(0.05)),
        )
        plant.WeldFrames(flange.body_frame(), body.body_frame(), RigidTransform([0, 0, 0.05]))
    plant.Finalize()
    return plant, instance


def _connect_desired(builder: DiagramBuilder, source, ctrl, fault) -> None:
    desired = {n: source.GetOutputPort(n) for n in DESIRED}
    if fault is not None:
        injector = builder.AddSystem(InputFaultInjector(**fault))
        injector.set_name("input_fault_injector")
        for n in DESIRED:
            builder.Connect(desired[n], injector.GetInputPort(f"{n}_in"))
        desired = {n: injector.GetOutputPort(n) for n in DESIRED}
    for n in DESIRED:
        builder.Connect(desired[n], ctrl.GetInputPort(f"{n}_desired"))


def _sensed_state(builder, plant, instance, scenario: Scenario) -> OutputPort:
    """The state the controller sees: the plant's, through StateNoise if the scenario has noise."""
    state_port = plant.get_state_output_port(instance)
    if scenario.q_noise_rad > 0 or scenario.v_noise_rad_s > 0:
        noise = builder.AddSystem(
            StateNoise(
                plant.num_positions(),
                plant.num_velocities(),
                scenario.q_noise_rad,
                scenario.v_noise_rad_s,
                scenario.time_step,
                scenario.seed,
            )
        )
        noise.set_name("sensor_noise")
        builder.Connect(state_port, noise.get_input_port(0))
        state_port = noise.GetOutputPort("noisy_state")
    return state_port


def _add_loggers(builder, plant, instance, ctrl, log_ports) -> dict[str, VectorLogSink]:
    if log_ports is None:
        return {}
    loggers = {"state": LogVectorOutput(plant.get_state_output_port(instance), builder, 0.0)}
    for port in log_ports:
        loggers[port] = LogVectorOutput(ctrl.GetOutputPort(port), builder, 0.0)
    for name, logger in loggers.items():
        logger.set_name(f"log_{name}")
    return loggers


def _add_monitor(builder, plant, instance, ctrl, scenario: Scenario, window: float) -> RunMonitor:
    """A RunMonitor of the true state, the actuation, task error and input fault flag."""
    B = plant.MakeActuationMatrix()
    lim = ctrl.effort_limits()
    # Limits in actuation order: the joint each actuator drives.
    lim_u = np.array([lim[int(np.argmax(np.abs(B[:, j])))] for j in range(B.shape[1])])
    monitor = builder.AddSystem(
        RunMonitor(
            nq=plant.num_positions(),
            nv=plant.num_velocities(),
            nu=B.shape[1],
            actuator_limits=lim_u,
            period=scenario.time_step,
            window=window,
            duration=scenario.duration,
        )
    )
    monitor.set_name("run_monitor")
    builder.Connect(plant.get_state_output_port(instance), monitor.GetInputPort("estimated_state"))
    for n in ("actuation", "task_error", "input_fault"):
        builder.Connect(ctrl.GetOutputPort(n), monitor.GetInputPort(n))
    return monitor
