"""drake-singular: operational-space control at and through kinematic singularities.

Chang & Khatib (IROS 1995) on Drake: near a singularity the arm is treated as
redundant in the subspace orthogonal to the singular directions, and the null
space, through the dynamically consistent inverse J̄ = A⁻¹JᵀΛ, steers the
singular directions.
"""

__version__ = "0.1.0"

from drake_singular.laws.chang_khatib import ControllerGains  # noqa: E402
from drake_singular.opspace import (  # noqa: E402
    OpSpaceTerms,
    dynamically_consistent_inverse,
    eval_opspace_terms,
    lambda_,
    mu,
    null_space_projector,
    p_gravity,
    pinv_null_space_projector,
)
from drake_singular.robots import (  # noqa: E402
    PUMA560_JOINT_NAMES,
    add_planar_3r,
    add_puma560,
    model_path,
    package_map_with_models,
)
from drake_singular.scenarios.run import run_scenario  # noqa: E402
from drake_singular.singularities import Puma560Singularities, Singularity  # noqa: E402
from drake_singular.systems.controller import (  # noqa: E402
    PoseTrajectorySource,
    SingularityController,
    add_singularity_controller,
)

__all__ = [
    "ControllerGains",
    "PoseTrajectorySource",
    "SingularityController",
    "add_singularity_controller",
    "Puma560Singularities",
    "Singularity",
    "run_scenario",
    "__version__",
    "PUMA560_JOINT_NAMES",
    "add_planar_3r",
    "add_puma560",
    "model_path",
    "package_map_with_models",
    "OpSpaceTerms",
    "dynamically_consistent_inverse",
    "eval_opspace_terms",
    "lambda_",
    "mu",
    "null_space_projector",
    "p_gravity",
    "pinv_null_space_projector",
]
