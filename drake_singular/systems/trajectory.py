"""Desired-motion sources: a pose-trajectory LeafSystem and smooth pose trajectories."""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.trajectories import PiecewisePose


class MinJerkPoseTrajectory:
    """A pose trajectory at rest at each of its poses: between consecutive poses, a straight
    line in position and a rotation about the fixed axis of R₁R₀ᵀ (the slerp geodesic), both
    timed by :func:`min_jerk` — with exact velocities and accelerations.

    It has the PiecewisePose methods the systems use (``GetPose``, ``GetVelocity``,
    ``GetAcceleration``, ``start_time``, ``end_time``). A PiecewisePose whose orientation
    is a quaternion slerp between knots has a piecewise-constant angular velocity and zero
    angular acceleration: sampled every 25 ms, ω_d stepped at every knot (by 25 % near the
    end of a turn), and that step in the feedforward stepped the torque (a wrist turn in
    the `puma_all` sweep: 15.7 % of a limit in one tick). Here ω = ṡθk̂ and α = s̈θk̂ are
    continuous, like the linear part.

    Args:
        times: strictly increasing (s).
        poses: a RigidTransform per time (W).
    """

    def __init__(self, times: Sequence[float], poses: Sequence[RigidTransform]):
        t = [float(x) for x in times]
        if len(t) < 2 or len(t) != len(poses):
            raise ValueError(
                f"MinJerkPoseTrajectory needs ≥ 2 times and one pose per time, got "
                f"{len(t)} times and {len(poses)} poses"
            )
        increasing = all(b > a for a, b in zip(t[:-1], t[1:], strict=True))
        if not (all(math.isfinite(x) for x in t) and increasing):
            raise ValueError(f"MinJerkPoseTrajectory: times must be finite and increasing: {t}")
        self._t = t
        self._p = [np.asarray(X.translation(), float).copy() for X in poses]
        self._R = [RotationMatrix(X.rotation()) for X in poses]
        self._dp, self._rot = [], []
        for i in range(len(t) - 1):
            self._dp.append(self._p[i + 1] - self._p[i])
            aa = (self._R[i + 1] @ self._R[i].inverse()).ToAngleAxis()
            self._rot.append((float(aa.angle()), np.asarray(aa.axis(), float).copy()))
        self._last_t = math.nan
        self._last = (0, 0.0, 0.0, 0.0)

    def start_time(self) -> float:
        return self._t[0]

    def end_time(self) -> float:
        return self._t[-1]

    def _at(self, t: float) -> tuple[int, float, float, float]:
        """(segment, s, ṡ, s̈) at time t (clamped to the trajectory's span); the last one is
        kept, as a source's three outputs ask for the same time."""
        if t == self._last_t:
            return self._last
        self._last_t = t
        self._last = self._scaling(t)
        return self._last

    def _scaling(self, t: float) -> tuple[int, float, float, float]:
        t = min(max(t, self._t[0]), self._t[-1])
        i = min(bisect.bisect_right(self._t, t) - 1, len(self._t) - 2)
        T = self._t[i + 1] - self._t[i]
        x = (t - self._t[i]) / T
        s = x**3 * (10.0 - 15.0 * x + 6.0 * x * x)
        sd = 30.0 * x * x * (1.0 - x) ** 2 / T
        sdd = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / (T * T)
        return i, s, sd, sdd

    def GetPose(self, t: float) -> RigidTransform:
        i, s, _, _ = self._at(t)
        angle, axis = self._rot[i]
        R = RotationMatrix(AngleAxis(s * angle, axis)) @ self._R[i] if angle else self._R[i]
        return RigidTransform(R, self._p[i] + s * self._dp[i])

    def GetVelocity(self, t: float) -> np.ndarray:
        """[ω; v] (rad/s, m/s) in W."""
        i, _, sd, _ = self._at(t)
        angle, axis = self._rot[i]
        return np.concatenate((sd * angle * axis, sd * self._dp[i]))

    def GetAcceleration(self, t: float) -> np.ndarray:
        """[α; a] (rad/s², m/s²) in W."""
        i, _, _, sdd = self._at(t)
        angle, axis = self._rot[i]
        return np.concatenate((sdd * angle * axis, sdd * self._dp[i]))


