"""Controller arguments (systems.arguments): every bad argument is rejected at construction,
naming the argument and the value."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant

from drake_singular.laws.chang_khatib import ControllerGains
from drake_singular.robots import add_puma560, get_robot
from drake_singular.singularities import Puma560Singularities
from drake_singular.singularities.numeric import GenericSingularities
from drake_singular.systems.controller import SingularityController


@pytest.fixture(scope="module")
def other_puma():
    return get_robot("puma560").make_plant()


def controller(plant, **kw):
    return SingularityController(plant, plant.GetFrameByName("link6"), **kw)


# ------------------------------------------------------------------ plant and frame
def test_unfinalized_plant_is_rejected():
    plant = MultibodyPlant(0.0)
    add_puma560(plant)
    with pytest.raises(ValueError, match="finalized"):
        SingularityController(plant, plant.GetFrameByName("link6"))


def test_not_a_plant_is_rejected(puma_plant):
    with pytest.raises(ValueError, match="MultibodyPlant, got NoneType"):
        SingularityController(None, puma_plant.GetFrameByName("link6"))
    with pytest.raises(ValueError, match="Frame, got str"):
        SingularityController(puma_plant, "link6")


def test_frame_of_another_plant_with_the_same_name_is_rejected(puma_plant, other_puma):
    frame = other_puma.GetFrameByName("link6")
    assert frame.name() == puma_plant.GetFrameByName("link6").name()
    assert frame.index() == puma_plant.GetFrameByName("link6").index()  # same index, too
    with pytest.raises(ValueError, match="'link6' is not a frame of this plant"):
        SingularityController(puma_plant, frame)
    # The numeric model checks the same.
    with pytest.raises(ValueError, match="'link6' is not a frame of this plant"):
        GenericSingularities(puma_plant, frame)
    # Its own frame is fine.
    assert controller(puma_plant).singularity_names() == ("elbow", "overhead", "wrist")


def test_singularity_model_for_the_wrong_plant_is_rejected(puma_plant, other_puma, planar_3r_plant):
    # The PUMA's analytic model cannot be built on the 3R plant ...
    with pytest.raises(ValueError, match="not a PUMA 560.*it has 3 positions"):
        Puma560Singularities(planar_3r_plant)
    # ... nor one built on a PUMA be handed to a controller of the 3R plant,
    with pytest.raises(ValueError, match=r"another plant \(6 positions\).*\(3 positions\)"):
        SingularityController(
            planar_3r_plant,
            planar_3r_plant.GetFrameByName("ee"),
            singularities=Puma560Singularities(puma_plant),
        )
    # or of another PUMA plant (its frames belong to that plant).
    with pytest.raises(ValueError, match="another plant"):
        controller(other_puma, singularities=Puma560Singularities(puma_plant))
    with pytest.raises(ValueError, match="SingularityModel, got str"):
        controller(puma_plant, singularities="puma560")


# ------------------------------------------------------------------------------ gains
@pytest.mark.parametrize(
    "field, value, message",
    [
        ("kp_position", 0.0, "kp_position must be finite and > 0, got 0.0"),
        ("kd_position", -40.0, "kd_position must be finite and > 0, got -40.0"),
        ("kp_orientation", math.nan, "kp_orientation must be finite and > 0, got nan"),
        ("kd_null", math.inf, "kd_null must be finite and > 0, got inf"),
        ("kp_measure", "400", "kp_measure must be a number, got '400'"),
        ("kd_measure", True, "kd_measure must be a number, got True"),
        ("kp_direction", None, "kp_direction must be a number, got None"),
        ("max_catchup_linear", [0.25], r"max_catchup_linear must be a number, got \[0.25\]"),
        ("blend", 1.0, r"blend must be in \(0, 1\), got 1.0"),
        ("blend", 0.0, "blend must be finite and > 0, got 0.0"),
    ],
)
def test_bad_gains_are_rejected_naming_field_and_value(puma_plant, field, value, message):
    gains = dataclasses.replace(ControllerGains(), **{field: value})
    with pytest.raises(ValueError, match=f"ControllerGains.{message}"):
        controller(puma_plant, gains=gains)


def test_gains_of_the_wrong_type_are_rejected(puma_plant):
    with pytest.raises(ValueError, match="gains must be a ControllerGains, got dict"):
        controller(puma_plant, gains={"kp_position": 400.0})


def test_numpy_gains_are_accepted(puma_plant):
    gains = ControllerGains(kp_position=np.float64(300.0), kd_null=np.int64(10))
    controller(puma_plant, gains=gains)


# ------------------------------------------------------------- other controller arguments
@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"control_period": 0.0}, "control_period must be a number > 0"),
        ({"control_period": math.nan}, "control_period must be a number > 0 .s., got nan"),
        ({"control_period": "1ms"}, "control_period must be a number > 0 .s., got '1ms'"),
        ({"on_invalid_input": "ignore"}, "on_invalid_input must be one of .*'ignore'"),
        ({"effort_limits": [1.0, 2.0]}, "effort_limits must be 6 values"),
        ({"effort_limits": [1.0, 2.0, 3.0, 4.0, 5.0, 0.0]}, "effort_limits must be 6 values"),
        ({"effort_limits": [math.nan] * 6}, "effort_limits must be 6 values"),
        ({"p_EoEp_E": (0.0, 0.0, math.nan)}, "p_EoEp_E must be 3 finite numbers"),
        ({"p_EoEp_E": (0.0, 0.0)}, "p_EoEp_E must be 3 finite numbers"),
        ({"postures": {"elbow": 0}}, "posture for 'elbow' must be \\+1 or -1, got 0"),
        ({"postures": {"knee": 1}}, "posture for unknown singularity 'knee'"),
    ],
)
def test_bad_controller_arguments_are_rejected(puma_plant, kwargs, message):
    with pytest.raises(ValueError, match=message):
        controller(puma_plant, **kwargs)
