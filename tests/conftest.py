"""Shared fixtures: the robots' plants (built once per session) and the PUMA's DH lengths.

Plants are finalized and never modified by a test, so they are session-scoped. The
``Arm`` fixtures share one Context: its methods set q before every evaluation; a test
that fixes ports or keeps a state uses ``arm.context(q, v)`` (a fresh Context).
"""

from __future__ import annotations

import pytest
from _robots import Arm, read_puma_dh
from _singular import puma_configurations

from drake_singular.robots import PLANAR_TASK_ROWS, get_robot
from drake_singular.scenarios import load_scenario
from drake_singular.singularities import Puma560Singularities
from drake_singular.singularities.numeric import GenericSingularities
from drake_singular.systems.controller import effort_limits_of


@pytest.fixture(scope="session")
def puma_plant():
    """The PUMA 560 alone in a continuous (time step 0) finalized plant."""
    return get_robot("puma560").make_plant()


@pytest.fixture(scope="session")
def puma(puma_plant):
    """The PUMA as an ``Arm`` at ``link6`` (wrist centre), 6-D task, with its analytic
    model (``.model``) and the numeric one (``.generic``)."""
    arm = Arm(puma_plant, "link6")
    arm.model = Puma560Singularities(puma_plant)
    arm.generic = GenericSingularities(puma_plant, arm.frame)
    return arm


@pytest.fixture(scope="session")
def puma_dh(puma_plant):
    """The PUMA's DH lengths read from the model file (m)."""
    return read_puma_dh(puma_plant)


@pytest.fixture(scope="session")
def planar_3r_plant():
    """The planar 3R arm alone in a continuous finalized plant."""
    return get_robot("planar_3r").make_plant()


@pytest.fixture(scope="session")
def planar_3r(planar_3r_plant):
    """The 3R arm as an ``Arm`` at ``ee``, task rows (ωz, vx, vy), numeric model ``.generic``."""
    arm = Arm(planar_3r_plant, "ee", rows=list(PLANAR_TASK_ROWS))
    arm.generic = GenericSingularities(planar_3r_plant, arm.frame, task_rows=PLANAR_TASK_ROWS)
    return arm


@pytest.fixture(scope="session")
def configs(puma):
    """The exact PUMA lock configurations: name -> (q, set of exact locks)."""
    return puma_configurations(puma.model, puma)


@pytest.fixture(scope="session")
def baseline_setup(puma_plant):
    """(Fig. 4 scenario, PUMA plant, link6, effort limits): what a controller kind is built from."""
    frame = puma_plant.GetFrameByName("link6")
    return load_scenario("elbow_wrist_exit"), puma_plant, frame, effort_limits_of(puma_plant)
