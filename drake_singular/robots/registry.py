"""The robots scenarios, the CLI and the experiments can name: one :class:`RobotSpec`
each, in :data:`ROBOTS` — the one home of what differs between robots.

To add a robot: ship its URDF in ``models/``, write an adder in
:mod:`drake_singular.robots.models`, and add a :class:`RobotSpec` to :data:`ROBOTS`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, ModelInstanceIndex

from drake_singular.errors import ConfigurationError, UnknownNameError
from drake_singular.robots.models import (
    IIWA14_JOINT_NAMES,
    IIWA14_POSES,
    PLANAR_3R_JOINT_NAMES,
    PLANAR_TASK_ROWS,
    PUMA560_JOINT_NAMES,
    PUMA560_POSES,
    add_iiwa14,
    add_planar_3r,
    add_puma560,
    elbow_posture_sign,
)
from drake_singular.singularities.base import ROTATIONAL, TRANSLATIONAL, Kind, SingularityModel

#: The rows of [ω; v] of a full spatial task.
FULL_TASK_ROWS = (0, 1, 2, 3, 4, 5)


def _frozen(mapping: Mapping[str, Any]) -> Mapping[str, Any]:
    return MappingProxyType(dict(mapping))


@dataclass(frozen=True, eq=False)
class RobotSpec:
    """What drake-singular knows about one robot.

    Attributes:
        name: the name scenarios and the CLI use (``"puma560"``).
        joint_names: the joints, in q order (one position each).
        frame: the operational frame's name; its origin is the operational point.
        task_rows: the rows of ``[ωx, ωy, ωz, vx, vy, vz]`` (W) the robot controls.
        poses: named configurations (rad), e.g. the toolbox's ``qz``, ``qr``.
        singularity_kinds: the singularities a scenario may name (``snap_to``,
            ``along``, ``rotate_about``, ``epsilons``, criteria) and their :class:`Kind`;
            empty when the model's singularities have no fixed names (numeric model).
        adder: ``adder(plant, friction) -> ModelInstanceIndex``; see :meth:`add`.
        model_factory: ``model_factory(spec, plant, epsilons) -> SingularityModel``;
            see :meth:`make_singularity_model`.
        posture_signs: ``posture_signs(posture) -> {singularity: ±1}``; see :meth:`postures`.
    """

    name: str
    joint_names: tuple[str, ...]
    frame: str
    task_rows: tuple[int, ...]
    poses: Mapping[str, tuple[float, ...]]
    singularity_kinds: Mapping[str, Kind]
    adder: Callable[[MultibodyPlant, bool], ModelInstanceIndex] = field(repr=False)
    model_factory: Callable[..., SingularityModel] = field(repr=False)
    posture_signs: Callable[[str], dict[str, float]] = field(repr=False)

    @property
    def num_joints(self) -> int:
        """Number of joints (= positions = velocities)."""
        return len(self.joint_names)

    def add(self, plant: MultibodyPlant, *, friction: bool = False) -> ModelInstanceIndex:
        """Adds the robot to the unfinalized ``plant``, base welded to the world origin.

        ``friction``: keep the model file's joint damping (N·m·s/rad) — for the
        simulated robot; a controller's model uses the default, frictionless.
        """
        return self.adder(plant, friction)

    def make_plant(self, time_step: float = 0.0, *, friction: bool = False) -> MultibodyPlant:
        """A finalized MultibodyPlant of the robot alone (``time_step`` in s, 0 = continuous)."""
        plant = MultibodyPlant(time_step)
        self.add(plant, friction=friction)
        plant.Finalize()
        return plant

    def operational_frame(self, plant: MultibodyPlant) -> Frame:
        """The operational frame of the robot in ``plant``."""
        return plant.GetFrameByName(self.frame)

    def make_singularity_model(
        self,
        plant: MultibodyPlant,
        *,
        epsilons: Mapping[str, float] | None = None,
        numeric: bool = False,
    ) -> SingularityModel:
        """The singularity model scenarios use for this robot, built on the finalized
        ``plant``; ``epsilons`` (name → εᵢ) overrides the defaults for named
        singularities (None or empty: the defaults). ``numeric``: the generic SVD model
        on the robot's task rows instead (for every robot; no named singularities)."""
        if numeric:
            return _numeric_model(self, plant, epsilons)
        return self.model_factory(self, plant, epsilons)

    def postures(self, posture: str) -> dict[str, float]:
        """Singularity name → posture sign (±1) of the Type 1 singularities for a
        scenario's ``posture`` (``up``, ``down``, ``+``, ``-``); {} if none apply."""
        return self.posture_signs(posture)


