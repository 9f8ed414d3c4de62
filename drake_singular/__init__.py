"""drake-singular: operational-space control at and through kinematic singularities.

Chang & Khatib (IROS 1995) on Drake: near a singularity the arm is treated as
redundant in the subspace orthogonal to the singular directions, and the null
space, through the dynamically consistent inverse J̄ = A⁻¹JᵀΛ, steers the
singular directions.

This module is the public surface. The package map (README.md, "Package map"):

- ``opspace``: Λ, J̄, μ, p, projectors, the prioritized dynamically consistent hierarchy.
- ``singularities``: the singularity models (analytic PUMA 560, numeric SVD for any arm).
- ``laws``: torque laws behind one ABC (the Chang–Khatib strategy, the OSC baselines).
- ``systems``: Drake LeafSystems (the controller taking a law, diffik, trajectory sources).
- ``robots``: the registry of shipped arms (model files, frames, task rows, named poses).
- ``scenarios``: YAML scenarios, the closed-loop diagram, metrics and criteria.
- ``experiments`` (benchmarks, stress, sweeps, the 3R experiment), ``viz`` (plots,
  Meshcat replays) and ``cli`` (the ``drake-singular`` command) build on the above.
"""

__version__ = "0.1.0"

from drake_singular.errors import (  # noqa: E402
    ConfigurationError,
    DrakeSingularError,
    InputPortError,
    ScenarioError,
    UnknownNameError,
)
from drake_singular.laws.base import DesiredMotion, TickResult, TorqueLaw  # noqa: E402
from drake_singular.laws.chang_khatib import ChangKhatibLaw, ControllerGains  # noqa: E402
from drake_singular.laws.compiled import CompiledChangKhatibLaw  # noqa: E402
from drake_singular.laws.joint_space import JointLimits, PostureTask, VelocityLimits  # noqa: E402
from drake_singular.laws.osc import (  # noqa: E402
    AdaptiveDampedOscLaw,
    DampedOscLaw,
    PinvOscLaw,
    TruncatedOscLaw,
)
from drake_singular.opspace import (  # noqa: E402
    OpSpaceTerms,
    dynamically_consistent_inverse,
    eval_opspace_terms,
    lambda_,
    mu,
    null_space_projector,
    p_gravity,
    pinv_null_space_projector,
    prioritized_torques,
)
from drake_singular.robots import (  # noqa: E402
    PUMA560_JOINT_NAMES,
    ROBOTS,
    RobotSpec,
    add_planar_3r,
    add_puma560,
    get_robot,
    model_path,
    package_map_with_models,
)
from drake_singular.scenarios import Scenario, load_scenario  # noqa: E402
from drake_singular.scenarios.closed_loop import ClosedLoop, build_closed_loop  # noqa: E402
from drake_singular.scenarios.controllers import CONTROLLERS  # noqa: E402
from drake_singular.scenarios.run import run_scenario  # noqa: E402
from drake_singular.singularities import (  # noqa: E402
    GenericSingularities,
    Kind,
    Puma560Singularities,
    PumaFactors,
    Singularity,
    SingularityModel,
)
from drake_singular.systems.controller import (  # noqa: E402
    SingularityController,
    add_singularity_controller,
)
from drake_singular.systems.diffik import DiffIkController  # noqa: E402
from drake_singular.systems.osc import (  # noqa: E402
    AdaptiveDampedOsc,
    DampedOsc,
    PinvOsc,
    TruncatedOsc,
)
from drake_singular.systems.trajectory import PoseTrajectorySource  # noqa: E402

__all__ = [
    "__version__",
    # errors
    "DrakeSingularError",
    "ConfigurationError",
    "InputPortError",
    "ScenarioError",
    "UnknownNameError",
    # operational-space math
    "OpSpaceTerms",
    "eval_opspace_terms",
    "lambda_",
    "dynamically_consistent_inverse",
    "mu",
    "p_gravity",
    "null_space_projector",
    "pinv_null_space_projector",
    "prioritized_torques",
    # singularity models
    "Singularity",
    "Kind",
    "SingularityModel",
    "Puma560Singularities",
    "PumaFactors",
    "GenericSingularities",
    # torque laws
    "TorqueLaw",
    "TickResult",
    "DesiredMotion",
    "ControllerGains",
    "ChangKhatibLaw",
    "CompiledChangKhatibLaw",
    "JointLimits",
    "VelocityLimits",
    "PostureTask",
    "PinvOscLaw",
    "DampedOscLaw",
    "AdaptiveDampedOscLaw",
    "TruncatedOscLaw",
    # Drake systems
    "SingularityController",
    "add_singularity_controller",
    "PinvOsc",
    "DampedOsc",
    "AdaptiveDampedOsc",
    "TruncatedOsc",
    "DiffIkController",
    "PoseTrajectorySource",
    # robots
    "RobotSpec",
    "ROBOTS",
    "get_robot",
    "add_puma560",
    "add_planar_3r",
    "model_path",
    "package_map_with_models",
    "PUMA560_JOINT_NAMES",
    # scenarios
    "Scenario",
    "load_scenario",
    "run_scenario",
    "build_closed_loop",
    "ClosedLoop",
    "CONTROLLERS",
]
