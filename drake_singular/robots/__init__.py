"""The robots drake-singular ships: the model files (:mod:`.models`) and the registry of
robot facts (:mod:`.registry`: :class:`RobotSpec`, :data:`ROBOTS`, :func:`get_robot`)."""

from drake_singular.robots.models import (
    ELBOW_POSTURE_SIGNS,
    PACKAGE_NAME,
    PLANAR_3R_JOINT_NAMES,
    PLANAR_3R_URL,
    PLANAR_TASK_ROWS,
    PUMA560_JOINT_NAMES,
    PUMA560_POSES,
    PUMA560_URL,
    add_planar_3r,
    add_puma560,
    elbow_posture_sign,
    joint_effort_limits,
    model_path,
    models_dir,
    package_map_with_models,
)
from drake_singular.robots.registry import (
    FULL_TASK_ROWS,
    PLANAR_3R,
    PUMA560,
    ROBOTS,
    RobotSpec,
    get_robot,
)
from drake_singular.singularities.puma560 import is_puma560

__all__ = [
    "ELBOW_POSTURE_SIGNS",
    "FULL_TASK_ROWS",
    "PACKAGE_NAME",
    "PLANAR_3R",
    "PLANAR_3R_JOINT_NAMES",
    "PLANAR_3R_URL",
    "PLANAR_TASK_ROWS",
    "PUMA560",
    "PUMA560_JOINT_NAMES",
    "PUMA560_POSES",
    "PUMA560_URL",
    "ROBOTS",
    "RobotSpec",
    "add_planar_3r",
    "add_puma560",
    "elbow_posture_sign",
    "get_robot",
    "is_puma560",
    "joint_effort_limits",
    "model_path",
    "models_dir",
    "package_map_with_models",
]
