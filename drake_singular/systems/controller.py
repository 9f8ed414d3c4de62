"""The controller LeafSystem (one system for every torque law) and a builder helper."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame
from pydrake.systems.framework import LeafSystem, ValueProducer

from drake_singular.errors import InputPortError
from drake_singular.laws.base import DesiredMotion, TickResult, TorqueLaw
from drake_singular.laws.chang_khatib import ControllerGains
from drake_singular.laws.rate import DEFAULT_TORQUE_RATE, max_torque_steps, rate_limited
from drake_singular.opspace import eval_opspace_terms
from drake_singular.singularities import SingularityModel
from drake_singular.systems.arguments import (
    LawArg,
    build_law,
    check_nominal_posture,
    check_torque_rate,
    controller_setup,
    effort_limits_of,
)
from drake_singular.systems.compiled_tick import CompiledTick
from drake_singular.systems.ports import CONTROLLER_OUTPUTS, port_size
from drake_singular.systems.trajectory import PoseTrajectorySource

__all__ = [
    "SingularityController",
    "TickScratch",
    "add_singularity_controller",
    "effort_limits_of",
    "PoseTrajectorySource",
]

_EYE3 = np.eye(3)
_EYE3.setflags(write=False)
_ONE = np.ones(1)

#: Output port name → its value from the tick's result and the actuation matrix B (n×n_u).
_OUTPUT_VALUES: dict[str, Callable[[TickResult, np.ndarray], Any]] = {
    "actuation": lambda r, B: B.T @ r.tau,
    "singularity_measures": lambda r, B: r.measures,
    "singularity_active": lambda r, B: r.active,
    "singular_directions": lambda r, B: r.directions.reshape(-1),
    "task_error": lambda r, B: r.task_error,
    "actuation_clipped": lambda r, B: B.T @ r.clipped,
    "input_fault": lambda r, B: [1.0 if r.fault else 0.0],
}


class TickScratch:
    """Per-context scratch of a cache entry: the control plant's Context and the last
    computed value (a TickResult, or the singularity list). Deep-copied with its
    Context, so cloned system Contexts do not share it."""

    def __init__(self, plant_context: Any):
        self.plant_context = plant_context
        self.result: Any = None

    def __deepcopy__(self, memo: dict) -> TickScratch:
        return TickScratch(self.plant_context.Clone())


def declare_controller_outputs(
    system: LeafSystem, B: np.ndarray, k: int, result: Callable[[Any], TickResult], deps: set
) -> None:
    """Declares the outputs of :data:`~drake_singular.systems.ports.CONTROLLER_OUTPUTS`
    on ``system``, each computed from ``result(context)`` (a TickResult)."""
    n_u = B.shape[1]
    for spec in CONTROLLER_OUTPUTS:
        value = _OUTPUT_VALUES[spec.name]
        system.DeclareVectorOutputPort(
            spec.name,
            port_size(spec, n_x=0, n_u=n_u, k=k),
            lambda c, o, value=value: o.SetFromVector(value(result(c), B)),
            prerequisites_of_calc=deps,
        )


class SingularityController(LeafSystem):
    """Operational-space control that enters, holds and leaves kinematic singularities.

    Chang & Khatib (IROS 1995): outside every singular neighbourhood, full
    operational-space control of the pose of point Ep of frame E; inside, J rotated
    into the singular frame with the singular rows deleted, and the null space of
    that reduced Jacobian (through J̄ᵣ = A⁻¹JᵣᵀΛᵣ) steering the singular directions —
    Type 1 (PUMA elbow) by sᵢ(q) as a task coordinate, Type 2 (wrist, overhead) by
    holding the singular direction or turning it orthogonal to a commanded motion.
    See :mod:`drake_singular.laws.chang_khatib` for the equations and the hand-over.
    With another ``law`` (a :class:`~drake_singular.laws.base.TorqueLaw`, e.g. an
    operational-space baseline of :mod:`drake_singular.laws.osc`) it is the same system
    — ports, input checks, diagnostics — with that law's torques.

    .. pydrake_system::

        name: SingularityController
        input_ports:
        - estimated_state
        - X_WE_desired
        - V_WE_desired
        - A_WE_desired
        output_ports:
        - actuation
        - singularity_measures
        - singularity_active
        - singular_directions
        - task_error
        - actuation_clipped
        - input_fault

    Ports (all quantities in the world frame W, SI units; names and sizes in
    :mod:`drake_singular.systems.ports`):

    - ``estimated_state`` (2n): [q; v] of the arm (rad, rad/s).
    - ``X_WE_desired`` (abstract RigidTransform): desired pose of Ep.
    - ``V_WE_desired`` (6): desired spatial velocity ``[ω; v]`` (rad/s, m/s).
    - ``A_WE_desired`` (6): desired spatial acceleration ``[α; a]`` (rad/s², m/s²).
    - ``actuation`` (n_u): actuator torques (N·m), clipped to the effort limits and
      changed from the last tick's by at most ``torque_rate_limit`` (below).
    - ``singularity_measures`` (k): sᵢ(q), one per singularity in ``singularity_names()``
      order (PUMA: elbow [m], overhead [m], wrist [-]).
    - ``singularity_active`` (k): 1 inside the neighbourhood |sᵢ| < εᵢ, else 0.
    - ``singular_directions`` (6k): each singularity's unit direction ``[ω; v]``.
    - ``task_error`` (6): ``[rotation vector (rad); position (m)]`` of desired vs actual.
    - ``actuation_clipped`` (n_u): 1 where the torque was clipped to its limit.
    - ``input_fault`` (1): 1 when ``on_invalid_input="hold"`` replaced a bad input.

    Args:
        plant: a finalized MultibodyPlant of the arm used as the controller's model
            (separate from the simulated plant).
        frame_E: the operational frame, a frame of ``plant``.
        law: the torque law: None for the Chang–Khatib law built from ``gains``,
            ``postures`` and ``control_period`` — compiled
            (:class:`~drake_singular.laws.compiled.CompiledChangKhatibLaw`) for the
            analytic PUMA model, the numpy law otherwise; ``ChangKhatibLaw.from_setup``
            for the readable numpy law (the oracle) everywhere; a TorqueLaw; or a factory
            ``LawSetup -> TorqueLaw`` called with the checked arguments.
        p_EoEp_E: the operational point Ep in E (m).
        singularities: a SingularityModel; None picks the analytic PUMA model when
            ``plant`` is the PUMA 560, else the generic numeric one.
        gains: ControllerGains (defaults if None).
        postures: name → +1/−1, the sign of a Type 1 measure when leaving sᵢ = 0
            (for the PUMA elbow, ``elbow_posture_sign("up"|"down")``).
        control_period: period of the discrete update that holds Type 2 directions (s).
        on_invalid_input: ``"raise"`` (default) raises on NaN/inf inputs (or a
            non-orthonormal desired rotation), naming the port; ``"hold"`` outputs
            gravity compensation plus joint damping instead and sets ``input_fault``.
        effort_limits: |τ| limits (N·m) in generalized-velocity order; default the
            plant's actuator effort limits.
        task_rows: the controlled rows of ``[ω; v]`` (default all six); e.g. ``(2, 3, 4)``
            (ωz, vx, vy) for an arm moving in the horizontal plane. The other rows are
            left free, like singular directions without a strategy.
        joint_limits: the top level of the hierarchy, joints held off their position
            limits: ``"plant"`` (default) the plant's limits with a 5° buffer; a
            :class:`~drake_singular.laws.joint_space.JointLimits`; None: off.
        velocity_limits: the commanded task speed is scaled so that no joint exceeds its
            limit: ``"plant"`` (default) the plant's velocity limits, 3 rad/s where it
            has none; a :class:`~drake_singular.laws.joint_space.VelocityLimits`; None: off.
        posture: the lowest level, a joint-space posture: ``"auto"`` (default) on with
            default gains where the arm is redundant for its task (more joints than task
            rows); a :class:`~drake_singular.laws.joint_space.PostureTask`; None: off.
            With it the controller has a ``nominal_posture`` input port (n_q, rad).
        nominal_posture: the nominal posture (rad) when the ``nominal_posture`` port is
            not connected; None: the posture at initialization (the estimated state's q
            when the Simulator initializes; before that, the current q).
        torque_rate_limit: the output stage's bound on each joint's torque rate, in its
            effort limit per second (1/s; default 40: the whole range in 25 ms, 4 % of the
            limit per 1 ms tick); None: off. The law's τ is approached from the last
            tick's by one factor for all joints (:mod:`drake_singular.laws.rate`); the
            first tick after initialization is not bounded. Joints without an effort
            limit are not bounded.

    The joint-space levels are those of the Chang–Khatib law; the OSC baselines ignore them.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        frame_E: Frame,
        *,
        law: LawArg = None,
        p_EoEp_E: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
        singularities: SingularityModel | None = None,
        gains: ControllerGains | None = None,
        postures: dict | None = None,
        control_period: float = 1e-3,
        on_invalid_input: str = "raise",
        effort_limits: Sequence[float] | np.ndarray | None = None,
        task_rows: Sequence[int] | None = None,
        joint_limits: Any = "plant",
        velocity_limits: Any = "plant",
        posture: Any = "auto",
        nominal_posture: Sequence[float] | np.ndarray | None = None,
        torque_rate_limit: float | None = DEFAULT_TORQUE_RATE,
    ):
        super().__init__()
        setup = controller_setup(
            plant,
            frame_E,
            p_EoEp_E=p_EoEp_E,
            singularities=singularities,
            gains=gains,
            postures=postures,
            control_period=control_period,
            on_invalid_input=on_invalid_input,
            effort_limits=effort_limits,
            task_rows=task_rows,
            joint_limits=joint_limits,
            velocity_limits=velocity_limits,
            posture=posture,
        )
        self._nominal = check_nominal_posture(nominal_posture, plant)
        rate = check_torque_rate(torque_rate_limit)
        self._law = build_law(
            law, setup, gains=gains, postures=postures, effort_limits=effort_limits
        )
        self._plant = plant
        self._frame_E = frame_E
        self._p = setup.p_EoEp_E
        self._n = plant.num_velocities()
        self._nq = plant.num_positions()
        self._model = setup.singularities
        self._names = tuple(self._model.names)
        self._k = len(self._names)
        self._on_invalid = on_invalid_input
        self._max_step: np.ndarray | None = None  # each joint's largest τ change per tick
        if rate is not None:
            limits = np.asarray(self._law.effort_limits, dtype=float)
            self._max_step = max_torque_steps(rate, limits, setup.control_period)
        self._declare_ports_and_cache(setup.control_period)

    def _declare_ports_and_cache(self, control_period: float) -> None:
        plant, k = self._plant, self._k
        self._state_port = self.DeclareVectorInputPort("estimated_state", self._nq + self._n)
        self._X_port = self.DeclareAbstractInputPort(
            "X_WE_desired", AbstractValue.Make(RigidTransform())
        )
        self._V_port = self.DeclareVectorInputPort("V_WE_desired", 6)
        self._A_port = self.DeclareVectorInputPort("A_WE_desired", 6)
        # Discrete state: the held Type 2 directions and the mapped Type 1 targets' filter
        # states (k×3, zeros = not yet held / filtered).
        self._held_index = self.DeclareDiscreteState(3 * k)
        # An unrestricted update: Drake computes every unrestricted update of a step from
        # one Context, the one the step's torque was computed at, and MultibodyPlant's
        # own discrete step is one (its default sampled output ports). So the held
        # directions the tick used become the state (h_{k+1} = H(t_k, x_k, h_k)) and the
        # update reads the tick's cache instead of a second tick at the stepped state.
        self.DeclarePeriodicUnrestrictedUpdateEvent(control_period, 0.0, self._update_held)
        # the same update on demand (CalcForcedUnrestrictedUpdate), to step it by hand
        self.DeclareForcedUnrestrictedUpdateEvent(self._update_held)
        self._tau_index = None
        if self._max_step is not None:
            # [1 once a tick was applied; its τ]: the rate bound's reference
            self._tau_index = self.DeclareDiscreteState(self._n + 1)
        self._sides_index = None
        if self._law.uses_sides:
            # the remembered sides of unsigned measures (k×n; zeros = not yet known)
            self._sides_index = self.DeclareDiscreteState(k * self._n)
        self._nominal_port = None
        if self._law.uses_nominal_posture:
            self._nominal_port = self.DeclareVectorInputPort("nominal_posture", self._nq)
            # [1 once set; q at initialization]: the default nominal posture
            self._start_index = self.DeclareDiscreteState(self._nq + 1)
            self.DeclareInitializationDiscreteUpdateEvent(self._record_start_posture)
        B = plant.MakeActuationMatrix()
        self._compiled: CompiledTick | None = None
        if getattr(self._law, "compiled", False):
            ports = (self._state_port, self._X_port, self._V_port, self._A_port)
            shape = (plant, self._frame_E, self._p, self._nq, k)
            self._compiled = CompiledTick(self, self._law, ports, self._held_index, shape)
            self._tick = self._compiled.tick
            self._compiled.declare_outputs(B)
            return

        # The singularity analysis depends on the state alone. Its own cache entry lets
        # the tick and the held-direction update share it: in a step Drake evaluates
        # them at different (state, held, time) — the update after the plant has
        # stepped — so a tick cache alone would run the analysis twice a step.
        def scratch() -> AbstractValue:
            return AbstractValue.Make(TickScratch(plant.CreateDefaultContext()))

        self._analysis = self.DeclareCacheEntry(
            "singularity analysis",
            ValueProducer(allocate=scratch, calc=self._calc_analysis),
            {self._state_port.ticket()},
        )
        self._tick = self.DeclareCacheEntry(
            "singularity control tick",
            ValueProducer(allocate=scratch, calc=self._calc_tick),
            {
                self._state_port.ticket(),
                self._X_port.ticket(),
                self._V_port.ticket(),
                self._A_port.ticket(),
                self.discrete_state_ticket(self._held_index),
                self._analysis.ticket(),
            }
            | self._joint_space_tickets(),
        )
        declare_controller_outputs(self, B, k, self.tick_result, {self._tick.ticket()})

    def _joint_space_tickets(self) -> set:
        """The tick's dependencies on the joint-space state: the sides, the nominal posture."""
        tickets = set()
        if self._sides_index is not None:
            tickets.add(self.discrete_state_ticket(self._sides_index))
        if self._nominal_port is not None:
            tickets |= {self._nominal_port.ticket(), self.discrete_state_ticket(self._start_index)}
        if self._tau_index is not None:
            tickets.add(self.discrete_state_ticket(self._tau_index))
        return tickets

    def _previous_torque(self, context: Any) -> Any:
        """The rate bound's reference, [flag; τ of the last tick] (read-only), or None when
        the bound is off."""
        if self._tau_index is None:
            return None
        return context.get_discrete_state(self._tau_index).get_value()

    def _sides(self, context: Any) -> np.ndarray:
        """The remembered sides (k×n) of a law with ``uses_sides``."""
        assert self._sides_index is not None
        value = context.get_discrete_state(self._sides_index).get_value()
        return np.array(value).reshape(self._k, self._n)

    # -- public accessors ---------------------------------------------------------------
    def law(self) -> TorqueLaw:
        """The torque law this controller runs."""
        return self._law

    def plant(self) -> MultibodyPlant:
        """The control plant (the controller's model of the arm)."""
        return self._plant

    def singularity_names(self) -> tuple:
        """Names of the singularities, in the order of the measure/active outputs."""
        return self._names

    def singularity_model(self) -> SingularityModel:
        return self._model

    def effort_limits(self) -> np.ndarray:
        """|τ| limits (N·m) the law clips to, in generalized-velocity order (a copy)."""
        return np.array(self._law.effort_limits, dtype=float)

    def epsilons(self) -> np.ndarray:
        """εᵢ of each singularity, in ``singularity_names()`` order."""
        return np.array([self._model.epsilons[n] for n in self._names])

    def tick_result(self, context: Any) -> TickResult:
        """The TickResult of the control tick at ``context`` (what the outputs report)."""
        if self._compiled is not None:
            return self._compiled.result(context)
        return self._tick.Eval(context).result

    # -- callbacks ---------------------------------------------------------------------
    def _read_inputs(self, context: Any) -> tuple[np.ndarray, Any, np.ndarray, np.ndarray]:
        """Inputs as arrays; raises InputPortError naming the port on bad values."""
        x = self._state_port.Eval(context)
        X = self._X_port.Eval(context)
        V = self._V_port.Eval(context)
        A = self._A_port.Eval(context)
        for name, val in (("estimated_state", x), ("V_WE_desired", V), ("A_WE_desired", A)):
            if not np.isfinite(val).all():
                raise InputPortError(
                    f"input port {name!r} has non-finite values: {np.asarray(val)}"
                )
        M = X.GetAsMatrix4()
        if not np.isfinite(M).all():
            raise InputPortError(f"input port 'X_WE_desired' has non-finite values:\n{M}")
        # RigidTransform does not check its rotation in release builds.
        R = M[:3, :3]
        if not np.abs(R.T @ R - _EYE3).max() < 1e-6:
            raise InputPortError(f"input port 'X_WE_desired' has a non-orthonormal rotation:\n{R}")
        return np.asarray(x), X, np.asarray(V), np.asarray(A)

    def _calc_tick(self, context: Any, abstract_value: Any) -> None:
        self._calc_law_tick(context, abstract_value)
        prev = self._previous_torque(context)
        if prev is not None and prev[0] > 0.5:
            holder = abstract_value.get_mutable_value()
            assert self._max_step is not None
            tau = rate_limited(holder.result.tau, prev[1:], self._max_step)
            holder.result = dataclasses.replace(holder.result, tau=tau)

    def _calc_law_tick(self, context: Any, abstract_value: Any) -> None:
        holder = abstract_value.get_mutable_value()
        held = context.get_discrete_state(self._held_index).get_value().reshape(self._k, 3)
        plant = self._plant
        try:
            x, X_d, V_d, A_d = self._read_inputs(context)
        except InputPortError:
            if self._on_invalid == "raise":
                raise
            x = self._state_port.Eval(context)
            x = np.where(np.isfinite(x), x, 0.0)
            pc = holder.plant_context
            plant.SetPositionsAndVelocities(pc, x)
            g = -plant.CalcGravityGeneralizedForces(pc)
            holder.result = self._law.hold_result(g, plant.CalcMassMatrix(pc), x[self._nq :], held)
            return
        v = x[self._nq :]
        # The analysis entry's plant Context already holds this state (and its
        # kinematics): evaluate the plant terms there rather than in a second Context.
        analysis = self._analysis.Eval(context)
        terms = eval_opspace_terms(plant, analysis.plant_context, self._frame_E, self._p)
        q_nominal = self._nominal_posture(context, x) if self._nominal_port is not None else None
        desired = DesiredMotion(X_d, V_d, A_d, q_nominal)
        if self._sides_index is None:
            holder.result = self._law.compute(terms, v, analysis.result, desired, held)
        else:
            holder.result = self._law.compute(  # type: ignore[call-arg]
                terms, v, analysis.result, desired, held, sides=self._sides(context)
            )

    def _nominal_posture(self, context: Any, x: np.ndarray) -> np.ndarray:
        """The posture level's target: the ``nominal_posture`` port if connected (checked
        like the other inputs), else the constructor's, else the posture at initialization."""
        assert self._nominal_port is not None
        if self._nominal_port.HasValue(context):
            q = np.asarray(self._nominal_port.Eval(context))
            if not np.isfinite(q).all():
                raise InputPortError(f"input port 'nominal_posture' has non-finite values: {q}")
            return q
        if self._nominal is not None:
            return self._nominal
        start = context.get_discrete_state(self._start_index).get_value()
        return start[1:] if start[0] > 0.5 else x[: self._nq]

    def _record_start_posture(self, context: Any, discrete_state: Any) -> None:
        x = np.asarray(self._state_port.Eval(context))
        q = x[: self._nq]
        if np.isfinite(q).all():
            discrete_state.get_mutable_vector(self._start_index).SetFromVector(np.r_[1.0, q])

    def _calc_analysis(self, context: Any, abstract_value: Any) -> None:
        holder = abstract_value.get_mutable_value()
        x = np.asarray(self._state_port.Eval(context))
        self._plant.SetPositionsAndVelocities(holder.plant_context, x)
        holder.result = self._model.analyze_for_control(
            self._plant, holder.plant_context, x[self._nq :]
        )

    def _update_held(self, context: Any, state: Any) -> None:
        discrete_state = state.get_mutable_discrete_state()
        if self._tau_index is not None:  # the applied τ: the next tick's rate reference
            if self._compiled is not None:
                tau = self._compiled.buffers(context).tau
            else:
                tau = self._tick.Eval(context).result.tau
            discrete_state.get_mutable_vector(self._tau_index).SetFromVector(
                np.concatenate((_ONE, tau))
            )
        if not self._law.uses_held:
            return  # the law holds no direction: the held state stays zero, unused
        if self._compiled is not None:  # the tick's held (its cache, in a closed loop)
            buf = self._compiled.buffers(context)
            discrete_state.get_mutable_vector(self._held_index).SetFromVector(buf.held.reshape(-1))
            if self._sides_index is not None:  # the numeric law's remembered sides
                if buf.sides_valid:
                    discrete_state.get_mutable_vector(self._sides_index).SetFromVector(
                        buf.sides.reshape(-1)
                    )
            return
        held = sides = None
        if self._tick.is_out_of_date(context):
            held = self._held_without_tick(context)
            if held is not None and self._sides_index is not None:
                sings = self._analysis.Eval(context).result
                sides = self._law.sides_without_torques(sings, self._sides(context))
        if held is None:
            result = self.tick_result(context)
            held, sides = result.held, result.sides
        discrete_state.get_mutable_vector(self._held_index).SetFromVector(held.reshape(-1))
        if self._sides_index is not None and sides is not None:
            discrete_state.get_mutable_vector(self._sides_index).SetFromVector(sides.reshape(-1))

    def _held_without_tick(self, context: Any) -> np.ndarray | None:
        """The tick's ``held`` output without computing its torque, if the law can tell it
        from the analysis alone (TorqueLaw.held_without_torques); None on invalid inputs
        (the tick handles those)."""
        try:
            self._read_inputs(context)
        except InputPortError:
            return None
        return self._law.held_without_torques(self._analysis.Eval(context).result)