# -- the PUMA 560 -------------------------------------------------------------------------


def _add_puma560(plant: MultibodyPlant, friction: bool) -> ModelInstanceIndex:
    return add_puma560(plant, friction=friction)


def _puma560_model(
    spec: RobotSpec, plant: MultibodyPlant, epsilons: Mapping[str, float] | None
) -> SingularityModel:
    from drake_singular.singularities.puma560 import Puma560Singularities

    return Puma560Singularities(plant, epsilons=dict(epsilons) if epsilons else None)


def _puma560_postures(posture: str) -> dict[str, float]:
    return {"elbow": elbow_posture_sign(posture)}


PUMA560 = RobotSpec(
    name="puma560",
    joint_names=PUMA560_JOINT_NAMES,
    frame="link6",  # origin = the wrist centre
    task_rows=FULL_TASK_ROWS,
    poses=_frozen(PUMA560_POSES),
    singularity_kinds=_frozen(
        {"elbow": TRANSLATIONAL, "overhead": TRANSLATIONAL, "wrist": ROTATIONAL}
    ),
    adder=_add_puma560,
    model_factory=_puma560_model,
    posture_signs=_puma560_postures,
)


# -- the planar 3R arm --------------------------------------------------------------------


def _add_planar_3r(plant: MultibodyPlant, friction: bool) -> ModelInstanceIndex:
    # The 3R model file has no joint damping: friction changes nothing.
    return add_planar_3r(plant)


def _numeric_model(
    spec: RobotSpec, plant: MultibodyPlant, epsilons: Mapping[str, float] | None
) -> SingularityModel:
    from drake_singular.singularities.numeric import GenericSingularities

    if epsilons:
        raise ConfigurationError(
            f"{spec.name}: its numeric singularity model has no named singularities to "
            f"set ε for, got {dict(epsilons)}"
        )
    return GenericSingularities(plant, spec.operational_frame(plant), task_rows=spec.task_rows)


def _no_postures(posture: str) -> dict[str, float]:
    return {}


PLANAR_3R = RobotSpec(
    name="planar_3r",
    joint_names=PLANAR_3R_JOINT_NAMES,
    frame="ee",  # origin = the tip of link3
    task_rows=PLANAR_TASK_ROWS,
    poses=_frozen({}),
    singularity_kinds=_frozen({}),
    adder=_add_planar_3r,
    model_factory=_numeric_model,
    posture_signs=_no_postures,
)


# -- the KUKA LBR iiwa 14 (7 DoF, redundant for the 6-D task) ----------------------------


def _add_iiwa14(plant: MultibodyPlant, friction: bool) -> ModelInstanceIndex:
    return add_iiwa14(plant, friction=friction)


IIWA14 = RobotSpec(
    name="iiwa14",
    joint_names=IIWA14_JOINT_NAMES,
    frame="ee",  # the flange centre
    task_rows=FULL_TASK_ROWS,
    poses=_frozen(IIWA14_POSES),
    singularity_kinds=_frozen({}),  # the numeric model: no fixed names to script
    adder=_add_iiwa14,
    model_factory=_numeric_model,
    posture_signs=_no_postures,
)

#: Robot name → RobotSpec, filled here explicitly.
ROBOTS: Mapping[str, RobotSpec] = MappingProxyType(
    {PUMA560.name: PUMA560, PLANAR_3R.name: PLANAR_3R, IIWA14.name: IIWA14}
)


def get_robot(name: str) -> RobotSpec:
    """The RobotSpec named ``name``.

    Raises:
        UnknownNameError: ``name`` is not a key of :data:`ROBOTS`.
    """
    try:
        return ROBOTS[name]
    except (KeyError, TypeError):
        raise UnknownNameError("robot", name, ROBOTS) from None
