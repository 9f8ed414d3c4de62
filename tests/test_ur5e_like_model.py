"""tests/data/ur5e_like.urdf: a UR5e-like arm written from the published UR5e numbers
(standard DH lengths, link masses) with simple inertias; checked against those numbers
and the arm's known singular factors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _drake_log import drake_log_records
from _ur5e import (
    A2,
    A3,
    D1,
    D4,
    D5,
    D6,
    EFFORT_LIMITS,
    JOINT_NAMES,
    MASSES,
    elbow_factor,
    make_ur5e,
    shoulder_factor,
    wrist_factor,
)
from pydrake.multibody.tree import JacobianWrtVariable

ALPHA = (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)
D = (D1, 0.0, 0.0, D4, D5, D6)
A = (0.0, A2, A3, 0.0, 0.0, 0.0)
LINKS = (
    "shoulder_link",
    "upper_arm_link",
    "forearm_link",
    "wrist_1_link",
    "wrist_2_link",
    "wrist_3_link",
)


@pytest.fixture(scope="module")
def ur():
    return make_ur5e()


def dh_flange(q) -> np.ndarray:
    """4×4 pose of the flange by the standard DH product."""
    T = np.eye(4)
    for th, d, a, al in zip(q, D, A, ALPHA, strict=True):
        ct, st, ca, sa = math.cos(th), math.sin(th), math.cos(al), math.sin(al)
        T = T @ np.array(
            [[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d],
             [0, 0, 0, 1]]
        )  # fmt: skip
    return T


def test_parses_without_drake_warnings():
    with drake_log_records() as records:
        make_ur5e()
    assert not records, [r.getMessage() for r in records]


def test_joints_limits_and_masses(ur):
    assert ur.num_positions() == ur.num_velocities() == ur.num_actuators() == 6
    names = [ur.get_joint_actuator(i).joint().name() for i in ur.GetJointActuatorIndices()]
    assert names == list(JOINT_NAMES)
    efforts = [ur.get_joint_actuator(i).effort_limit() for i in ur.GetJointActuatorIndices()]
    assert efforts == list(EFFORT_LIMITS)
    np.testing.assert_array_equal(ur.GetVelocityUpperLimits(), [math.pi] * 6)
    for name, mass in zip(LINKS, MASSES, strict=True):
        M = ur.GetBodyByName(name).default_spatial_inertia()
        assert M.get_mass() == mass and M.IsPhysicallyValid()
    assert ur.CalcTotalMass(ur.CreateDefaultContext()) == pytest.approx(sum(MASSES), abs=1e-12)


def test_flange_pose_is_the_dh_product(ur):
    ctx = ur.CreateDefaultContext()
    flange = ur.GetFrameByName("tool0")
    for q in np.random.default_rng(5).uniform(-3.0, 3.0, (20, 6)):
        ur.SetPositions(ctx, q)
        X = flange.CalcPoseInWorld(ctx)
        T = dh_flange(q)
        np.testing.assert_allclose(X.translation(), T[:3, 3], atol=1e-12)
        np.testing.assert_allclose(X.rotation().matrix(), T[:3, :3], atol=1e-12)


def test_det_j_is_the_product_of_the_elbow_wrist_and_shoulder_factors(ur):
    """det J = −a2 a3 · sin q3 · sin q5 · r (Drake's [ω; v] rows), r = a2 c2 + a3 c23 +
    d5 s234: the three singularities (elbow, wrist, shoulder)."""
    ctx = ur.CreateDefaultContext()
    W = ur.world_frame()
    flange = ur.GetFrameByName("tool0")
    for q in np.random.default_rng(6).uniform(-3.0, 3.0, (20, 6)):
        ur.SetPositions(ctx, q)
        J = ur.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, flange, [0, 0, 0], W, W)
        expected = -A2 * A3 * elbow_factor(q) * wrist_factor(q) * shoulder_factor(q)
        assert np.linalg.det(J) == pytest.approx(expected, rel=1e-9, abs=1e-14)


def test_shoulder_lock_puts_the_wrist_point_in_the_plane_of_axes_1_and_2(ur):
    """At r = 0 the wrist point (axes 5 and 6 meet at wrist_3_link's origin) lies in the
    plane through axis 1 spanned with axis 2, at |d4| from axis 1 (the shoulder offset)."""
    from _ur5e import SHOULDER_Q_STAR

    ctx = ur.CreateDefaultContext()
    ur.SetPositions(ctx, SHOULDER_Q_STAR)
    p5 = ur.GetFrameByName("wrist_3_link").CalcPoseInWorld(ctx).translation()
    z1 = ur.GetFrameByName("upper_arm_link").CalcPoseInWorld(ctx).rotation().matrix()[:, 2]
    radial = np.cross(z1, [0.0, 0.0, 1.0])  # normal of the plane of axes 1 and 2
    assert abs(shoulder_factor(SHOULDER_Q_STAR)) < 1e-12
    assert abs(p5 @ radial) < 1e-12
    assert math.hypot(p5[0], p5[1]) == pytest.approx(D4, abs=1e-12)