def add_singularity_controller(
    builder: Any,
    plant: MultibodyPlant,
    control_plant: MultibodyPlant,
    frame_E: Frame,
    trajectory: Any,
    *,
    model_instance: Any = None,
    name: str = "singularity_controller",
    **controller_kwargs: Any,
) -> tuple[SingularityController, PoseTrajectorySource]:
    """Adds a SingularityController and a PoseTrajectorySource and wires them.

    ``plant``'s state output (of ``model_instance``, default the whole plant) feeds
    ``estimated_state``; ``actuation`` feeds ``plant``'s actuation input; the source
    feeds the three desired inputs. ``frame_E`` is a frame of ``control_plant``.

    Returns (controller, source).
    """
    controller = builder.AddSystem(
        SingularityController(control_plant, frame_E, **controller_kwargs)
    )
    controller.set_name(name)
    source = builder.AddSystem(PoseTrajectorySource(trajectory))
    source.set_name(f"{name}_trajectory")
    if model_instance is None:
        state_port = plant.get_state_output_port()
        act_port = plant.get_actuation_input_port()
    else:
        state_port = plant.get_state_output_port(model_instance)
        act_port = plant.get_actuation_input_port(model_instance)
    builder.Connect(state_port, controller.GetInputPort("estimated_state"))
    builder.Connect(controller.GetOutputPort("actuation"), act_port)
    builder.Connect(source.GetOutputPort("X_WE"), controller.GetInputPort("X_WE_desired"))
    builder.Connect(source.GetOutputPort("V_WE"), controller.GetInputPort("V_WE_desired"))
    builder.Connect(source.GetOutputPort("A_WE"), controller.GetInputPort("A_WE_desired"))
    return controller, source
