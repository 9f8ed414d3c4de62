"""The controller's arguments checked and resolved once, for every torque law.

:func:`controller_setup` turns SingularityController's keyword arguments into a
:class:`~drake_singular.laws.base.LawSetup` (raising ConfigurationError naming the
bad value); :func:`build_law` makes the law from it.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Sequence

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame

from drake_singular.errors import ConfigurationError
from drake_singular.laws.base import LawSetup, TorqueLaw
from drake_singular.laws.compiled import CompiledChangKhatibLaw
from drake_singular.laws.joint_space import (
    DEFAULT_LIMIT_BUFFER,
    JointLimits,
    PostureTask,
    VelocityLimits,
)
from drake_singular.laws.tracking import checked_gains
from drake_singular.opspace import check_operational_point, check_plant
from drake_singular.singularities import Puma560Singularities, SingularityModel, is_puma560

INVALID_INPUT_MODES = ("raise", "hold")

#: A controller's ``law``: a TorqueLaw, or a factory building one from the validated setup.
LawArg = TorqueLaw | Callable[[LawSetup], TorqueLaw] | None


def effort_limits_of(plant: MultibodyPlant) -> np.ndarray:
    """|τ| limits (N·m or N) in generalized-velocity order; inf where a joint has no actuator."""
    B = plant.MakeActuationMatrix()  # nv × nu
    lim_u = np.array(
        [plant.get_joint_actuator(i).effort_limit() for i in plant.GetJointActuatorIndices()]
    )
    lim = np.full(plant.num_velocities(), np.inf)
    for j in range(B.shape[1]):
        lim[np.argmax(np.abs(B[:, j]))] = lim_u[j]
    return lim


# -- argument checks (ConfigurationError naming the bad value) --------------------------------


def check_invalid_input_mode(mode: object) -> str:
    if mode not in INVALID_INPUT_MODES:
        raise ConfigurationError(
            f"on_invalid_input must be one of {INVALID_INPUT_MODES}, got {mode!r}"
        )
    return str(mode)


def check_control_period(control_period: object) -> float:
    if not (
        isinstance(control_period, numbers.Real)
        and math.isfinite(control_period)
        and float(control_period) > 0
    ):
        raise ConfigurationError(f"control_period must be a number > 0 (s), got {control_period!r}")
    return float(control_period)


def check_torque_rate(rate: object) -> float | None:
    """The output stage's torque-rate bound (1/s, in effort limits per second), or None."""
    if rate is None:
        return None
    if not (isinstance(rate, numbers.Real) and math.isfinite(rate) and float(rate) > 0):
        raise ConfigurationError(
            f"torque_rate_limit must be a number > 0 (effort limits per second) or None, "
            f"got {rate!r}"
        )
    return float(rate)


def check_task_rows(task_rows: Sequence[int] | None) -> tuple[int, ...]:
    rows = tuple(range(6)) if task_rows is None else tuple(int(r) for r in task_rows)
    if not rows or len(set(rows)) != len(rows) or not all(0 <= r < 6 for r in rows):
        raise ConfigurationError(
            f"task_rows must be distinct indices into [ω; v] (0..5), got {rows}"
        )
    return rows


def resolve_singularity_model(
    plant: MultibodyPlant,
    frame_E: Frame,
    p_EoEp_E: np.ndarray,
    singularities: object,
    task_rows: tuple[int, ...],
) -> SingularityModel:
    """``singularities``, or the default model: the analytic PUMA model for the PUMA 560
    with all six task rows, else the numeric one. It must be built on ``plant``."""
    if singularities is None:
        if is_puma560(plant) and len(task_rows) == 6:
            singularities = Puma560Singularities(plant)
        else:
            from drake_singular.singularities.numeric import GenericSingularities

            singularities = GenericSingularities(
                plant,
                frame_E,
                p_EoEp_E=p_EoEp_E,  # type: ignore[arg-type]  # an array of 3 floats
                task_rows=task_rows,
            )
    if not isinstance(singularities, SingularityModel):
        raise ConfigurationError(
            f"singularities must be a SingularityModel, got {type(singularities).__name__}"
        )
    # A model evaluates frames of the plant it was built on (e.g. Puma560Singularities
    # of a PUMA plant handed the 3R plant): it must be this plant.
    other = singularities.plant  # None if the model does not say
    if other is not None and other is not plant:
        raise ConfigurationError(
            f"singularities ({type(singularities).__name__}) was built for another plant "
            f"({other.num_positions()} positions), not this one "
            f"({plant.num_positions()} positions); build it on the controller's plant"
        )
    return singularities


