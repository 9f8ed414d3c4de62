"""scenarios.schema: construction-time validation of scenarios (issue 7) — unknown names,
missing files, files that are not YAML, wrong types and impossible values: the error
names the file and the key.
"""

from __future__ import annotations

import re

import pytest

from drake_singular.laws.chang_khatib import ControllerGains
from drake_singular.scenarios import (
    Scenario,
    Waypoint,
    list_scenarios,
    load_scenario,
    load_scenario_file,
)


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
    # the joint-space keys (issue 14)
    (GOOD + "joint_limit_buffer: 0.0\n", "joint_limit_buffer", "must be > 0"),
    (GOOD + "posture_task: always\n", "posture_task", "auto, on or off"),
    (GOOD + "nominal_posture: [0, 0, 0]\n", "nominal_posture", "6 joints, got 3"),
    (GOOD + "nominal_posture: [0, 0, .nan, 0, 0, 0]\n", "nominal_posture", "finite"),
    (
        GOOD + "criteria: {min_limit_distance_rad: -1.0}\n",
        "criteria.min_limit_distance_rad",
        ">= 0",
    ),
    (GOOD + "singularity_model: fancy\n", "singularity_model", "default or numeric"),
    (
        GOOD + "singularity_model: numeric\nepsilons: {elbow: 0.05}\n",
        "epsilons",
        "not the numeric one",
    ),
    (
        GOOD + "joint_waypoints:\n  - {time: 1.0, q: [0, 0, 0]}\n",
        "joint_waypoints[0].q",
        "6 finite values",
    ),
    (
        GOOD + "joint_waypoints:\n  - {time: 1.0, q: [0, 0, 0, 0, 0, 0]}\n"
        "  - {time: 0.5, q: [0, 0, 0, 0, 0, 0]}\n",
        "joint_waypoints[1].time",
        "increase",
    ),
    (
        GOOD
        + "waypoints:\n  - {time: 1.0}\njoint_waypoints:\n  - {time: 2.0, q: [0, 0, 0, 0, 0, 0]}\n",
        "joint_waypoints",
        "not both",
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
