"""The SingularityController's cache entries when its law is compiled
(:class:`~drake_singular.laws.compiled.CompiledChangKhatibLaw`).

Two entries: the plant terms (A, C v, g, J, J̇v, R_WE, p_WE of Ep — the tick's only
Drake calls), keyed on the state alone, and the tick, whose value is one Context's
:class:`~drake_singular.kernels.buffers.TickBuffers`. In a step Drake evaluates the tick
at two (held, time) pairs for one state (the update, then the loggers after it): the
terms are computed once. The held-direction update reads the tick's ``held``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import ValueProducer

from drake_singular.laws.base import DesiredMotion, TickResult
from drake_singular.opspace import OpSpaceTerms

_KV = JacobianWrtVariable.kV


class _Buffers:
    """Per-context value of the tick entry: the law's TickBuffers and a plant Context
    for the ``on_invalid_input="hold"`` torque (deep-copied with its Context, so cloned
    Contexts never share them)."""

    def __init__(self, law: Any, plant_context: Any):
        self.law = law
        self.plant_context = plant_context
        self.result = law.new_buffers()

    def __deepcopy__(self, memo: dict) -> _Buffers:
        other = _Buffers(self.law, self.plant_context.Clone())
        other.result.copy_from(self.result)
        return other


class _Terms:
    """Per-context value of the plant-terms entry: a plant Context and the terms."""

    def __init__(self, plant_context: Any):
        self.plant_context = plant_context
        self.result: tuple = ()

    def __deepcopy__(self, memo: dict) -> _Terms:
        return _Terms(self.plant_context.Clone())


def _writeable(a: Any) -> np.ndarray:
    a = np.asarray(a)
    return a if a.flags.writeable and a.flags.c_contiguous else np.array(a)


class CompiledTick:
    """The compiled tick's cache entries and callbacks on ``system`` (a
    SingularityController; ``inputs`` its (state, X, V, A) ports, ``held_index`` the
    discrete state of the held directions)."""

    def __init__(self, system: Any, law: Any, inputs: tuple, held_index: int, shape: tuple):
        self._system = system
        self._law = law
        self._plant, self._frame_E, self._p, self._nq, self._k = shape
        self._ports = inputs
        self._held_index = held_index
        plant = self._plant
        state = inputs[0]
        self.terms = system.DeclareCacheEntry(
            "plant terms",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(_Terms(plant.CreateDefaultContext())),
                calc=self._calc_terms,
            ),
            {state.ticket()},
        )
        deps = {port.ticket() for port in inputs}
        deps |= {system.discrete_state_ticket(held_index), self.terms.ticket()}
        deps |= system._joint_space_tickets()  # the sides, the nominal posture (if any)
        self.tick = system.DeclareCacheEntry(
            "singularity control tick",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(_Buffers(law, plant.CreateDefaultContext())),
                calc=self._calc,
            ),
            deps,
        )

    def buffers(self, context: Any) -> Any:
        """The tick's TickBuffers at ``context`` (the outputs read them)."""
        return self.tick.Eval(context).result

    def result(self, context: Any) -> TickResult:
        """A TickResult (copies) of the tick at ``context``."""
        b = self.buffers(context)
        return TickResult(
            tau=b.tau.copy(),
            tau_unclipped=b.tau_unclipped.copy(),
            clipped=b.clipped.copy(),
            task_error=b.task_error.copy(),
            measures=b.measures.copy(),
            active=b.active.copy(),
            weights=b.weights.copy(),
            directions=b.directions.copy(),
            held=b.held.copy(),
            finite=b.finite,
            fault=b.fault,
        )

    def _calc_terms(self, context: Any, abstract_value: Any) -> None:
        holder = abstract_value.get_mutable_value()
        pc, plant, E, p = holder.plant_context, self._plant, self._frame_E, self._p
        plant.SetPositionsAndVelocities(pc, self._ports[0].Eval(context))
        W = plant.world_frame()
        J = plant.CalcJacobianSpatialVelocity(pc, _KV, E, p, W, W)
        Jdotv = plant.CalcBiasSpatialAcceleration(pc, _KV, E, p, W, W).get_coeffs()
        X = plant.CalcRelativeTransform(pc, W, E)
        R = _writeable(X.rotation().matrix())
        p_WE = _writeable(X.translation() + R @ p) if np.any(p) else _writeable(X.translation())
        A = plant.CalcMassMatrix(pc)
        b = plant.CalcBiasTerm(pc)
        g = -plant.CalcGravityGeneralizedForces(pc)
        holder.result = tuple(_writeable(a) for a in (A, b, g, J, Jdotv)) + (R, p_WE)

    def _calc(self, context: Any, abstract_value: Any) -> None:
        holder = abstract_value.get_mutable_value()
        buf = holder.result
        state, X_port, V_port, A_port = self._ports
        # copies: writeable C arrays (the one specialization of the kernels)
        x = np.array(state.Eval(context), dtype=float)
        X_d = X_port.Eval(context)
        V_d = np.array(V_port.Eval(context), dtype=float)
        A_d = np.array(A_port.Eval(context), dtype=float)
        held = context.get_discrete_state(self._held_index).get_value().reshape(self._k, 3)
        held = _writeable(held)
        law, nq = self._law, self._nq
        M = X_d.GetAsMatrix4()
        if law.bad_input(x, V_d, A_d, M) is not None:
            if self._system._on_invalid == "raise":
                self._system._read_inputs(context)  # raises InputPortError naming the port
            x = np.where(np.isfinite(x), x, 0.0)
            pc = holder.plant_context
            self._plant.SetPositionsAndVelocities(pc, x)
            g = -self._plant.CalcGravityGeneralizedForces(pc)
            law.hold_into(buf, g, self._plant.CalcMassMatrix(pc), x[nq:], held)
            return
        terms_value = self.terms.Eval(context)
        terms = terms_value.result
        desired = (_writeable(M[:3, :3]), _writeable(M[:3, 3]), V_d, A_d, held)
        system = self._system
        extra: dict[str, Any] = {}  # the numeric law's remembered sides and nominal posture
        if system._sides_index is not None:
            extra["sides"] = system._sides(context)
        if system._nominal_port is not None:
            extra["q_nominal"] = system._nominal_posture(context, x)
        law.tick_into(buf, terms, x[:nq], x[nq:], desired, **extra)
        if law.needs_oracle(buf, x[:nq], terms[3], terms[4], V_d, A_d):
            # A joint-space level acts (a joint in its limit buffer, a command scaled to
            # the velocity limits): this tick runs the numpy law, equal to the kernels
            # to 1e-9 where both apply, so the hand-over between them is seamless.
            pc, plant = terms_value.plant_context, self._plant
            sings = self._system.singularity_model().analyze(plant, pc, x[nq:])
            A, b, g, J, Jdotv, R, p_WE = terms
            full = OpSpaceTerms(
                A=A, b=b, g=g, J=J, Jdotv=Jdotv, X_WE=RigidTransform(RotationMatrix(R), p_WE),
                V_WE=J @ x[nq:], q=x[:nq],
            )  # fmt: skip
            motion = DesiredMotion(X_d, V_d, A_d, extra.get("q_nominal"))
            if "sides" in extra:
                result = law.compute(full, x[nq:], sings, motion, held, sides=extra["sides"])
            else:
                result = law.compute(full, x[nq:], sings, motion, held)
            buf.copy_from(result)