def check_postures(postures: dict | None, names: tuple[str, ...]) -> dict:
    postures = dict(postures or {})
    for name, sign in postures.items():
        if name not in names:
            raise ConfigurationError(f"posture for unknown singularity {name!r}; known: {names}")
        if sign not in (1, -1, 1.0, -1.0):
            raise ConfigurationError(f"posture for {name!r} must be +1 or -1, got {sign!r}")
    return postures


def check_effort_limits(effort_limits: object, plant: MultibodyPlant) -> np.ndarray:
    """``effort_limits`` as n values > 0 (N·m); the plant's actuator limits for None."""
    if effort_limits is None:
        return effort_limits_of(plant)
    n = plant.num_velocities()
    lim = np.asarray(effort_limits, dtype=float)
    if lim.shape != (n,) or not np.all(lim > 0) or np.any(np.isnan(lim)):
        raise ConfigurationError(
            f"effort_limits must be {n} values > 0 (N·m), got {effort_limits!r}"
        )
    return lim


#: The default of the joint-space arguments: the plant's limits; a posture level where
#: the arm is redundant for its task.
PLANT = "plant"
AUTO = "auto"


def resolve_joint_limits(joint_limits: object, plant: MultibodyPlant) -> JointLimits | None:
    """``"plant"``: the plant's position limits with a 5° buffer (a quarter of the smallest
    finite range if that is less; None if no joint has a finite limit, or q and v differ
    in size); a JointLimits of n_q values; None or False: off."""
    nq, nv = plant.num_positions(), plant.num_velocities()
    if joint_limits is None or joint_limits is False:
        return None
    if isinstance(joint_limits, str) and joint_limits == PLANT:
        lo = np.asarray(plant.GetPositionLowerLimits(), dtype=float)
        hi = np.asarray(plant.GetPositionUpperLimits(), dtype=float)
        span = hi - lo
        finite = np.isfinite(span)
        if nq != nv or not finite.any():
            return None
        buffer = min(DEFAULT_LIMIT_BUFFER, 0.25 * float(span[finite].min()))
        if not buffer > 0:
            raise ConfigurationError(
                f"the plant has a joint with an empty position range ({lo}, {hi}): "
                "pass joint_limits=None or a JointLimits"
            )
        return JointLimits(lo, hi, buffer=buffer)
    if not isinstance(joint_limits, JointLimits):
        raise ConfigurationError(
            f"joint_limits must be 'plant', None or a JointLimits, got {joint_limits!r}"
        )
    if nq != nv:
        raise ConfigurationError(
            f"joint_limits need q and v of one size (the plant has {nq} positions, {nv} velocities)"
        )
    if joint_limits.size != nq:
        raise ConfigurationError(
            f"joint_limits must have {nq} values (the plant's positions), got {joint_limits.size}"
        )
    return joint_limits


def resolve_velocity_limits(
    velocity_limits: object, plant: MultibodyPlant, model: object = None
) -> VelocityLimits | None:
    """``"plant"``: the plant's velocity limits (3 rad/s where it declares none), their
    speed guard on except with the numeric singularity model (see BUILD_NOTES, "The speed
    guard"); a VelocityLimits of n_v values; None or False: off."""
    if velocity_limits is None or velocity_limits is False:
        return None
    if isinstance(velocity_limits, str) and velocity_limits == PLANT:
        from drake_singular.singularities.numeric import GenericSingularities

        return VelocityLimits.from_plant(plant, guard=not isinstance(model, GenericSingularities))
    if not isinstance(velocity_limits, VelocityLimits):
        raise ConfigurationError(
            f"velocity_limits must be 'plant', None or a VelocityLimits, got {velocity_limits!r}"
        )
    nv = plant.num_velocities()
    if velocity_limits.limits.shape != (nv,):
        raise ConfigurationError(
            f"velocity_limits must have {nv} values (the plant's velocities), "
            f"got {velocity_limits.limits.shape[0]}"
        )
    return velocity_limits


