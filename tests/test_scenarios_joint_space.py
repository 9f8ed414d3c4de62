"""The joint-space scenarios as closed-loop Drake simulations: the 7-DoF iiwa 14 (numeric
model, posture level on) and the PUMA commanded into its base, with the scenario
criteria and the joint-limit and velocity-limit figures asserted in SI units."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from drake_singular.scenarios import load_scenario
from drake_singular.scenarios.run import run_scenario
from drake_singular.scenarios.schema import Scenario, Waypoint

pytestmark = pytest.mark.slow

DEG = math.pi / 180
NAMES = ("iiwa_elbow_stretch", "iiwa_wrist_line", "iiwa_joint_limit", "into_the_base")


@pytest.fixture(scope="module")
def results():
    return {name: run_scenario(name) for name in NAMES}


@pytest.mark.parametrize("name", NAMES)
def test_scenario_passes_its_criteria(results, name):
    r = results[name]
    m = r.metrics
    assert r.passed, r.failures
    assert m["nan"] is False
    assert m["min_limit_distance_rad"] >= 0.5 * DEG  # never closer than 0.5° to a limit
    assert m["max_joint_speed_ratio"] <= 1.0  # no joint above its velocity limit
    assert m["max_torque_ratio"] <= 1.0
    assert m["max_torque_step_ratio"] <= 0.05
    assert m["final_position_error_m"] <= 0.001
    assert m["final_orientation_error_rad"] <= 0.005
    if name != "into_the_base":  # its target is inside the base for a while
        assert m["max_orthogonal_error_m"] <= 0.002
        assert m["max_orientation_error_rad"] <= 0.01
    assert math.isfinite(m["final_posture_null_error_rad"])


def test_iiwa_elbow_reaches_full_stretch_within_its_speed_limits(results):
    log, m = results["iiwa_elbow_stretch"].log, results["iiwa_elbow_stretch"].metrics
    assert np.abs(log["q"][:, 3]).min() < 0.01  # q4 (rad): the elbow fully stretched
    assert "rot0" in m["singularities_entered"]
    assert m["max_orthogonal_error_m"] < 5e-4  # m
    # q4's limit is 75°/s: the command stays below 90 % of it
    assert np.abs(log["v"][:, 3]).max() <= 75 * DEG


def test_iiwa_line_crosses_the_wrist_alignment(results):
    log = results["iiwa_wrist_line"].log
    q6 = log["q"][:, 5]
    assert q6[0] > 0.25 and q6[-1] < -0.25 and np.abs(q6).min() < 1e-2  # rad
    assert results["iiwa_wrist_line"].metrics["max_torque_step_ratio"] < 0.005


def test_iiwa_holds_joint7_off_its_limit_while_the_task_continues(results):
    r = results["iiwa_joint_limit"]
    log, m = r.log, r.metrics
    upper = log["position_upper"][6]
    q7 = log["q"][:, 6]
    # alone q7 would reach 3.6 rad; it enters its 5° buffer and stops short of the limit
    assert q7.max() > upper - 5 * DEG
    assert q7.max() < upper - 0.5 * DEG
    # the other joints carry the rotation: the flange turned the full radian
    R0, R1 = log["R_WE"][0], log["R_WE"][-1]
    angle = math.acos(np.clip((np.trace(R0.T @ R1) - 1) / 2, -1, 1))
    assert angle == pytest.approx(1.0, abs=5e-3)
    assert m["max_orientation_error_rad"] < 5e-3
    # the posture level cannot bring the arm back to its start posture: the limit level
    # above it keeps q7 where the task left it (reported, not converging)
    assert m["final_posture_null_error_rad"] > 0.1


def test_puma_target_into_the_base_stops_joint2_short_of_its_limit(results):
    log, m = results["into_the_base"].log, results["into_the_base"].metrics
    d2 = log["q"][:, 1] - log["position_lower"][1]  # joint 2 above its −45° limit (rad)
    assert d2.min() < 5 * DEG  # it was in its buffer ...
    assert d2.min() > 0.5 * DEG  # ... never at the stop
    assert m["max_position_error_m"] > 0.1  # the target was out of reach (m) ...
    assert m["final_position_error_m"] < 1e-4  # ... and is tracked again when it returns


def test_puma_without_joint_limits_runs_into_the_stop():
    sc = dataclasses.replace(load_scenario("into_the_base"), joint_limits=False)
    m = run_scenario(sc).metrics
    assert m["min_limit_distance_rad"] < 0.5 * DEG  # what the limit level prevents


def _fast_jump(velocity_limits: bool) -> Scenario:
    return Scenario(
        name="fast_jump",
        robot="puma560",
        q0=[0.0, 0.3, -1.2, 0.0, 0.6, 0.0],
        waypoints=[Waypoint(time=0.15, offset=[0.0, 0.3, 0.0])],  # 0.3 m in 0.15 s
        duration=1.5,
        velocity_limits=velocity_limits,
        criteria=dataclasses.replace(Scenario().criteria, max_orthogonal_error_m=None),
    )


def test_a_fast_command_is_slowed_to_the_joint_speed_bound():
    on = run_scenario(_fast_jump(True)).metrics
    off = run_scenario(_fast_jump(False)).metrics
    assert off["max_joint_speed_rad_s"] > 3.0  # unbounded, the feedforward asks for more
    assert on["max_joint_speed_rad_s"] <= 3.0  # rad/s: the PUMA's default bound
    assert on["final_position_error_m"] < 1e-3
    assert on["max_torque_ratio"] <= 1.0


def test_iiwa_fast_stretch_comes_back_on_its_side():
    """The numeric model's elbow measure is a singular value (≥ 0): the law remembers the
    side (sided_singularities), so stretched in 2 s and brought back the elbow returns on
    its own side (it flipped to q4 = +0.75 rad and ended 266 mm off before)."""
    sc = dataclasses.replace(
        load_scenario("iiwa_elbow_stretch"),
        waypoints=[Waypoint(time=2.0, offset=[0.3146, 0, 0]), Waypoint(time=4.0)],
        duration=4.5,
    )
    r = run_scenario(sc)
    q4 = r.log["q"][:, 3]
    assert q4.max() < 0.02  # rad: never across the lock by more than rounding
    assert q4[-1] == pytest.approx(-1.8, abs=1e-3)
    assert r.metrics["final_position_error_m"] < 1e-3
    # the command is faster than q4's 75°/s allows: the velocity limits slow it (a lag)
    assert r.metrics["max_orthogonal_error_m"] > 0.01


def test_a_soft_gain_exit_from_the_elbow_lock_is_not_slowed():
    """Leaving the exact elbow lock with a soft task (10 rad/s bandwidth, ε_elbow 2 cm):
    the arm's joint rates stay near 2 rad/s, below the 2.7 rad/s the velocity limits hold.
    The look-ahead estimate predicts them to first order in joint space (A_d − J̇v): with
    the current J applied to V_d + A_d/K_v it saw 3.8 rad/s, slowed the command and left a
    3.8 mm orthogonal error with a 13 % torque step (sweep puma_all, elbow_grid)."""
    soft = dataclasses.replace(
        Scenario().gains, kp_position=100.0, kd_position=20.0, kp_orientation=100.0,
        kd_orientation=20.0,
    )  # fmt: skip
    sc = Scenario(
        name="soft_elbow_exit",
        robot="puma560",
        q0=[-0.0338, 0.4465, -1.6534, -0.0331, 0.4668, 0.0660],
        snap_to=["elbow"],
        waypoints=[Waypoint(time=0.75, offset=[-0.0802, 0.0132, -0.0419])],  # 9.1 cm inward
        duration=1.0,
        gains=soft,
        epsilons={"elbow": 0.02},
    )
    on = run_scenario(sc).metrics
    off = run_scenario(dataclasses.replace(sc, velocity_limits=False)).metrics
    assert off["max_joint_speed_rad_s"] < 0.9 * 3.0  # rad/s: the limits need not act
    assert on["max_orthogonal_error_m"] == pytest.approx(off["max_orthogonal_error_m"], rel=1e-6)
    assert on["max_orthogonal_error_m"] < 0.5e-3  # m
    assert on["max_torque_step_ratio"] < 0.05
