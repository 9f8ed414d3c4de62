"""Run-time faults (issue 7): bad inputs, unreachable and too-fast commands, model error.

- FixValue + Eval: NaN/inf on every input port raises a ValueError naming the port and
  showing the value (default), or, with ``on_invalid_input="hold"``, outputs gravity
  compensation plus joint damping (checked against the puma_plant: −τ_g(q) − k_d,null·M(q)v)
  and sets ``input_fault``. Wrong sizes and types are rejected by Drake at FixValue or
  Connect, with the port's name.
- Closed loop: NaN in ``X_WE_desired`` and ``V_WE_desired`` for 50 ms — "hold" rides
  through it and recovers tracking, "raise" stops the run naming the port.
- Closed loop (slow): a target 0.5 m beyond reach, one inside the base, a waypoint 1 m
  away in 0.1 s; friction, an unknown payload, sensor noise and halved torque limits in
  the simulated puma_plant only; repeated entries into and exits from the elbow + wrist locks.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_singular.experiments import stress
from drake_singular.laws.chang_khatib import ControllerGains
from drake_singular.scenarios import Waypoint, load_scenario
from drake_singular.scenarios.closed_loop import build_closed_loop
from drake_singular.scenarios.run import run_scenario
from drake_singular.systems.controller import SingularityController

Q = np.array([0.0, 0.3, -1.2, 0.0, 0.6, 0.0])
V = np.array([0.2, -0.1, 0.3, 0.5, -0.4, 0.2])


def make(puma_plant, mode="raise"):
    c = SingularityController(puma_plant, puma_plant.GetFrameByName("link6"), on_invalid_input=mode)
    ctx = c.CreateDefaultContext()
    pc = puma_plant.CreateDefaultContext()
    puma_plant.SetPositions(pc, Q)
    X = puma_plant.CalcRelativeTransform(
        pc, puma_plant.world_frame(), puma_plant.GetFrameByName("link6")
    )
    c.GetInputPort("estimated_state").FixValue(ctx, np.r_[Q, V])
    c.GetInputPort("X_WE_desired").FixValue(ctx, X)
    c.GetInputPort("V_WE_desired").FixValue(ctx, np.zeros(6))
    c.GetInputPort("A_WE_desired").FixValue(ctx, np.zeros(6))
    return c, ctx, X


def corrupt(c, ctx, X, port, bad):
    """Puts ``bad`` (NaN or ±inf) into one entry of ``port``."""
    if port == "X_WE_desired":
        p = X.translation().copy()
        p[1] = bad
        c.GetInputPort(port).FixValue(ctx, RigidTransform(X.rotation(), p))
        return
    size = c.GetInputPort(port).size()
    value = np.zeros(size) if port != "estimated_state" else np.r_[Q, V]
    value[size // 2] = bad
    c.GetInputPort(port).FixValue(ctx, value)


PORTS = ("estimated_state", "X_WE_desired", "V_WE_desired", "A_WE_desired")


# ----------------------------------------------------------------- FixValue + Eval
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("port", PORTS)
def test_raise_names_the_port_and_shows_the_value(puma_plant, port, bad):
    c, ctx, X = make(puma_plant)
    assert c.GetOutputPort("input_fault").Eval(ctx)[0] == 0.0
    corrupt(c, ctx, X, port, bad)
    with pytest.raises(ValueError) as info:
        c.GetOutputPort("actuation").Eval(ctx)
    msg = str(info.value)
    assert f"input port '{port}'" in msg and "non-finite" in msg
    assert ("nan" if math.isnan(bad) else "inf") in msg  # the bad value is shown


@pytest.mark.parametrize("port", PORTS)
def test_hold_outputs_gravity_compensation_plus_damping(puma_plant, port):
    c, ctx, X = make(puma_plant, mode="hold")
    tau_ok = c.GetOutputPort("actuation").Eval(ctx).copy()
    corrupt(c, ctx, X, port, math.nan)
    tau = c.GetOutputPort("actuation").Eval(ctx)
    assert c.GetOutputPort("input_fault").Eval(ctx)[0] == 1.0
    assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= c.effort_limits())
    assert not np.allclose(tau, tau_ok)
    if port != "estimated_state":
        pc = puma_plant.CreateDefaultContext()
        puma_plant.SetPositions(pc, Q)
        M = puma_plant.CalcMassMatrix(pc)
        expected = -puma_plant.CalcGravityGeneralizedForces(pc) - ControllerGains().kd_null * M @ V
        np.testing.assert_allclose(tau, expected, rtol=1e-12, atol=1e-9)
    # The task diagnostics are zeroed, not NaN.
    assert np.all(c.GetOutputPort("task_error").Eval(ctx) == 0.0)
    # Fixing the input clears the fault.
    c2, ctx2, _ = make(puma_plant, mode="hold")
    assert c2.GetOutputPort("input_fault").Eval(ctx2)[0] == 0.0


def test_non_orthonormal_desired_rotation_is_an_input_fault(puma_plant):
    c, ctx, X = make(puma_plant)
    # RigidTransform does not check the matrix in release builds.
    R = RotationMatrix(np.diag([1.0, 1.0, 1.5]))
    c.GetInputPort("X_WE_desired").FixValue(ctx, RigidTransform(R, X.translation()))
    with pytest.raises(ValueError, match="'X_WE_desired' has a non-orthonormal rotation"):
        c.GetOutputPort("actuation").Eval(ctx)


@pytest.mark.parametrize(
    "port, size", [("estimated_state", 11), ("V_WE_desired", 5), ("A_WE_desired", 7)]
)
def test_wrong_size_is_rejected_by_drake_naming_the_port(puma_plant, port, size):
    c, ctx, _ = make(puma_plant)
    with pytest.raises(RuntimeError, match=f"size=\\d+ for input port '{port}'.*size={size}\\."):
        c.GetInputPort(port).FixValue(ctx, np.zeros(size))
    builder = DiagramBuilder()
    cs = builder.AddSystem(SingularityController(puma_plant, puma_plant.GetFrameByName("link6")))
    src = builder.AddSystem(ConstantVectorSource(np.zeros(size)))
    with pytest.raises(RuntimeError, match=f"Mismatched vector sizes.*input port {port}"):
        builder.Connect(src.get_output_port(), cs.GetInputPort(port))


def test_wrong_type_on_the_pose_port_is_rejected(puma_plant):
    c = SingularityController(puma_plant, puma_plant.GetFrameByName("link6"))
    ctx = c.CreateDefaultContext()
    with pytest.raises(RuntimeError, match="RigidTransform.*input port 'X_WE_desired'"):
        c.GetInputPort("X_WE_desired").FixValue(ctx, AbstractValue.Make(RotationMatrix()))
    # A bare array goes through pydrake's Python conversion, whose TypeError names the
    # expected type but not the port (a pydrake limitation, not ours to fix).
    with pytest.raises(TypeError, match="RigidTransform"):
        c.GetInputPort("X_WE_desired").FixValue(ctx, np.zeros(6))
    builder = DiagramBuilder()
    cs = builder.AddSystem(SingularityController(puma_plant, puma_plant.GetFrameByName("link6")))
    src = builder.AddSystem(ConstantVectorSource(np.zeros(6)))
    with pytest.raises(RuntimeError, match="X_WE_desired"):
        builder.Connect(src.get_output_port(), cs.GetInputPort("X_WE_desired"))


# ------------------------------------------------------------------ closed loop, short
def test_injector_passes_inputs_through_outside_the_window():
    inj = stress.InputFaultInjector(start=0.1, duration=0.05)
    ctx = inj.CreateDefaultContext()
    X = RigidTransform([0.1, 0.2, 0.3])
    inj.GetInputPort("X_WE_in").FixValue(ctx, X)
    inj.GetInputPort("V_WE_in").FixValue(ctx, np.arange(6.0))
    inj.GetInputPort("A_WE_in").FixValue(ctx, np.ones(6))
    for t, faulty in ((0.0, False), (0.1, True), (0.149, True), (0.151, False)):
        ctx.SetTime(t)
        p = inj.GetOutputPort("X_WE").Eval(ctx).translation()
        v = inj.GetOutputPort("V_WE").Eval(ctx)
        a = inj.GetOutputPort("A_WE").Eval(ctx)
        assert np.all(np.isnan(p)) == faulty and np.all(np.isnan(v)) == faulty
        assert np.array_equal(a, np.ones(6))  # not corrupted by default
        if not faulty:
            assert np.array_equal(p, [0.1, 0.2, 0.3]) and np.array_equal(v, np.arange(6.0))
    with pytest.raises(ValueError, match="unknown output 'Q'"):
        stress.InputFaultInjector(start=0.0, duration=0.1, corrupt=("Q",))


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
    assert cases["sensor_noise"]["max_torque_step_ratio"] > 3 * nominal["max_torque_step_ratio"]
    # The 1 s exit needs 0.59 of a limit (the 2 s one 0.36): with half the limits the
    # controller saturates for a while, and still exits without losing the arm.
    halved = cases["torque_limits_halved"]
    assert 2 * nominal["max_torque_ratio"] > 1.0
    assert halved["max_torque_ratio"] == 1.0 and halved["saturated_fraction"] > 0.0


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
