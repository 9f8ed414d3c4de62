"""The robot models shipped with drake-singular, found through Drake's PackageMap, and
the facts that belong to each model file (joint names, named poses, posture signs).

The URDFs are package data of ``drake_singular.models`` with a ``package.xml``
naming the package ``drake_singular``, so ``package://drake_singular/puma560.urdf``
resolves in an installed wheel exactly as in a source checkout.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex

from drake_singular.errors import ConfigurationError
from drake_singular.singularities.puma560 import PUMA560_JOINT_NAMES

PACKAGE_NAME = "drake_singular"
PUMA560_URL = f"package://{PACKAGE_NAME}/puma560.urdf"
PLANAR_3R_URL = f"package://{PACKAGE_NAME}/planar_3r.urdf"
IIWA14_URL = f"package://{PACKAGE_NAME}/iiwa14.urdf"
PLANAR_3R_JOINT_NAMES = ("joint1", "joint2", "joint3")

#: Named poses of the toolbox (rad).
PUMA560_POSES = {
    "qz": (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    "qr": (0.0, 1.5707963267948966, -1.5707963267948966, 0.0, 0.0, 0.0),
    "qs": (0.0, 0.0, -1.5707963267948966, 0.0, 0.0, 0.0),
    "qn": (0.0, 0.7853981633974483, -3.141592653589793, 0.0, 0.7853981633974483, 0.0),
}


def models_dir() -> Path:
    """The directory holding the URDFs and package.xml.

    Installed, it is the package ``drake_singular.models``; imported from a source
    checkout (the repository root on ``sys.path``, as worker processes started there
    have it), that package does not exist and the top-level ``models/`` is used.
    """
    try:
        path = Path(str(resources.files(f"{PACKAGE_NAME}.models")))
    except ModuleNotFoundError:
        path = Path(__file__).resolve().parents[2] / "models"
    if not (path / "package.xml").is_file():
        raise FileNotFoundError(f"drake_singular models: no package.xml in {path}")
    return path


def model_path(name: str) -> Path:
    """Absolute path of a shipped model file, e.g. ``model_path("puma560.urdf")``."""
    path = models_dir() / name
    if not path.is_file():
        known = sorted(p.name for p in models_dir().glob("*.urdf"))
        raise FileNotFoundError(f"drake_singular has no model {name!r}; it ships {known}")
    return path


def package_map_with_models(parser: Parser) -> Parser:
    """Registers the ``drake_singular`` package on ``parser``'s PackageMap (idempotent)."""
    package_map = parser.package_map()
    if not package_map.Contains(PACKAGE_NAME):
        package_map.Add(PACKAGE_NAME, str(models_dir()))
    return parser


def _add_welded(plant: MultibodyPlant, url: str, model_name: str | None) -> ModelInstanceIndex:
    if not isinstance(plant, MultibodyPlant):
        raise TypeError(f"plant must be a MultibodyPlant, got {type(plant).__name__}")
    if plant.is_finalized():
        raise ConfigurationError(
            "plant is already finalized; add the robot before plant.Finalize()"
        )
    parser = package_map_with_models(Parser(plant))
    if model_name is not None:
        # Parse under a free temporary name (e.g. "puma560_1"), then rename.
        parser.SetAutoRenaming(True)
    (instance,) = parser.AddModels(url=url)
    if model_name is not None:
        plant.RenameModelInstance(instance, model_name)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", instance), RigidTransform())
    return instance


def add_puma560(
    plant: MultibodyPlant, *, friction: bool = False, model_name: str | None = None
) -> ModelInstanceIndex:
    """Adds the PUMA 560 to ``plant`` with its ``base`` welded to the world origin.

    Bodies ``base``, ``link1`` … ``link6`` (the origin of ``link6`` is DH frame 6,
    the wrist centre), joints ``joint1`` … ``joint6`` with the toolbox's joint zeros,
    actuators with effort limits, rotor inertia and gear ratio (so
    ``CalcMassMatrix`` includes the reflected rotor inertia Jm·G²).

    Args:
        plant: an unfinalized MultibodyPlant.
        friction: if True, keep the joint-side viscous damping B·G² of the model
            file (N·m·s/rad) — for simulating an imperfect robot. If False (the
            default, and what a controller's model should use) damping is zero.
        model_name: optional model instance name (default ``puma560``).
    """
    instance = _add_welded(plant, PUMA560_URL, model_name)
    if not friction:
        for name in PUMA560_JOINT_NAMES:
            plant.GetJointByName(name, instance).set_default_damping(0.0)
    return instance


