"""Disturbances for testing controllers: sensor noise and input faults."""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem


class StateNoise(LeafSystem):
    """Adds zero-mean Gaussian noise to [q; v] (σ_q rad, σ_v rad/s), reproducibly.

    The noise of step k is drawn from a generator seeded by (seed, k), so a run is
    the same whatever evaluates the port and however often.
    """

    def __init__(self, nq, nv, sigma_q, sigma_v, time_step, seed=0):
        super().__init__()
        self._sigma = np.r_[np.full(nq, sigma_q), np.full(nv, sigma_v)]
        self._dt = time_step
        self._seed = int(seed)
        self.DeclareVectorInputPort("state", nq + nv)
        self.DeclareVectorOutputPort("noisy_state", nq + nv, self._calc)

    def _calc(self, context, out):
        k = int(round(context.get_time() / self._dt))
        rng = np.random.default_rng([self._seed, k])
        x = self.get_input_port(0).Eval(context)
        out.SetFromVector(x + self._sigma * rng.standard_normal(x.shape[0]))


class InputFaultInjector(LeafSystem):
    """Passes a desired pose, twist and acceleration through, corrupted during a window.

    .. pydrake_system::

        name: InputFaultInjector
        input_ports:
        - X_WE_in
        - V_WE_in
        - A_WE_in
        output_ports:
        - X_WE
        - V_WE
        - A_WE

    During ``start ≤ t < start + duration`` the outputs named in ``corrupt`` (a subset
    of ``"X_WE"``, ``"V_WE"``, ``"A_WE"``) carry ``value`` (NaN by default): every
    entry of V or A, the translation of X. Outside the window they are the inputs.

    Args:
        start, duration: the fault window (s).
        corrupt: which outputs to corrupt.
        value: the bad value (NaN or ±inf).
    """

    def __init__(
        self,
        *,
        start: float,
        duration: float,
        corrupt=("X_WE", "V_WE"),
        value: float = float("nan"),
    ):
        super().__init__()
        corrupt = tuple(corrupt)
        for name in corrupt:
            if name not in ("X_WE", "V_WE", "A_WE"):
                raise ValueError(f"corrupt: unknown output {name!r}; known: X_WE, V_WE, A_WE")
        if not (math.isfinite(start) and math.isfinite(duration) and duration > 0):
            raise ValueError(f"need a finite start and duration > 0 (s), got {start}, {duration}")
        self._t0, self._t1 = float(start), float(start) + float(duration)
        self._corrupt = corrupt
        self._value = float(value)
        self._X_in = self.DeclareAbstractInputPort("X_WE_in", AbstractValue.Make(RigidTransform()))
        self._V_in = self.DeclareVectorInputPort("V_WE_in", 6)
        self._A_in = self.DeclareVectorInputPort("A_WE_in", 6)
        time_ = self.time_ticket()
        self.DeclareAbstractOutputPort(
            "X_WE",
            lambda: AbstractValue.Make(RigidTransform()),
            self._CalcX,
            prerequisites_of_calc={time_, self._X_in.ticket()},
        )
        self.DeclareVectorOutputPort(
            "V_WE",
            6,
            lambda c, o: self._CalcVector(c, o, self._V_in, "V_WE"),
            prerequisites_of_calc={time_, self._V_in.ticket()},
        )
        self.DeclareVectorOutputPort(
            "A_WE",
            6,
            lambda c, o: self._CalcVector(c, o, self._A_in, "A_WE"),
            prerequisites_of_calc={time_, self._A_in.ticket()},
        )

    def _faulty(self, context, name) -> bool:
        return name in self._corrupt and self._t0 <= context.get_time() < self._t1

    def _CalcX(self, context, value):
        X = self._X_in.Eval(context)
        if self._faulty(context, "X_WE"):
            X = RigidTransform(X.rotation(), np.full(3, self._value))
        value.set_value(X)

    def _CalcVector(self, context, out: BasicVector, port, name):
        x = port.Eval(context)
        out.SetFromVector(np.full(6, self._value) if self._faulty(context, name) else x)
