"""Singularity analysis: factors sᵢ(q), neighbourhoods, singular directions and frames.

One interface, :class:`SingularityModel` (:mod:`.base`), with two implementations:

- :class:`Puma560Singularities` (:mod:`.puma560`) — analytic, from the factorization
  of det J of the PUMA 560 (method.md): elbow lock (Type 1), overhead lock (Type 2),
  wrist lock (Type 2).
- :class:`GenericSingularities` (:mod:`.numeric`) — numeric, for any arm (SVD of the
  Jacobian blocks).

:mod:`.frame` builds the block-wise singular frame and the reduced Jacobian from the
directions (Chang & Khatib 1995, section 4).
"""

from drake_singular.singularities.base import (
    CONTROL_RADIUS,
    ROTATIONAL,
    TRANSLATIONAL,
    Kind,
    Singularity,
    SingularityModel,
)
from drake_singular.singularities.frame import (
    ReducedOpspace,
    reduced_jacobian,
    reduced_opspace,
    singular_frame,
    wrist_centre_jacobian,
)
from drake_singular.singularities.numeric import GenericSingularities
from drake_singular.singularities.puma560 import (
    PUMA560_JOINT_NAMES,
    PUMA560_SINGULARITIES,
    Puma560Singularities,
    PumaFactors,
    is_puma560,
)

__all__ = [
    "PUMA560_JOINT_NAMES",
    "PUMA560_SINGULARITIES",
    "CONTROL_RADIUS",
    "is_puma560",
    "ROTATIONAL",
    "TRANSLATIONAL",
    "GenericSingularities",
    "Kind",
    "Puma560Singularities",
    "PumaFactors",
    "ReducedOpspace",
    "Singularity",
    "SingularityModel",
    "reduced_jacobian",
    "reduced_opspace",
    "singular_frame",
    "wrist_centre_jacobian",
]