def add_planar_3r(plant: MultibodyPlant, *, model_name: str | None = None) -> ModelInstanceIndex:
    """Adds the 3R planar arm (horizontal plane, joint axes along world z), base welded.

    The operational point is the origin of body ``ee`` at the tip of ``link3``.
    """
    return _add_welded(plant, PLANAR_3R_URL, model_name)


#: The KUKA LBR iiwa 14's joints, base to flange.
IIWA14_JOINT_NAMES = tuple(f"iiwa_joint_{i}" for i in range(1, 8))

#: Named poses of the iiwa 14 (rad): ``zero`` (straight up; the elbow, shoulder and wrist
#: locks at once) and ``home`` (flange pointing down about 0.5 m in front of the base,
#: well conditioned: the singular values of its flange Jacobian are 1.86 … 0.25).
IIWA14_POSES = {
    "zero": (0.0,) * 7,
    "home": (0.0, 0.5, 0.0, -1.8, 0.0, 0.85, 0.0),
}


#: Viscous joint damping (N·m·s/rad) of Drake's iiwa14 description, for the simulated
#: arm of the ``friction`` variant (the model file itself has none).
IIWA14_JOINT_DAMPING = 0.5


def add_iiwa14(
    plant: MultibodyPlant, *, friction: bool = False, model_name: str | None = None
) -> ModelInstanceIndex:
    """Adds the KUKA LBR iiwa 14 (7 revolute joints, models/iiwa14.urdf), base welded.

    Its kinematics, limits and inertias are those of Drake's ``iiwa_description`` (see
    the model file's header and ``models/LICENSE-iiwa14.txt``); joint damping is zero,
    or :data:`IIWA14_JOINT_DAMPING` on every joint with ``friction``. The operational
    frame is ``ee``: the flange centre, 0.045 m beyond link 7, z along the flange normal.
    """
    instance = _add_welded(plant, IIWA14_URL, model_name)
    if friction:
        for index in plant.GetJointIndices(instance):
            joint = plant.get_mutable_joint(index)
            if joint.num_velocities() == 1:
                joint.set_default_damping(IIWA14_JOINT_DAMPING)
    return instance


def joint_effort_limits(plant: MultibodyPlant) -> list[float]:
    """Effort limit (N·m) of each actuator, in actuator order."""
    return [plant.get_joint_actuator(i).effort_limit() for i in plant.GetJointActuatorIndices()]


#: For the PUMA elbow, the sign of s_e for each posture: with the arm reaching forward
#: (q2 in (−π/2, π/2)), s_e < 0 puts the elbow above the shoulder→wrist line.
ELBOW_POSTURE_SIGNS = {"up": -1.0, "down": 1.0, "+": 1.0, "-": -1.0}


#: The rows of [ω; v] an arm moving in the horizontal plane controls: ωz, vx, vy.
PLANAR_TASK_ROWS = (2, 3, 4)


def elbow_posture_sign(posture: str) -> float:
    """The sign (±1) of the PUMA's s_e for ``posture`` (see :data:`ELBOW_POSTURE_SIGNS`).

    Raises:
        ConfigurationError: ``posture`` is not a key of :data:`ELBOW_POSTURE_SIGNS`.
    """
    if posture not in ELBOW_POSTURE_SIGNS:
        raise ConfigurationError(
            f"posture must be one of {list(ELBOW_POSTURE_SIGNS)}, got {posture!r}"
        )
    return ELBOW_POSTURE_SIGNS[posture]
