"""The paper's first experiment (Chang & Khatib 1995, Figs. 1–2): null-space motion of a
3R arm under the dynamically consistent and the pseudo-inverse projector.

:mod:`.controller` holds :class:`NullSpaceDemoController`; :mod:`.experiment` the
scenario (:class:`NullSpace3RConfig`), the runs (:func:`run_nullspace_3r`) and their
figures.
"""

from drake_singular.experiments.nullspace_3r.controller import PROJECTORS, NullSpaceDemoController
from drake_singular.experiments.nullspace_3r.experiment import (
    NullSpace3RConfig,
    figures,
    link_lengths_3r,
    make_planar_3r_plant,
    run_nullspace_3r,
    self_motion_posture,
    simulate_nullspace_3r,
)

__all__ = [
    "PROJECTORS",
    "NullSpace3RConfig",
    "NullSpaceDemoController",
    "figures",
    "link_lengths_3r",
    "make_planar_3r_plant",
    "run_nullspace_3r",
    "self_motion_posture",
    "simulate_nullspace_3r",
]
