"""Controller kinds a scenario can run: kind name -> factory, filled explicitly here.

A factory is ``factory(control_plant, frame_E, scenario, effort_limits, **kwargs) ->
LeafSystem`` with the ports of :class:`~drake_singular.systems.controller.SingularityController`
(:data:`~drake_singular.systems.ports.CONTROLLER_INPUTS` / ``CONTROLLER_OUTPUTS``).
Every kind uses the scenario robot's singularity model
(:meth:`~drake_singular.robots.RobotSpec.make_singularity_model`, with the scenario's
εᵢ), task rows and gains; ``kwargs`` (e.g. ``on_invalid_input``) go to the controller.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame
from pydrake.systems.framework import LeafSystem

from drake_singular.laws.joint_space import JointLimits, PostureTask
from drake_singular.robots import FULL_TASK_ROWS, get_robot
from drake_singular.scenarios.schema import Scenario
from drake_singular.systems.controller import SingularityController
from drake_singular.systems.diffik import DiffIkController
from drake_singular.systems.osc import AdaptiveDampedOsc, DampedOsc, PinvOsc, TruncatedOsc

ControllerFactory = Callable[..., LeafSystem]


def _common_kwargs(control_plant: MultibodyPlant, scenario: Scenario, effort_limits) -> dict:
    """The singularity model, gains, control period, limits, torque-rate bound and task rows
    of a scenario."""
    robot = get_robot(scenario.robot)
    model = robot.make_singularity_model(
        control_plant,
        epsilons=scenario.epsilons or None,
        numeric=scenario.singularity_model == "numeric",
    )
    return dict(
        singularities=model,
        gains=scenario.gains,
        control_period=scenario.time_step,
        effort_limits=effort_limits,
        torque_rate_limit=scenario.torque_rate_limit,
        # None: the controller's default, the full 6-D task.
        task_rows=None if tuple(robot.task_rows) == FULL_TASK_ROWS else robot.task_rows,
    )


def make_singularity_controller(
    control_plant: MultibodyPlant,
    frame: Frame,
    scenario: Scenario,
    effort_limits: np.ndarray,
    **controller_kwargs: Any,
) -> SingularityController:
    """CONTROLLERS['singularity']: the paper's controller, with the robot's posture signs.

    (The PUMA: its analytic model with the scenario's ε and the elbow sign of the
    scenario's posture; the planar 3R arm: the numeric model on its planar task rows.)
    """
    kwargs = _common_kwargs(control_plant, scenario, effort_limits)
    postures = get_robot(scenario.robot).postures(scenario.posture)
    if scenario.singularity_model == "numeric":
        postures = {}  # the numeric model's names are not the robot's named singularities
    kwargs.update(joint_space_kwargs(control_plant, scenario))
    return SingularityController(
        control_plant, frame, postures=postures, **kwargs, **controller_kwargs
    )


def joint_space_kwargs(control_plant: MultibodyPlant, scenario: Scenario) -> dict:
    """The controller's joint-space levels of a scenario: its limits, posture task and
    nominal posture (:class:`~drake_singular.systems.controller.SingularityController`)."""
    limits: Any = None
    if scenario.joint_limits:
        limits = "plant"
        if scenario.joint_limit_buffer != Scenario.joint_limit_buffer:
            limits = JointLimits.from_plant(control_plant, buffer=scenario.joint_limit_buffer)
    posture = {"auto": "auto", "on": PostureTask(), "off": None}[scenario.posture_task]
    return dict(
        joint_limits=limits,
        velocity_limits="plant" if scenario.velocity_limits else None,
        posture=posture,
        nominal_posture=list(scenario.nominal_posture) or None,
    )


def _osc_factory(cls: type) -> ControllerFactory:
    def make(control_plant, frame, scenario, effort_limits, **controller_kwargs):
        kwargs = _common_kwargs(control_plant, scenario, effort_limits)
        return cls(control_plant, frame, **kwargs, **controller_kwargs)

    make.__doc__ = f"CONTROLLERS[{cls.kind!r}]: a {cls.__name__} for a scenario."
    return make


def make_diffik_controller(
    control_plant: MultibodyPlant,
    frame: Frame,
    scenario: Scenario,
    effort_limits: np.ndarray,
    **controller_kwargs: Any,
) -> DiffIkController:
    """CONTROLLERS['diffik']: a DiffIkController for a scenario."""
    kw = _common_kwargs(control_plant, scenario, effort_limits)
    return DiffIkController(
        control_plant,
        frame,
        time_step=scenario.time_step,
        singularities=kw["singularities"],
        effort_limits=effort_limits,
        kd_null=scenario.gains.kd_null,
        **controller_kwargs,
    )


#: Controller kind → factory(control_plant, frame_E, scenario, effort_limits, **kwargs)
#: -> LeafSystem with the ports of SingularityController.
CONTROLLERS: dict[str, ControllerFactory] = {
    "singularity": make_singularity_controller,
    "osc_pinv": _osc_factory(PinvOsc),
    "osc_dls": _osc_factory(DampedOsc),
    "osc_adaptive_dls": _osc_factory(AdaptiveDampedOsc),
    "osc_truncated": _osc_factory(TruncatedOsc),
    "diffik": make_diffik_controller,
}
