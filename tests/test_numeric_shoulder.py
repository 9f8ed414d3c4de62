"""A UR5e-like arm (tests/data/ur5e_like.urdf) through its singularities, closed loop, as
a new user runs it: ``SingularityController`` with its default (numeric) model at the
flange ``tool0``; the desired pose, twist and acceleration are the forward kinematics of
a 2 s minimum-jerk joint-space line through the lock (discrete plant, 1 ms, gravity).

The shoulder lock (wrist point on the plane of axes 1 and 2) was the issue: seen at the
flange it is a force 0.1 m off the operational point, which the model reported as a
rotational Type 1 direction; the arm bounced off the lock onto the path's other shoulder
branch (3.3 rad/s, torque steps of 7.8 % of a limit per tick). Measured now
(``benchmarks/bench_ur5e_crossings.py``): 0.48 rad/s, 0.73 %, 0.02 mm, 1.2 mrad.
"""

from __future__ import annotations

import numpy as np
import pytest
from _ur5e import (
    ELBOW_LINE,
    SHOULDER_LINE,
    WRIST_LINE,
    make_ur5e,
    run_line,
    shoulder_factor,
)

from drake_singular.singularities import ROTATIONAL
from drake_singular.singularities.numeric import GenericSingularities

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def shoulder_run():
    return run_line(SHOULDER_LINE, "singularity")


def test_the_path_crosses_the_shoulder_lock_and_nothing_else():
    q_a, q_b = SHOULDER_LINE.q_a, SHOULDER_LINE.q_b
    assert shoulder_factor(q_a) > 0.1 and shoulder_factor(q_b) < -0.1  # m, the wrist point
    for t in np.linspace(0.0, 2.7, 271):
        q = SHOULDER_LINE(t)[0]
        assert abs(np.sin(q[2])) > 0.99 and abs(np.sin(q[4])) > 0.9  # elbow, wrist far


def test_default_model_crosses_the_shoulder_smoothly(shoulder_run):
    m = shoulder_run["metrics"]
    assert m["max_torque_step_ratio"] < 0.015  # of a limit per 1 ms tick (measured 0.73 %)
    assert m["max_joint_speed_rad_s"] < 0.7  # rad/s (the path's own peak is 0.47)
    assert m["max_orthogonal_error_m"] < 2e-4  # m (measured 0.02 mm)
    assert m["max_orientation_error_rad"] < 5e-3  # rad (measured 1.2 mrad)
    assert m["final_position_error_m"] < 1e-5


def test_the_arm_follows_the_joint_path_through_the_lock(shoulder_run):
    """No branch change: the arm's q stays on the commanded joint line (before the fix it
    bounced off the lock and swung joint 1 to reach the poses on the other side)."""
    log = shoulder_run["log"]
    q_path = np.array([SHOULDER_LINE(t)[0] for t in log["t"]])
    assert np.abs(log["q"] - q_path).max() < 0.02  # rad
    r = np.array([shoulder_factor(q) for q in log["q"]])
    assert r[0] > 0.1 and r[-1] < -0.1  # the wrist point went through the lock


def test_the_shoulder_lock_is_a_rotational_type_2_direction_with_a_coupling(shoulder_run):
    log = shoulder_run["log"]
    names = list(log["names"])
    k = names.index("rot0")
    assert log["active"][:, k].any() and log["measures"][:, k].min() < 1e-3
    plant = make_ur5e()
    model = GenericSingularities(plant, plant.GetFrameByName("tool0"))
    ctx = plant.CreateDefaultContext()
    for t in (1.17, 1.2, 1.23):  # in the neighbourhood, both sides and at the lock
        plant.SetPositions(ctx, SHOULDER_LINE(t)[0])
        s = {x.name: x for x in model.analyze(plant, ctx, np.zeros(6))}["rot0"]
        assert s.active and s.kind == ROTATIONAL and s.type == 2
        assert s.coupling is not None and s.hold_jacobian is not None


def test_pinv_osc_on_the_same_crossing_is_far_rougher(shoulder_run):
    """The path's 1 ms samples reach the exact lock; plain pseudo-inverse OSC there: its
    torque runs into the output stage's rate bound (4 % of a limit per tick; its law steps
    by > 50× ours without it, before the bound), ours stays well under it."""
    pinv = run_line(SHOULDER_LINE, "osc_pinv")["metrics"]
    ours = shoulder_run["metrics"]
    assert pinv["max_torque_step_ratio"] >= 0.04 * (1 - 1e-9)
    assert ours["max_torque_step_ratio"] < 0.01
    assert pinv["max_joint_speed_rad_s"] > ours["max_joint_speed_rad_s"]


@pytest.mark.parametrize("line", [ELBOW_LINE, WRIST_LINE], ids=["elbow", "wrist"])
def test_elbow_and_wrist_crossings_stay_smooth(line):
    m = run_line(line, "singularity")["metrics"]
    assert m["max_torque_step_ratio"] < 0.01  # measured 0.20 % / 0.03 %
    assert m["max_joint_speed_rad_s"] < 1.0  # measured 0.70 / 0.55 rad/s
    assert m["max_orthogonal_error_m"] < 2e-4  # measured 0.03 / 0.01 mm
    assert m["max_orientation_error_rad"] < 6e-3  # measured 1.3 / 3.6 mrad
