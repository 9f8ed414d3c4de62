"""Desired-motion sources: a pose-trajectory LeafSystem and smooth pose trajectories."""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.trajectories import PiecewisePose

_ZERO6 = np.zeros(6)
_ZERO6.setflags(write=False)


class PoseTrajectorySource(LeafSystem):
    """Outputs the pose, twist and spatial acceleration of a PiecewisePose.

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
        from pydrake.trajectories import PiecewisePose

        if not isinstance(trajectory, PiecewisePose):
            raise ValueError(f"trajectory must be a PiecewisePose, got {type(trajectory).__name__}")
        self._traj = trajectory
        self._t0, self._t1 = trajectory.start_time(), trajectory.end_time()
        # bound once: each output is a Python callback per time step (≈ 3 µs each)
        self._pose, self._velocity = trajectory.GetPose, trajectory.GetVelocity
        self._acceleration = trajectory.GetAcceleration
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

    def _calc_X(self, context, value):
        t = min(max(context.get_time(), self._t0), self._t1)
        value.set_value(self._pose(t))

    def _calc_V(self, context, out: BasicVector):
        t = context.get_time()
        out.SetFromVector(self._velocity(t) if self._t0 <= t <= self._t1 else _ZERO6)

    def _calc_A(self, context, out: BasicVector):
        t = context.get_time()
        out.SetFromVector(self._acceleration(t) if self._t0 <= t <= self._t1 else _ZERO6)


def min_jerk(tau: float) -> float:
    """Minimum-jerk time scaling: 0 → 1 with zero velocity and acceleration at both ends."""
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


def smooth_pose_trajectory(times, poses, knot_period: float = 0.025) -> PiecewisePose:
    """A PiecewisePose through ``poses`` at ``times``, at rest at every pose.

    Each segment follows a straight line in position and a slerp in orientation,
    timed by :func:`min_jerk`, sampled every ``knot_period`` s and interpolated by
    Drake's cubic spline — so the desired acceleration starts and ends near zero
    instead of stepping at the ends of a single cubic.
    """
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
