"""MinJerkPoseTrajectory and PoseTrajectorySource: the desired pose, twist and
acceleration are exact derivatives of each other, continuous across segments, at rest at
every waypoint, and bad input is refused."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.trajectories import PiecewisePose

from drake_singular.systems.trajectory import (
    MinJerkPoseTrajectory,
    PoseTrajectorySource,
    sampled_pose_trajectory,
    smooth_pose_trajectory,
)


def _poses():
    X0 = RigidTransform(RotationMatrix(AngleAxis(0.3, [0.0, 0.6, 0.8])), [0.4, 0.1, 0.5])
    R1 = RotationMatrix(AngleAxis(1.2, [1.0, 0.0, 0.0])) @ X0.rotation()
    X1 = RigidTransform(R1, [0.5, -0.1, 0.6])
    R2 = RotationMatrix(AngleAxis(-0.7, [0.0, 0.0, 1.0])) @ R1
    X2 = RigidTransform(R2, [0.45, 0.0, 0.55])
    return [0.0, 0.8, 2.0], [X0, X1, X2]


def _rotation_vector(R):
    aa = RotationMatrix(R).ToAngleAxis()
    return aa.angle() * np.asarray(aa.axis())


def test_velocity_and_acceleration_are_the_derivatives_of_the_pose():
    traj = MinJerkPoseTrajectory(*_poses())
    h = 1e-5
    for t in np.linspace(0.01, 1.99, 37):
        Xm, Xp = traj.GetPose(t - h), traj.GetPose(t + h)
        omega = _rotation_vector(Xp.rotation() @ Xm.rotation().inverse()) / (2 * h)
        v = (Xp.translation() - Xm.translation()) / (2 * h)
        V = traj.GetVelocity(t)
        np.testing.assert_allclose(V, np.r_[omega, v], atol=1e-6)  # rad/s, m/s
        A = (traj.GetVelocity(t + h) - traj.GetVelocity(t - h)) / (2 * h)
        np.testing.assert_allclose(traj.GetAcceleration(t), A, atol=1e-4)  # rad/s², m/s²


def test_at_rest_at_every_pose_and_continuous_between_segments():
    times, poses = _poses()
    traj = smooth_pose_trajectory(times, poses)
    for t, X in zip(times, poses, strict=True):
        assert traj.GetPose(t).IsNearlyEqualTo(X, 1e-12)
        np.testing.assert_allclose(traj.GetVelocity(t), 0.0, atol=1e-12)
        np.testing.assert_allclose(traj.GetAcceleration(t), 0.0, atol=1e-12)
    # the largest change of ω_d in 1 ms over the whole trajectory: no step (a slerp
    # PiecewisePose sampled every 25 ms steps ω_d at each knot)
    ts = np.arange(0.0, 2.0, 1e-3)
    dw = np.abs(np.diff([traj.GetVelocity(t)[:3] for t in ts], axis=0)).max()
    old = sampled_pose_trajectory(times, poses)
    dw_old = np.abs(np.diff([old.GetVelocity(t)[:3] for t in ts], axis=0)).max()
    alpha_max = max(np.abs(traj.GetAcceleration(t)[:3]).max() for t in ts)  # 10.8 rad/s²
    assert dw <= 1.001 * alpha_max * 1e-3  # rad/s per ms: ω_d moves by α dt, no more
    assert dw_old > 3 * dw
    assert isinstance(old, PiecewisePose)


def test_pose_trajectory_source_outputs_the_trajectory():
    traj = MinJerkPoseTrajectory(*_poses())
    source = PoseTrajectorySource(traj)
    ctx = source.CreateDefaultContext()
    for t in (0.3, 1.1, 2.5):
        ctx.SetTime(t)
        X = source.GetOutputPort("X_WE").Eval(ctx)
        assert X.IsNearlyEqualTo(traj.GetPose(min(t, 2.0)), 1e-12)
        V = source.GetOutputPort("V_WE").Eval(ctx)
        np.testing.assert_allclose(V, traj.GetVelocity(t) if t <= 2.0 else 0.0)


def test_bad_input_is_refused():
    times, poses = _poses()
    with pytest.raises(ValueError, match="increasing"):
        MinJerkPoseTrajectory([0.0, 1.0, 1.0], poses)
    with pytest.raises(ValueError, match="increasing"):
        MinJerkPoseTrajectory([0.0, float("nan"), 2.0], poses)
    with pytest.raises(ValueError, match="one pose per time"):
        MinJerkPoseTrajectory(times, poses[:2])
    with pytest.raises(ValueError, match="PiecewisePose or a MinJerkPoseTrajectory"):
        PoseTrajectorySource([1, 2, 3])
