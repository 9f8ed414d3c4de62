"""Controller kinds a scenario can run: kind name -> factory, filled explicitly here.

A factory is ``factory(control_plant, frame_E, scenario, effort_limits) -> LeafSystem``
with the ports of :class:`~drake_singular.systems.controller.SingularityController`.
"""

from __future__ import annotations

from drake_singular.robots import PLANAR_TASK_ROWS, elbow_posture_sign
from drake_singular.scenarios.schema import Scenario
from drake_singular.singularities import Puma560Singularities
from drake_singular.systems.baselines import (
    AdaptiveDampedOsc,
    DampedOsc,
    DiffIkController,
    PinvOsc,
    TruncatedOsc,
)
from drake_singular.systems.controller import SingularityController


def make_singularity_controller(
    control_plant, frame, scenario: Scenario, effort_limits, **controller_kwargs
):
    """The SingularityController a scenario asks for (the ``singularity`` kind).

    The PUMA uses its analytic model with the scenario's ε and elbow posture; the
    planar 3R arm the generic model on its planar task rows (ωz, vx, vy).
    ``controller_kwargs`` go to SingularityController (e.g. ``on_invalid_input``).
    """
    model = None
    postures = {}
    task_rows = None
    if scenario.robot == "puma560":
        model = Puma560Singularities(control_plant, epsilons=scenario.epsilons or None)
        postures = {"elbow": elbow_posture_sign(scenario.posture)}
    else:
        task_rows = PLANAR_TASK_ROWS
    return SingularityController(
        control_plant,
        frame,
        singularities=model,
        gains=scenario.gains,
        postures=postures,
        control_period=scenario.time_step,
        effort_limits=effort_limits,
        task_rows=task_rows,
        **controller_kwargs,
    )


def _controller_kwargs(control_plant, scenario, effort_limits):
    model = None
    if scenario.robot == "puma560":
        model = Puma560Singularities(control_plant, epsilons=scenario.epsilons or None)
    return dict(
        singularities=model,
        gains=scenario.gains,
        control_period=scenario.time_step,
        effort_limits=effort_limits,
    )


def _osc_factory(cls):
    def make(control_plant, frame, scenario, effort_limits):
        kwargs = _controller_kwargs(control_plant, scenario, effort_limits)
        return cls(control_plant, frame, **kwargs)

    make.__doc__ = f"CONTROLLERS[{cls.kind!r}]: a {cls.__name__} for a scenario."
    return make


def make_diffik_controller(control_plant, frame, scenario, effort_limits):
    """CONTROLLERS['diffik']: a DiffIkController for a scenario."""
    kw = _controller_kwargs(control_plant, scenario, effort_limits)
    return DiffIkController(
        control_plant,
        frame,
        time_step=scenario.time_step,
        singularities=kw["singularities"],
        effort_limits=effort_limits,
        kd_null=scenario.gains.kd_null,
    )


#: Controller kind → factory(control_plant, frame_E, scenario, effort_limits) -> LeafSystem
#: with the ports of SingularityController.
CONTROLLERS = {
    "singularity": make_singularity_controller,
    "osc_pinv": _osc_factory(PinvOsc),
    "osc_dls": _osc_factory(DampedOsc),
    "osc_adaptive_dls": _osc_factory(AdaptiveDampedOsc),
    "osc_truncated": _osc_factory(TruncatedOsc),
    "diffik": make_diffik_controller,
}
