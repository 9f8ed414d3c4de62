"""A Drake system that keeps running statistics of a closed-loop run (no growing log).

Used by :func:`~drake_singular.scenarios.closed_loop.build_closed_loop` when asked for a
monitor (the stress tests' long run: memory must stay flat over 60 s).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import Context, LeafSystem


class RunMonitor(LeafSystem):
    """Running statistics of a closed-loop run, kept in discrete state (no growing log).

    .. pydrake_system::

        name: RunMonitor
        input_ports:
        - estimated_state
        - actuation
        - task_error
        - input_fault

    Every ``period`` s it reads the inputs and updates: the number of steps, of steps
    with a non-finite input, of steps with ``input_fault`` set; the maxima of
    |τⱼ|/limitⱼ, of the torque step |Δτⱼ|/limitⱼ, of |vⱼ| (rad/s), of the position
    and orientation error (m, rad); and per window of ``window`` s the maximum and
    the sum of squares of both errors. Read them with :meth:`statistics`.

    Args:
        nq, nv, nu: sizes of q, v and the actuation.
        actuator_limits: |τ| limits (N·m) in actuation order.
        period: update period (s), the control period.
        window: length of the error-statistics windows (s).
        duration: the run's length (s), for the number of windows.
    """

    _SCALARS = (
        "steps",
        "nonfinite_steps",
        "fault_steps",
        "max_torque_ratio",
        "max_torque_step_ratio",
        "max_joint_speed_rad_s",
        "max_position_error_m",
        "max_orientation_error_rad",
    )
    _PER_WINDOW = (
        "max_position_error_m",
        "sum_sq_position_error",
        "max_orientation_error_rad",
        "sum_sq_orientation_error",
        "steps",
    )

    def __init__(
        self,
        *,
        nq: int,
        nv: int,
        nu: int,
        actuator_limits: np.ndarray,
        period: float,
        window: float,
        duration: float,
    ):
        super().__init__()
        self._nq, self._nv, self._nu = nq, nv, nu
        self._lim = np.asarray(actuator_limits, float)
        self._window = float(window)
        self._nw = max(1, int(math.ceil(duration / window - 1e-9)))
        self._s = len(self._SCALARS)
        size = self._s + nu + 1 + self._nw * len(self._PER_WINDOW)
        self._x = self.DeclareVectorInputPort("estimated_state", nq + nv)
        self._u = self.DeclareVectorInputPort("actuation", nu)
        self._e = self.DeclareVectorInputPort("task_error", 6)
        self._f = self.DeclareVectorInputPort("input_fault", 1)
        self._state = self.DeclareDiscreteState(size)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._Update)

    def _Update(self, context, discrete_state):
        d = context.get_discrete_state(self._state).get_value().copy()
        x = self._x.Eval(context)
        u = self._u.Eval(context)
        e = self._e.Eval(context)
        fault = self._f.Eval(context)[0] > 0.5
        S, nu = self._s, self._nu
        finite = bool(np.all(np.isfinite(x)) and np.all(np.isfinite(u)) and np.all(np.isfinite(e)))
        e_p = float(np.linalg.norm(e[3:]))
        e_R = float(np.linalg.norm(e[:3]))
        d[0] += 1
        d[1] += 0 if finite else 1
        d[2] += 1 if fault else 0
        d[3] = max(d[3], float(np.max(np.abs(u) / self._lim)))
        if d[S + nu] > 0:  # a previous τ exists
            d[4] = max(d[4], float(np.max(np.abs(u - d[S : S + nu]) / self._lim)))
        d[S : S + nu] = u
        d[S + nu] = 1.0
        d[5] = max(d[5], float(np.max(np.abs(x[self._nq :]))))
        d[6] = max(d[6], e_p)
        d[7] = max(d[7], e_R)
        if not finite:  # max() ignores NaN; the count above records it
            d[3:8] = np.where(np.isfinite(d[3:8]), d[3:8], np.inf)
        w = min(int(context.get_time() / self._window), self._nw - 1)
        base = S + nu + 1 + w * len(self._PER_WINDOW)
        d[base] = max(d[base], e_p)
        d[base + 1] += e_p**2
        d[base + 2] = max(d[base + 2], e_R)
        d[base + 3] += e_R**2
        d[base + 4] += 1
        discrete_state.get_mutable_vector(self._state).SetFromVector(d)

    def statistics(self, root_context: Context) -> dict:
        """The statistics in the diagram's ``root_context``."""
        d = self.GetMyContextFromRoot(root_context).get_discrete_state(self._state).get_value()
        out = {k: float(d[i]) for i, k in enumerate(self._SCALARS)}
        for k in ("steps", "nonfinite_steps", "fault_steps"):
            out[k] = int(out[k])
        windows = []
        base = self._s + self._nu + 1
        m = len(self._PER_WINDOW)
        for w in range(self._nw):
            mx_p, ss_p, mx_R, ss_R, n = d[base + w * m : base + (w + 1) * m]
            n = max(int(n), 1)
            windows.append(
                {
                    "start_s": w * self._window,
                    "end_s": (w + 1) * self._window,
                    "max_position_error_m": float(mx_p),
                    "rms_position_error_m": math.sqrt(ss_p / n),
                    "max_orientation_error_rad": float(mx_R),
                    "rms_orientation_error_rad": math.sqrt(ss_R / n),
                }
            )
        out["windows"] = windows
        return out
