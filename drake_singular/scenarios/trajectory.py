"""A scenario's desired pose trajectory of the operational point, from its waypoints."""

from __future__ import annotations

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.trajectories import PiecewisePose

from drake_singular.errors import ScenarioError
from drake_singular.robots import RobotSpec, get_robot
from drake_singular.scenarios.schema import Scenario, Waypoint
from drake_singular.singularities import ROTATIONAL
from drake_singular.systems.trajectory import (
    MinJerkPoseTrajectory,
    min_jerk,
    smooth_pose_trajectory,
)


def build_trajectory(
    scenario: Scenario, control_plant: MultibodyPlant, q0: np.ndarray
) -> PiecewisePose | MinJerkPoseTrajectory:
    """The desired pose trajectory X_WE(t) of the operational point from the waypoints.

    The trajectory starts at the operational frame's pose at ``q0`` (rad) at t = 0 and
    passes through each waypoint's pose (see :class:`~drake_singular.scenarios.Waypoint`)
    at its time (s), cubic in position and orientation with zero velocity at each
    waypoint (:func:`~drake_singular.systems.trajectory.smooth_pose_trajectory`). The
    directions of ``along`` and ``rotate_about`` are those of the robot's named
    singularities at ``q0``. Without waypoints it holds the start pose for the duration.

    Raises:
        ScenarioError: a waypoint names a singularity of the wrong kind.
    """
    robot = get_robot(scenario.robot)
    ctx = control_plant.CreateDefaultContext()
    control_plant.SetPositions(ctx, q0)
    frame = robot.operational_frame(control_plant)
    X0 = control_plant.CalcRelativeTransform(ctx, control_plant.world_frame(), frame)
    if scenario.joint_waypoints:
        return _joint_path_trajectory(scenario, control_plant, frame, q0)
    model, sings = None, {}
    if robot.singularity_kinds:  # only named singularities can be scripted
        model = robot.make_singularity_model(control_plant)
        sings = {s.name: s for s in model.analyze(control_plant, ctx, np.zeros(len(q0)))}
    times, poses = [0.0], [X0]
    for i, w in enumerate(scenario.waypoints):
        times.append(w.time)
        poses.append(_waypoint_pose(robot, model, sings, X0, i, w))
    if len(poses) == 1:
        times.append(scenario.duration)
        poses.append(X0)
    return smooth_pose_trajectory(times, poses)


def _joint_path_trajectory(
    scenario: Scenario, plant: MultibodyPlant, frame, q0: np.ndarray, knot_period: float = 0.025
) -> PiecewisePose:
    """The forward kinematics of the joint path q0 → joint waypoints (minimum-jerk in q on
    each segment, sampled every ``knot_period`` s), as a cubic PiecewisePose at rest at both
    ends; held at the last pose until the end."""
    ctx = plant.CreateDefaultContext()
    W = plant.world_frame()

    def pose(q):
        plant.SetPositions(ctx, q)
        return plant.CalcRelativeTransform(ctx, W, frame)

    ts, Xs = [0.0], [pose(q0)]
    t_prev, q_prev = 0.0, np.asarray(q0, float)
    for jw in scenario.joint_waypoints:
        q_next = np.asarray(jw.q, float)
        m = max(2, int(np.ceil((jw.time - t_prev) / knot_period)))
        for j in range(1, m + 1):
            s = min_jerk(j / m)
            ts.append(t_prev + (jw.time - t_prev) * j / m)
            Xs.append(pose((1 - s) * q_prev + s * q_next))
        t_prev, q_prev = jw.time, q_next
    if scenario.duration > t_prev + 1e-9:
        ts.append(scenario.duration)
        Xs.append(Xs[-1])
    return PiecewisePose.MakeCubicLinearWithEndLinearVelocity(ts, Xs, np.zeros(3), np.zeros(3))


def _waypoint_pose(
    robot: RobotSpec, model, sings: dict, X0: RigidTransform, i: int, w: Waypoint
) -> RigidTransform:
    """Waypoint ``i``'s pose: X0 moved by offset, along, rotation, then position / rpy."""
    p = X0.translation() + np.asarray(w.offset, float)
    R = X0.rotation()
    if w.along is not None:
        sing = sings.get(w.along)
        if sing is None or sing.kind == ROTATIONAL:
            known = [k for k, s in sings.items() if s.kind != ROTATIONAL]
            raise ScenarioError(
                f"waypoints[{i}].along: {w.along!r} is not a translational singularity "
                f"of {robot.name}; known: {known}"
            )
        distance = w.distance
        if w.until_singular:
            if w.along != "elbow":
                raise ScenarioError(f"waypoints[{i}].until_singular is supported for 'elbow' only")
            # To the elbow lock: the wrist centre at full reach from the shoulder point.
            distance = model.full_reach - float(
                np.linalg.norm(X0.translation() - model.shoulder_point)
            )
        p = p + distance * sing.axis
    if w.rotate_about is not None or w.axis is not None:
        R = RotationMatrix(AngleAxis(w.angle, _rotation_axis(robot, sings, i, w))) @ R
    if w.position is not None:
        p = np.asarray(w.position, float)
    if w.rpy is not None:
        R = RotationMatrix(RollPitchYaw(w.rpy))
    return RigidTransform(R, p)


def _rotation_axis(robot: RobotSpec, sings: dict, i: int, w: Waypoint) -> np.ndarray:
    """The unit axis (W) of a waypoint's rotation: ``axis``, or its singularity's direction."""
    if w.axis is not None:
        axis = np.asarray(w.axis, float)
        return axis / np.linalg.norm(axis)
    sing = sings.get(w.rotate_about)
    if sing is None or sing.kind != ROTATIONAL:
        raise ScenarioError(
            f"waypoints[{i}].rotate_about: {w.rotate_about!r} is not a rotational "
            f"singularity of {robot.name}"
        )
    return sing.axis
