"""experiments.stress: run-time faults in closed loop (issue 7).

- NaN in ``X_WE_desired`` and ``V_WE_desired`` for 50 ms — "hold" rides through it and
  recovers tracking, "raise" stops the run naming the port.
- Slow: a target 0.5 m beyond reach, one inside the base, a waypoint 1 m away in 0.1 s;
  friction, an unknown payload, sensor noise and halved torque limits in the simulated
  plant only; repeated entries into and exits from the elbow + wrist locks.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from drake_singular.experiments import stress
from drake_singular.scenarios import Waypoint, load_scenario
from drake_singular.scenarios.closed_loop import build_closed_loop
from drake_singular.scenarios.run import run_scenario


def test_hold_rides_through_50_ms_of_nan_desired_inputs():
    r = stress.input_fault_run(mode="hold", start=0.3, duration=0.05, run_duration=1.0)
    assert r["completed"], r["error"]
    assert r["fault_steps"] == r["fault_steps_expected"] == 50
    assert r["input_fault_during"] == 1.0 and r["input_fault_outside"] == 0.0
    assert r["tau_finite"] and r["nonfinite_steps"] == 0
    assert r["max_torque_ratio"] <= 1.0
    # Before: tracking to 0.1 mm; the desired pose moves on during the hold, so the
    # error after it is a few mm (measured 3.1 mm) and is caught up within ~0.15 s.
    assert r["position_error_before_m"] < 1e-4
    assert r["peak_position_error_after_m"] < 0.01
    assert r["recovery_time_s"] is not None and r["recovery_time_s"] < 0.3
    assert r["final_position_error_m"] < 1e-4
    assert not r["unbounded"]


def test_raise_stops_the_run_at_the_fault_naming_the_port():
    r = stress.input_fault_run(mode="raise", start=0.1, duration=0.05, run_duration=0.3)
    assert not r["completed"]
    assert r["error"].startswith("InputPortError: input port 'V_WE_desired' has non-finite")
    assert r["sim_time_s"] == pytest.approx(0.1, abs=2e-3)
    r = stress.input_fault_run(
        mode="raise", start=0.1, duration=0.05, run_duration=0.3, corrupt=("X_WE",), value=math.inf
    )
    assert r["error"].startswith("InputPortError: input port 'X_WE_desired' has non-finite")


# ------------------------------------------------------------------- closed loop, slow
def _bounded(case):
    assert case["nonfinite_steps"] == 0 and not case["unbounded"], case
    assert case["max_torque_ratio"] <= 1.0 + 1e-12
    assert case["max_joint_speed_rad_s"] < stress.MAX_JOINT_SPEED_RAD_S


def _run(scenario):
    return stress.scenario_case(run_scenario(scenario), scenario)


@pytest.mark.slow
def test_target_beyond_reach_stretches_the_arm_into_the_elbow_lock():
    sc = stress.extreme_scenarios()["unreachable_0.5m_beyond_reach"]
    sc = dataclasses.replace(
        sc, waypoints=[dataclasses.replace(sc.waypoints[0], time=1.0)], duration=1.6
    )
    case = _run(sc)
    _bounded(case)
    # At the boundary: s_e → 0 and the error is the 0.5 m the target lies beyond it.
    assert case["final_abs_elbow_measure_max_m"] < 1e-3
    assert case["final_position_error_m"] == pytest.approx(0.5, abs=0.01)
    assert case["final_orientation_error_rad"] < 0.01
    assert "elbow" in case["final_active"]


@pytest.mark.slow
def test_target_inside_the_base_stays_bounded():
    sc = dataclasses.replace(stress.extreme_scenarios()["target_inside_base"], duration=2.0)
    case = _run(sc)
    _bounded(case)
    # The wrist centre can never be nearer joint 1's axis than d3 = 0.15 m: the target
    # (on the axis) stays ~0.6 m away, the arm at its joint limits.
    assert 0.3 < case["final_position_error_m"] < case["commanded_excursion_m"]


@pytest.mark.slow
def test_waypoint_1m_in_100ms_stays_bounded():
    sc = dataclasses.replace(stress.extreme_scenarios()["waypoint_1m_in_0.1s"], duration=1.0)
    case = _run(sc)
    _bounded(case)
    # The velocity-saturated catch-up (0.25 m/s) then closes the error steadily.
    assert case["max_position_error_m"] < 1.0
    assert case["final_position_error_m"] < case["max_position_error_m"] - 0.1


@pytest.mark.slow
def test_model_error_and_faults_change_the_plant_and_stay_stable():
    base = load_scenario("elbow_wrist_exit")
    # Shortened (exit in 1 s, 0.4 s hold) to keep the suite fast.
    base = dataclasses.replace(
        base,
        waypoints=[Waypoint(time=1.0, along="elbow", distance=-0.15)],
        duration=1.4,
        criteria=stress.NO_CRITERIA,
    )
    cases = {}
    for name, fields in stress.FAULT_VARIANTS.items():
        cases[name] = _run(dataclasses.replace(base, **fields))
        _bounded(cases[name])
        assert cases[name]["max_position_error_m"] < 0.02
    nominal = cases["nominal"]
    # Each fault really acts on the simulated plant (the controller's model is nominal):
    assert cases["friction"]["max_position_error_m"] > 10 * nominal["max_position_error_m"]
    assert cases["payload_1kg"]["final_position_error_m"] > 1e-3  # steady sag, no integrator
    # the noise shows in the torque, up to the output stage's rate bound (4 % per tick)
    noisy_step = cases["sensor_noise"]["max_torque_step_ratio"]
    assert 2 * nominal["max_torque_step_ratio"] < noisy_step <= 0.04 + 1e-9
    # The 1 s exit needs 0.59 of a limit (the 2 s one 0.36): with half the limits the
    # controller saturates for a while, and still exits without losing the arm.
    halved = cases["torque_limits_halved"]
    assert 2 * nominal["max_torque_ratio"] > 1.0
    assert halved["max_torque_ratio"] == 1.0 and halved["saturated_fraction"] > 0.0


@pytest.mark.slow
def test_model_error_and_faults_on_the_redundant_arm():
    base = load_scenario(stress.REDUNDANT_ARM_SCENARIO)  # iiwa 14, through q6 = 0
    base = dataclasses.replace(
        base,
        waypoints=[dataclasses.replace(base.waypoints[0], time=1.5)],
        duration=2.0,
        criteria=stress.NO_CRITERIA,
    )
    cases = {}
    for name, fields in stress.FAULT_VARIANTS.items():
        cases[name] = _run(dataclasses.replace(base, **fields))
        _bounded(cases[name])
    nominal = cases["nominal"]
    assert nominal["max_position_error_m"] < 1e-4  # m
    for name in ("friction", "sensor_noise", "torque_limits_halved"):
        assert cases[name]["max_position_error_m"] < 0.01
    assert cases["friction"]["max_position_error_m"] > 10 * nominal["max_position_error_m"]
    # An unknown 1 kg at the flange sags the arm by ~8 cm (no integrator): the task
    # stiffness is K_p Λ, and Λ at the flange is small along what the light wrist links
    # carry (BUILD_NOTES, known limits). Bounded, and far from the PUMA's millimetres.
    assert 0.01 < cases["payload_1kg"]["final_position_error_m"] < 0.15
    noisy_step = cases["sensor_noise"]["max_torque_step_ratio"]
    assert 2 * nominal["max_torque_step_ratio"] < noisy_step <= 0.04 + 1e-9


@pytest.mark.slow
def test_repeated_lock_entries_and_exits_do_not_drift():
    # Two in-out cycles of 2.5 s (the stress command runs 60 s of 5 s cycles).
    sc = stress.long_run_scenario(duration=5.0, leg=1.0, hold=0.25)
    loop = build_closed_loop(sc, log_ports=None, monitor_window=2.5)
    res = stress.simulate_closed_loop(loop, checkpoints=[2.5])
    assert res["error"] is None
    st = res["statistics"]
    assert st["steps"] == 5000 and st["nonfinite_steps"] == 0 and st["fault_steps"] == 0
    assert st["max_torque_ratio"] <= 1.0 and st["max_joint_speed_rad_s"] < 3.0
    first, second = st["windows"]
    assert first["max_position_error_m"] < 1e-3 and second["max_position_error_m"] < 1e-3
    assert second["rms_position_error_m"] < 1.5 * first["rms_position_error_m"]
    # No per-step log: memory stays flat between the checkpoints (MB).
    rss = res["rss_mb"]
    assert rss["end"]["current"] - rss["2.5"]["current"] < 20.0
