"""The paper's PUMA scenarios as closed-loop Drake simulations, with the issue's
acceptance figures asserted on the metrics (the same numbers the JSON reports)."""

import numpy as np
import pytest

from drake_singular.robots import elbow_posture_sign
from drake_singular.scenarios import list_scenarios, load_scenario
from drake_singular.scenarios.run import compute_metrics, run_scenario

pytestmark = pytest.mark.slow

SCENARIOS = [
    ("elbow_wrist_exit", "up"),
    ("elbow_wrist_exit", "down"),
    ("elbow_enter", None),
    ("wrist_turn", None),
    ("overhead_cross", None),
    ("line_through_wrist", None),
]
METRIC_KEYS = {
    "max_position_error_m",
    "max_orthogonal_error_m",
    "max_orientation_error_rad",
    "final_position_error_m",
    "final_orientation_error_rad",
    "max_joint_speed_rad_s",
    "max_torque_ratio",
    "max_torque_step_ratio",
    "saturated_fraction",
    "nan",
    "singularities_entered",
    "final_measures",
    "sim_time_s",
    "wall_time_s",
}
LOG_KEYS = {"t", "q", "v", "tau", "p_WE_desired", "R_WE_desired", "measures"}


@pytest.fixture(scope="module")
def results():
    return {(name, posture): run_scenario(name, posture=posture) for name, posture in SCENARIOS}


def test_builtin_scenarios_are_listed():
    assert {name for name, _ in SCENARIOS} <= set(list_scenarios())


@pytest.mark.parametrize("name,posture", SCENARIOS)
def test_acceptance(results, name, posture):
    m = results[(name, posture)].metrics
    assert METRIC_KEYS <= set(m)
    assert m["nan"] is False
    assert m["max_orthogonal_error_m"] <= 0.002
    if name != "wrist_turn":  # its command is about the lost direction until turned
        assert m["max_orientation_error_rad"] <= 0.01
    assert m["final_position_error_m"] <= 0.001
    assert m["final_orientation_error_rad"] <= 0.005
    assert m["max_joint_speed_rad_s"] <= 3.0
    assert m["max_torque_ratio"] <= 1.0
    assert m["max_torque_step_ratio"] <= 0.05
    assert m["sim_time_s"] == pytest.approx(load_scenario(name).duration, abs=2e-3)
    assert m["passed"], m["failures"]


@pytest.mark.parametrize("posture", ["up", "down"])
def test_elbow_wrist_exit_leaves_both_with_the_requested_posture(results, posture):
    m = results[("elbow_wrist_exit", posture)].metrics
    log = results[("elbow_wrist_exit", posture)].log
    # It starts exactly at both locks ...
    assert abs(log["measures"][0, 0]) < 1e-12 and abs(log["measures"][0, 2]) < 1e-12
    assert set(m["singularities_entered"]) >= {"elbow", "wrist"}
    # ... and leaves both, on the requested side of the elbow lock.
    assert m["final_active"] == []
    assert np.sign(m["final_measures"]["elbow"]) == elbow_posture_sign(posture)
    assert abs(m["final_measures"]["elbow"]) > 0.04 and abs(m["final_measures"]["wrist"]) > 0.1
    # Figures a careful implementation reaches (issue 4): well inside the floors.
    assert m["max_orthogonal_error_m"] < 3e-4
    assert m["max_joint_speed_rad_s"] < 1.5
    assert m["max_torque_step_ratio"] < 0.03


def test_elbow_enter_reaches_the_lock(results):
    m = results[("elbow_enter", None)].metrics
    assert abs(m["final_measures"]["elbow"]) <= 0.0005
    assert "elbow" in m["final_active"]


def test_wrist_turn_turns_the_direction_then_rotates(results):
    log = results[("wrist_turn", None)].log
    q = log["q"]
    # q4 and q6 counter-rotate by about 90° (the null-space turn), then q5 does the 30°.
    assert abs(q[-1, 3] - q[0, 3]) == pytest.approx(np.pi / 2, abs=0.15)
    assert abs(q[-1, 4]) == pytest.approx(np.deg2rad(30), abs=0.02)
    assert np.max(np.abs(log["p_WE"] - log["p_WE"][0])) < 1e-4  # wrist centre held (m)


def test_log_has_the_documented_arrays(results):
    log = results[("elbow_wrist_exit", "up")].log
    assert LOG_KEYS <= set(log)
    n = len(log["t"])
    assert log["q"].shape == (n, 6) and log["tau"].shape == (n, 6)
    assert log["R_WE_desired"].shape == (n, 3, 3) and log["p_WE_desired"].shape == (n, 3)
    np.testing.assert_allclose(np.diff(log["t"]), 1e-3, atol=1e-9)  # 1 kHz, no duplicates
    # The metrics are a function of the log.
    again = compute_metrics(log, load_scenario("elbow_wrist_exit"))
    assert (
        again["max_orthogonal_error_m"]
        == results[("elbow_wrist_exit", "up")].metrics["max_orthogonal_error_m"]
    )