class PoseTrajectorySource(LeafSystem):
    """Outputs the pose, twist and spatial acceleration of a PiecewisePose (or a
    :class:`MinJerkPoseTrajectory`).

    .. pydrake_system::

        name: PoseTrajectorySource
        output_ports:
        - X_WE
        - V_WE
        - A_WE

    ``X_WE`` is an abstract RigidTransform; ``V_WE`` = ``[ω; v]`` (rad/s, m/s) and
    ``A_WE`` = ``[α; a]`` (rad/s², m/s²), in the trajectory's frame (W). Before the
    start and after the end time the pose is held and V, A are zero.
    """

    def __init__(self, trajectory):
        super().__init__()
        if not isinstance(trajectory, (PiecewisePose, MinJerkPoseTrajectory)):
            raise ValueError(
                "trajectory must be a PiecewisePose or a MinJerkPoseTrajectory, got "
                f"{type(trajectory).__name__}"
            )
        self._traj = trajectory
        self._t0, self._t1 = trajectory.start_time(), trajectory.end_time()
        self.DeclareAbstractOutputPort(
            "X_WE",
            lambda: AbstractValue.Make(RigidTransform()),
            self._calc_X,
            prerequisites_of_calc={self.time_ticket()},
        )
        self.DeclareVectorOutputPort(
            "V_WE", 6, self._calc_V, prerequisites_of_calc={self.time_ticket()}
        )
        self.DeclareVectorOutputPort(
            "A_WE", 6, self._calc_A, prerequisites_of_calc={self.time_ticket()}
        )

    def trajectory(self):
        return self._traj

    def _inside(self, t):
        return self._t0 <= t <= self._t1

    def _calc_X(self, context, value):
        t = min(max(context.get_time(), self._t0), self._t1)
        value.set_value(self._traj.GetPose(t))

    def _calc_V(self, context, out: BasicVector):
        t = context.get_time()
        out.SetFromVector(self._traj.GetVelocity(t) if self._inside(t) else np.zeros(6))

    def _calc_A(self, context, out: BasicVector):
        t = context.get_time()
        out.SetFromVector(self._traj.GetAcceleration(t) if self._inside(t) else np.zeros(6))


def min_jerk(tau: float) -> float:
    """Minimum-jerk time scaling: 0 → 1 with zero velocity and acceleration at both ends."""
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


def smooth_pose_trajectory(times, poses) -> MinJerkPoseTrajectory:
    """A trajectory through ``poses`` at ``times``, at rest at every pose: each segment a
    straight line in position and a rotation about a fixed axis, timed by :func:`min_jerk`
    (:class:`MinJerkPoseTrajectory`), so the desired velocity and acceleration are
    continuous and start and end at zero (a single cubic's acceleration steps at its ends:
    9–15 % torque steps; a slerp PiecewisePose's angular velocity steps at every knot)."""
    return MinJerkPoseTrajectory(times, poses)


def sampled_pose_trajectory(times, poses, knot_period: float = 0.025) -> PiecewisePose:
    """The PiecewisePose through ``poses`` at ``times`` that scenarios used before
    :class:`MinJerkPoseTrajectory`: each segment a straight line and a slerp timed by
    :func:`min_jerk`, sampled every ``knot_period`` s into Drake's cubic (position) and
    slerp (orientation) interpolation — its angular velocity steps at every knot."""
    from pydrake.common.eigen_geometry import Quaternion

    ts, Xs = [times[0]], [poses[0]]
    for (t0, X0), (t1, X1) in zip(
        zip(times[:-1], poses[:-1], strict=True),
        zip(times[1:], poses[1:], strict=True),
        strict=True,
    ):
        m = max(2, int(math.ceil((t1 - t0) / knot_period)))
        q0, q1 = X0.rotation().ToQuaternion(), X1.rotation().ToQuaternion()
        for j in range(1, m + 1):
            s = min_jerk(j / m)
            p = (1 - s) * X0.translation() + s * X1.translation()
            q = q0.slerp(s, q1)
            ts.append(t0 + (t1 - t0) * j / m)
            Xs.append(RigidTransform(RotationMatrix(Quaternion(q.wxyz())), p))
    return PiecewisePose.MakeCubicLinearWithEndLinearVelocity(ts, Xs, np.zeros(3), np.zeros(3))