def resolve_posture(
    posture: object, plant: MultibodyPlant, task_rows: tuple[int, ...]
) -> PostureTask | None:
    """``"auto"``: a PostureTask with default gains if the arm is redundant for its task
    (more velocities than task rows), else None; a PostureTask; None or False: off."""
    if posture is None or posture is False:
        return None
    if isinstance(posture, str) and posture == AUTO:
        return PostureTask() if plant.num_velocities() > len(task_rows) else None
    if not isinstance(posture, PostureTask):
        raise ConfigurationError(f"posture must be 'auto', None or a PostureTask, got {posture!r}")
    return posture


def check_nominal_posture(nominal_posture: object, plant: MultibodyPlant) -> np.ndarray | None:
    """``nominal_posture`` as n_q finite values (rad), or None (the start posture)."""
    if nominal_posture is None:
        return None
    nq = plant.num_positions()
    try:
        q = np.array(nominal_posture, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ConfigurationError(
            f"nominal_posture must be {nq} numbers (rad), got {nominal_posture!r}"
        ) from None
    if q.shape != (nq,):
        raise ConfigurationError(
            f"nominal_posture must have {nq} values (rad), got {q.shape[0]}: {q}"
        )
    if not np.isfinite(q).all():
        raise ConfigurationError(f"nominal_posture has non-finite values: {q}")
    return q


def build_law(
    law: LawArg, setup: LawSetup, *, gains: object, postures: object, effort_limits: object
) -> TorqueLaw:
    """The controller's law: Chang–Khatib for None (compiled where it applies:
    :meth:`CompiledChangKhatibLaw.from_setup`; ``law=ChangKhatibLaw.from_setup`` selects
    the numpy law), a factory's product, or ``law``
    (then ``gains``, ``postures`` and ``effort_limits``, which configure a law the
    controller builds, must be None)."""
    if law is None:
        return CompiledChangKhatibLaw.from_setup(setup)
    if isinstance(law, TorqueLaw):
        if gains is not None or postures is not None or effort_limits is not None:
            raise ConfigurationError(
                "gains, postures and effort_limits configure the law the controller builds; "
                f"pass them to the {type(law).__name__} instead"
            )
        built = law
    elif callable(law):
        built = law(setup)
    else:
        raise ConfigurationError(
            f"law must be a TorqueLaw or a factory(LawSetup) -> TorqueLaw, got {law!r}"
        )
    if not isinstance(built, TorqueLaw):
        raise ConfigurationError(f"the law factory returned {type(built).__name__}")
    n = setup.plant.num_velocities()
    if np.shape(built.effort_limits) != (n,):
        raise ConfigurationError(f"the law's effort_limits must have {n} values")
    return built


def controller_setup(
    plant: object,
    frame_E: object,
    *,
    p_EoEp_E: Sequence[float] | np.ndarray,
    singularities: object,
    gains: object,
    postures: dict | None,
    control_period: object,
    on_invalid_input: object,
    effort_limits: object,
    task_rows: Sequence[int] | None,
    joint_limits: object = None,
    velocity_limits: object = None,
    posture: object = None,
) -> LawSetup:
    """Checks a controller's arguments, in the order of the signature's meaning (plant,
    frame, mode, period, rows, model, gains, postures, limits, joint-space levels), and
    resolves defaults."""
    plant = check_plant(plant)
    p = check_operational_point(plant, frame_E, p_EoEp_E)
    check_invalid_input_mode(on_invalid_input)
    period = check_control_period(control_period)
    rows = check_task_rows(task_rows)
    model = resolve_singularity_model(plant, frame_E, p, singularities, rows)  # type: ignore[arg-type]
    return LawSetup(
        plant=plant,
        frame_E=frame_E,
        p_EoEp_E=p,
        singularities=model,
        gains=checked_gains(gains),
        postures=check_postures(postures, tuple(model.names)),
        control_period=period,
        task_rows=rows,
        effort_limits=check_effort_limits(effort_limits, plant),
        joint_limits=resolve_joint_limits(joint_limits, plant),
        velocity_limits=resolve_velocity_limits(velocity_limits, plant, model),
        posture=resolve_posture(posture, plant, rows),
    )
