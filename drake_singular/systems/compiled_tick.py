"""The SingularityController's cache entries when its law is compiled
(:class:`~drake_singular.laws.compiled.CompiledChangKhatibLaw`).

Two entries: the plant terms (A, C v, g, J, J̇v and the 4×4 pose X_WE of Ep — the
tick's only Drake calls) with the singularity analysis of that state, keyed on the state
alone, and the tick, whose value is one Context's
:class:`~drake_singular.kernels.buffers.TickBuffers`. The held-direction update is an
unrestricted update computed from the Context the step's torque came from, so in a
closed loop it reads the tick's cache and the tick runs once per step. Where Drake
evaluates the tick twice at one state (the plant's discrete update after ours, with the
updated held directions), the terms and the analysis are computed once for both.

Drake's arrays go to the kernels as Drake returns them (C vectors, column-major
matrices, the held discrete state read-only): the one specialization ``warm_up``
compiles; the kernel copies what it needs into per-Context scratch.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import ValueProducer

from drake_singular.kernels.inputs import check_inputs
from drake_singular.kernels.rate import limit_rate
from drake_singular.laws.base import DesiredMotion, TickResult
from drake_singular.opspace import OpSpaceTerms
from drake_singular.systems.ports import CONTROLLER_OUTPUTS, port_size

_KV = JacobianWrtVariable.kV
_FAULT, _NO_FAULT = np.ones(1), np.zeros(1)


class _Buffers:
    """Per-context value of the tick entry: the law's TickBuffers and a plant Context
    for the ``on_invalid_input="hold"`` torque (deep-copied with its Context, so cloned
    Contexts never share them)."""

    def __init__(self, law: Any, plant_context: Any, nq: int):
        self.law = law
        self.plant_context = plant_context
        self.nq = nq
        self.result = law.new_buffers(nq)

    def __deepcopy__(self, memo: dict) -> _Buffers:
        other = _Buffers(self.law, self.plant_context.Clone(), self.nq)
        other.result.copy_from(self.result)
        return other


class _Terms:
    """Per-context value of the plant-terms entry: a plant Context, the terms and the
    singularity analysis of this state (``analysis.sf/grad/djac``, once ``analysed``)."""

    def __init__(self, plant_context: Any, law: Any, nq: int):
        self.plant_context = plant_context
        self.law = law
        self.nq = nq
        self.result: tuple = ()
        self.analysis = law.new_buffers(nq)  # its sf/grad/djac: shared by ticks at this state
        self.analysed = False

    def __deepcopy__(self, memo: dict) -> _Terms:
        return _Terms(self.plant_context.Clone(), self.law, self.nq)


class CompiledTick:
    """The compiled tick's cache entries and callbacks on ``system`` (a
    SingularityController; ``inputs`` its (state, X, V, A) ports, ``held_index`` the
    discrete state of the held directions)."""

    def __init__(self, system: Any, law: Any, inputs: tuple, held_index: int, shape: tuple):
        self._system = system
        self._law = law
        self._plant, self._frame_E, self._p, self._nq, self._k = shape
        self._offset = bool(np.any(self._p))
        self._W = self._plant.world_frame()
        self._ports = inputs
        self._held_index = held_index
        self._max_step = system._max_step  # the rate bound's steps (None: off)
        plant, nq = self._plant, self._nq
        state = inputs[0]
        self.terms = system.DeclareCacheEntry(
            "plant terms",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(_Terms(plant.CreateDefaultContext(), law, nq)),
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
                allocate=lambda: AbstractValue.Make(
                    _Buffers(law, plant.CreateDefaultContext(), nq)
                ),
                calc=self._calc,
            ),
            deps,
        )

    def buffers(self, context: Any) -> Any:
        """The tick's TickBuffers at ``context`` (the outputs read them)."""
        return self._value(context).result

    def _value(self, context: Any) -> Any:
        # = self.tick.Eval(context); on pybind11 (drake 1.51) Eval costs ≈ 0.6 µs more
        return self.tick.EvalAbstract(context).get_value()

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

    def declare_outputs(self, B: np.ndarray) -> None:
        """Declares the controller's outputs (systems.ports.CONTROLLER_OUTPUTS) on the
        system, each read from the tick's buffers; ``B`` is the actuation matrix (n×n_u)."""
        system, tick, k = self._system, self.tick, self._k
        deps = {tick.ticket()}
        value = tick.EvalAbstract  # = Eval, cheaper on pybind11 (see _value)
        Bt = B.T
        if B.shape[0] == B.shape[1] and np.array_equal(B, np.eye(B.shape[0])):
            # = Bᵀτ bit for bit for a finite τ (+ 0.0 turns −0 into +0, as the product does)
            def actuation(c: Any, o: Any) -> None:
                o.SetFromVector(value(c).get_value().result.tau + 0.0)

            def clipped(c: Any, o: Any) -> None:
                o.SetFromVector(value(c).get_value().result.clipped + 0.0)

        else:

            def actuation(c: Any, o: Any) -> None:
                o.SetFromVector(Bt @ value(c).get_value().result.tau)

            def clipped(c: Any, o: Any) -> None:
                o.SetFromVector(Bt @ value(c).get_value().result.clipped)

        calcs = {
            "actuation": actuation,
            "singularity_measures": lambda c, o: o.SetFromVector(
                value(c).get_value().result.measures
            ),
            "singularity_active": lambda c, o: o.SetFromVector(value(c).get_value().result.active),
            "singular_directions": lambda c, o: o.SetFromVector(
                value(c).get_value().result.directions_flat
            ),
            "task_error": lambda c, o: o.SetFromVector(value(c).get_value().result.task_error),
            "actuation_clipped": clipped,
            "input_fault": lambda c, o: o.SetFromVector(
                _FAULT if value(c).get_value().result.fault else _NO_FAULT
            ),
        }
        for spec in CONTROLLER_OUTPUTS:
            size = port_size(spec, n_x=0, n_u=B.shape[1], k=k)
            system.DeclareVectorOutputPort(
                spec.name, size, calcs[spec.name], prerequisites_of_calc=deps
            )

    def _calc_terms(self, context: Any, abstract_value: Any) -> None:
        holder = abstract_value.get_mutable_value()
        pc, plant, E, p, W = holder.plant_context, self._plant, self._frame_E, self._p, self._W
        plant.SetPositionsAndVelocities(pc, self._ports[0].Eval(context))
        J = plant.CalcJacobianSpatialVelocity(pc, _KV, E, p, W, W)
        Jdotv = plant.CalcBiasSpatialAcceleration(pc, _KV, E, p, W, W).get_coeffs()
        X = plant.CalcRelativeTransform(pc, W, E)
        X_WE = X.GetAsMatrix4()
        if self._offset:  # the pose of Ep, as the numpy law computes it
            X_WE[:3, 3] = X.translation() + X.rotation().matrix() @ p
        A = plant.CalcMassMatrix(pc)
        b = plant.CalcBiasTerm(pc)
        g = -plant.CalcGravityGeneralizedForces(pc)
        holder.result = (A, b, g, J, Jdotv, X_WE)
        holder.analysed = False

    def _calc(self, context: Any, abstract_value: Any) -> None:
        self._calc_law(context, abstract_value)
        prev = self._system._previous_torque(context)
        if prev is not None:  # the output stage's rate bound (kernels.rate)
            limit_rate(abstract_value.get_mutable_value().result.tau, prev, self._max_step)

    def _calc_law(self, context: Any, abstract_value: Any) -> None:
        holder = abstract_value.get_mutable_value()
        buf = holder.result
        state, X_port, V_port, A_port = self._ports
        # Drake's arrays as they are (the kernels' one specialization; nothing is copied)
        x = state.Eval(context)
        X_d = X_port.EvalAbstract(context).get_value()
        M = X_d.GetAsMatrix4()
        V_d = V_port.Eval(context)
        A_d = A_port.Eval(context)
        held = context.get_discrete_state(self._held_index).get_value()
        law, nq = self._law, self._nq
        if check_inputs(x, V_d, A_d, M):
            if self._system._on_invalid == "raise":
                self._system._read_inputs(context)  # raises InputPortError naming the port
            x = np.where(np.isfinite(x), x, 0.0)
            pc = holder.plant_context
            self._plant.SetPositionsAndVelocities(pc, x)
            g = -self._plant.CalcGravityGeneralizedForces(pc)
            law.hold_into(buf, g, self._plant.CalcMassMatrix(pc), x[nq:], held.reshape(-1, 3))
            return
        terms_value = self.terms.EvalAbstract(context).get_value()
        terms = terms_value.result
        system = self._system
        extra: dict[str, Any] = {}  # the numeric law's remembered sides and nominal posture
        if system._nominal_port is not None:
            extra["q_nominal"] = system._nominal_posture(context, x)
        if law.numeric:
            index = system._sides_index  # the remembered sides, flat (the kernel's layout)
            sides = None if index is None else context.get_discrete_state(index).get_value()
            needs_oracle = law.tick_into(
                buf, x, M, V_d, A_d, held, terms, sides, extra.get("q_nominal")
            )
            if needs_oracle and sides is not None:
                extra["sides"] = system._sides(context)
        else:
            needs_oracle = law.tick_into(
                buf, x, M, V_d, A_d, held, terms, terms_value.analysis, terms_value.analysed
            )
            terms_value.analysed = True
        if needs_oracle:
            # A joint-space level acts (a joint in its limit buffer, a command scaled to
            # the velocity limits): this tick runs the numpy law, equal to the kernels
            # to 1e-9 where both apply, so the hand-over between them is seamless.
            pc, plant = terms_value.plant_context, self._plant
            v = np.array(x[nq:])
            sings = self._system.singularity_model().analyze_for_control(plant, pc, v)
            A, b, g, J, Jdotv, X_WE = terms
            R, p_WE = np.array(X_WE[:3, :3]), np.array(X_WE[:3, 3])
            full = OpSpaceTerms(
                A=A, b=b, g=g, J=J, Jdotv=Jdotv, X_WE=RigidTransform(RotationMatrix(R), p_WE),
                V_WE=J @ v, q=np.array(x[:nq]),
            )  # fmt: skip
            held_k = np.array(held).reshape(self._k, 3)
            motion = DesiredMotion(X_d, V_d, A_d, extra.get("q_nominal"))
            if "sides" in extra:
                result = law.compute(full, v, sings, motion, held_k, sides=extra["sides"])
            else:
                result = law.compute(full, v, sings, motion, held_k)
            buf.copy_from(result)
