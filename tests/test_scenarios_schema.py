"""Construction-time validation (issue 7): every bad argument raises ValueError at once,
naming the argument and its value — never a failure deep inside a simulation.

Covers the SingularityController (plant, frame, singularity model, gains, control
period, modes, limits), the singularity models' εᵢ, robot and scenario names, and
scenario files (missing, not YAML, wrong types, impossible values): the error names
the file and the key.
"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant

from drake_singular.laws.chang_khatib import ControllerGains
from drake_singular.robots import add_puma560, get_robot, model_path
from drake_singular.scenarios import (
    NAMED_SINGULARITIES,
    Scenario,
    Waypoint,
    list_scenarios,
    load_scenario,
    load_scenario_file,
)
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


# --------------------------------------------------------------------------- epsilons
@pytest.mark.parametrize(
    "epsilons, message",
    [
        ({"elbow": 0.0}, "epsilon for 'elbow' must be finite and > 0, got 0.0"),
        ({"wrist": -0.1}, "epsilon for 'wrist' must be finite and > 0, got -0.1"),
        ({"overhead": math.nan}, "epsilon for 'overhead' must be finite and > 0, got nan"),
        ({"elbow": "wide"}, "epsilon for 'elbow' must be a number > 0, got 'wide'"),
        ({"elbo": 0.04}, "unknown singularity 'elbo'"),
    ],
)
def test_bad_epsilons_are_rejected(puma_plant, epsilons, message):
    with pytest.raises(ValueError, match=message):
        Puma560Singularities(puma_plant, epsilons=epsilons)


@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, "x"])
def test_bad_generic_epsilons_are_rejected(puma_plant, value):
    with pytest.raises(ValueError, match="epsilon_translational"):
        GenericSingularities(
            puma_plant, puma_plant.GetFrameByName("link6"), epsilon_translational=value
        )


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


# ------------------------------------------------------------------- robots and models
def test_unknown_robot_is_rejected():
    known = "known: puma560, planar_3r"
    with pytest.raises(ValueError, match=f"unknown robot 'kuka'; {known}"):
        get_robot("kuka")
    with pytest.raises(ValueError, match="key 'robot': unknown robot 'kuka'"):
        Scenario(robot="kuka", q0=[0.0] * 6).validate()


def test_missing_model_file_is_named():
    with pytest.raises(FileNotFoundError, match="no model 'kuka.urdf'.*puma560.urdf"):
        model_path("kuka.urdf")


def test_robot_added_to_a_finalized_plant_is_rejected(puma_plant):
    with pytest.raises(ValueError, match="already finalized"):
        add_puma560(puma_plant)


def test_named_singularities_match_the_puma_model(puma_plant):
    ctx = puma_plant.CreateDefaultContext()
    sings = Puma560Singularities(puma_plant).analyze(puma_plant, ctx, np.zeros(6))
    assert {s.name: s.kind for s in sings} == NAMED_SINGULARITIES["puma560"]


# -------------------------------------------------------------------------- scenarios
def test_unknown_scenario_name_is_rejected_listing_the_known_ones():
    with pytest.raises(ValueError, match="unknown scenario 'nope'; known: .*elbow_wrist_exit"):
        load_scenario("nope")


def test_missing_scenario_file_is_named(tmp_path):
    path = tmp_path / "missing.yaml"
    with pytest.raises(FileNotFoundError, match="scenario file not found: .*missing.yaml"):
        load_scenario(str(path))


def test_builtin_scenarios_still_load():
    names = list_scenarios()
    assert {"elbow_wrist_exit", "line_through_wrist", "wrist_turn"} <= set(names)
    for name in names:
        load_scenario(name)


GOOD = "name: x\nrobot: puma560\nq0: [0.0, 0.3, -1.2, 0.0, 0.6, 0.0]\n"

BAD_FILES = [
    # (YAML text, the key the error must name, and more of the message)
    ("name: x\n  robot: [puma560\n", None, "not valid YAML"),
    ("", None, "YAML root"),
    ("name: x\nrobot: puma560\nq0: [0, 0, 0]\n", "q0", "6 joints, got 3"),
    (GOOD + "duraton: 3.0\n", "duraton", "unknown to the schema"),
    (GOOD + "duration: abc\n", "duration", "abc"),
    (GOOD + "duration: -1.0\n", "duration", "must be > 0"),
    (GOOD + "time_step: 0.1\n", "time_step", r"\(0, 0.01\]"),
    (GOOD + "posture: left\n", "posture", "left"),
    (GOOD + "gains: {kp_position: -1}\n", "gains", "kp_position must be finite and > 0"),
    (GOOD + "gains: {kp_position: fast}\n", "gains.kp_position", "fast"),
    (GOOD + "gains: {kp_posture: 1.0}\n", "gains.kp_posture", "kp_posture"),
    (GOOD + "epsilons: {elbo: 0.04}\n", "epsilons.elbo", "no singularity 'elbo'"),
    (GOOD + "epsilons: {elbow: 0.0}\n", "epsilons.elbow", "must be > 0"),
    (GOOD + "snap_to: [elbw]\n", "snap_to[0]", "no singularity 'elbw'"),
    (GOOD + "payload_kg: -1.0\n", "payload_kg", "must be >= 0"),
    (GOOD + "q_noise_rad: .nan\n", "q_noise_rad", "must be >= 0"),
    (GOOD + "torque_limit_scale: 0.0\n", "torque_limit_scale", "must be > 0"),
    (GOOD + "criteria: {max_torque_ratio: -1.0}\n", "criteria.max_torque_ratio", ">= 0"),
    (
        GOOD + "criteria: {final_abs_measure: {knee: 0.1}}\n",
        "criteria.final_abs_measure.knee",
        "singularity",
    ),
    (GOOD + "waypoints:\n  - {time: 0.0}\n", "waypoints[0].time", "increase"),
    (GOOD + "waypoints:\n  - {time: 1.0}\n  - {time: 0.5}\n", "waypoints[1].time", "increase"),
    (GOOD + "waypoints:\n  - {time: 1.0, offset: [0.1]}\n", "waypoints[0].offset", "3 values"),
    (GOOD + "waypoints:\n  - {time: 1.0, offset: [a, 0, 0]}\n", "waypoints[0].offset", "a"),
    (
        GOOD + "waypoints:\n  - {time: 1.0, position: [0, .inf, 0]}\n",
        "waypoints[0].position",
        "3 finite",
    ),
    (
        GOOD + "waypoints:\n  - {time: 1.0, axis: [0, 0, 0], angle: 0.1}\n",
        "waypoints[0].axis",
        "non-zero",
    ),
    (
        GOOD + "waypoints:\n  - {time: 1.0, along: elbw, distance: 0.1}\n",
        "waypoints[0].along",
        "not a translational singularity",
    ),
    (
        GOOD + "waypoints:\n  - {time: 1.0, along: wrist, distance: 0.1}\n",
        "waypoints[0].along",
        "not a translational singularity",
    ),
    (
        GOOD + "waypoints:\n  - {time: 1.0, along: overhead, until_singular: true}\n",
        "waypoints[0].until_singular",
        "elbow only",
    ),
    (
        GOOD + "waypoints:\n  - {time: 1.0, until_singular: true}\n",
        "waypoints[0].until_singular",
        "needs 'along'",
    ),
    (
        GOOD + "waypoints:\n  - {time: 1.0, rotate_about: elbow, angle: 0.1}\n",
        "waypoints[0].rotate_about",
        "not a rotational singularity",
    ),
    (GOOD + "waypoints:\n  - {time: 1.0, distance: .nan}\n", "waypoints[0].distance", "finite"),
    (GOOD + "waypoints:\n  - {time: 5.0}\nduration: 3.0\n", "duration", "before the last"),
    (
        "name: x\nrobot: planar_3r\nq0: [0.0, 0.5, 0.5]\nsnap_to: [elbow]\n",
        "snap_to[0]",
        "planar_3r has no singularity",
    ),
]


@pytest.mark.parametrize("text, key, message", BAD_FILES)
def test_malformed_scenario_file_names_the_file_and_the_key(tmp_path, text, key, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ValueError) as info:
        load_scenario_file(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}: "), msg
    if key is not None:
        assert f"key '{key}'" in msg, msg
    assert re.search(message, msg), msg


def test_scenario_yaml_with_gains_and_optional_lists_loads(tmp_path):
    # Both used to fail inside yaml_load_typed: ControllerGains' postponed annotations
    # (AssertionError) and, on drake 1.51, Optional[typing.List[float]] (TypeError).
    path = tmp_path / "ok.yaml"
    path.write_text(
        GOOD
        + "gains: {kp_position: 300, kd_position: 35.0}\n"
        + "waypoints:\n"
        + "  - {time: 1.0, position: [0.6, -0.15, 0.9]}\n"
        + "  - {time: 2.0, axis: [0, 0, 1], angle: 0.2}\n"
        + "  - {time: 3.0, rpy: [0.1, 0.2, 0.3]}\n"
    )
    s = load_scenario_file(path)
    assert s.gains.kp_position == 300.0 and s.gains.kd_position == 35.0
    assert s.gains.kp_orientation == ControllerGains().kp_orientation
    assert s.waypoints[0].position == [0.6, -0.15, 0.9]
    assert s.waypoints[1].axis == [0.0, 0.0, 1.0]
    assert s.waypoints[2].rpy == [0.1, 0.2, 0.3]


def test_scenario_built_in_python_is_validated_too():
    s = Scenario(q0=[0.0] * 6, waypoints=[Waypoint(time=1.0, along="knee")])
    with pytest.raises(ValueError, match="scenario: key 'waypoints\\[0\\].along': 'knee'"):
        load_scenario(s)


def test_operational_frame_of_each_robot(puma_plant, planar_3r_plant):
    assert get_robot("puma560").operational_frame(puma_plant).name() == "link6"
    assert get_robot("planar_3r").operational_frame(planar_3r_plant).name() == "ee"
