"""The singularity controller LeafSystem, a pose trajectory source, and a builder helper."""

from __future__ import annotations

import math
import numbers
from dataclasses import fields

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame
from pydrake.systems.framework import LeafSystem, ValueProducer

from drake_singular.laws.chang_khatib import (
    ControllerGains,
    StrategyConfig,
    blend_weight,
    singularity_torques,
)
from drake_singular.opspace import check_operational_point, eval_opspace_terms
from drake_singular.singularities import Puma560Singularities, SingularityModel
from drake_singular.systems.trajectory import PoseTrajectorySource

_INVALID_INPUT_MODES = ("raise", "hold")
_EYE3 = np.eye(3)
_EYE3.setflags(write=False)


class _TickHolder:
    """Per-context scratch: the control plant's Context and the last tick's result."""

    def __init__(self, plant_context):
        self.plant_context = plant_context
        self.result = None

    def __deepcopy__(self, memo):
        return _TickHolder(self.plant_context.Clone())


def effort_limits_of(plant: MultibodyPlant) -> np.ndarray:
    """|τ| limits (N·m or N) in generalized-velocity order; inf where a joint has no actuator."""
    B = plant.MakeActuationMatrix()  # nv × nu
    lim_u = np.array(
        [plant.get_joint_actuator(i).effort_limit() for i in plant.GetJointActuatorIndices()]
    )
    lim = np.full(plant.num_velocities(), np.inf)
    for j in range(B.shape[1]):
        lim[np.argmax(np.abs(B[:, j]))] = lim_u[j]
    return lim


class SingularityController(LeafSystem):
    """Operational-space control that enters, holds and leaves kinematic singularities.

    Chang & Khatib (IROS 1995): outside every singular neighbourhood, full
    operational-space control of the pose of point Ep of frame E; inside, J rotated
    into the singular frame with the singular rows deleted, and the null space of
    that reduced Jacobian (through J̄ᵣ = A⁻¹JᵣᵀΛᵣ) steering the singular directions —
    Type 1 (PUMA elbow) by sᵢ(q) as a task coordinate, Type 2 (wrist, overhead) by
    holding the singular direction or turning it orthogonal to a commanded motion.
    See :mod:`drake_singular.laws.chang_khatib` for the equations and the hand-over.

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

    Ports (all quantities in the world frame W, SI units):

    - ``estimated_state`` (2n): [q; v] of the arm (rad, rad/s).
    - ``X_WE_desired`` (abstract RigidTransform): desired pose of Ep.
    - ``V_WE_desired`` (6): desired spatial velocity ``[ω; v]`` (rad/s, m/s).
    - ``A_WE_desired`` (6): desired spatial acceleration ``[α; a]`` (rad/s², m/s²).
    - ``actuation`` (n_u): actuator torques (N·m), clipped to the effort limits.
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
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        frame_E: Frame,
        *,
        p_EoEp_E=(0.0, 0.0, 0.0),
        singularities: SingularityModel | None = None,
        gains: ControllerGains | None = None,
        postures: dict | None = None,
        control_period: float = 1e-3,
        on_invalid_input: str = "raise",
        effort_limits=None,
        task_rows=None,
    ):
        super().__init__()
        if not isinstance(plant, MultibodyPlant):
            raise ValueError(f"plant must be a MultibodyPlant, got {type(plant).__name__}")
        if not plant.is_finalized():
            raise ValueError("plant must be finalized (call plant.Finalize()) before use")
        p = check_operational_point(plant, frame_E, p_EoEp_E)
        if on_invalid_input not in _INVALID_INPUT_MODES:
            raise ValueError(
                f"on_invalid_input must be one of {_INVALID_INPUT_MODES}, got {on_invalid_input!r}"
            )
        if not (
            isinstance(control_period, numbers.Real)
            and math.isfinite(control_period)
            and control_period > 0
        ):
            raise ValueError(f"control_period must be a number > 0 (s), got {control_period!r}")
        self._plant = plant
        self._frame_E = frame_E
        self._p = p
        self._n = plant.num_velocities()
        self._nq = plant.num_positions()
        if task_rows is None:
            task_rows = tuple(range(6))
        task_rows = tuple(int(r) for r in task_rows)
        if (
            not task_rows
            or len(set(task_rows)) != len(task_rows)
            or not all(0 <= r < 6 for r in task_rows)
        ):
            raise ValueError(
                f"task_rows must be distinct indices into [ω; v] (0..5), got {task_rows}"
            )
        excluded_rows = tuple(r for r in range(6) if r not in task_rows)
        if singularities is None:
            from drake_singular.robots import is_puma560

            if is_puma560(plant) and not excluded_rows:
                singularities = Puma560Singularities(plant)
            else:
                from drake_singular.singularities.numeric import GenericSingularities

                singularities = GenericSingularities(
                    plant, frame_E, p_EoEp_E=p, task_rows=task_rows
                )
        if not isinstance(singularities, SingularityModel):
            raise ValueError(
                f"singularities must be a SingularityModel, got {type(singularities).__name__}"
            )
        # A model evaluates frames of the plant it was built on (e.g. Puma560Singularities
        # of a PUMA plant handed the 3R plant): it must be this plant.
        model_plant = getattr(singularities, "_plant", None)
        if model_plant is not None and model_plant is not plant:
            raise ValueError(
                f"singularities ({type(singularities).__name__}) was built for another plant "
                f"({model_plant.num_positions()} positions), not this one "
                f"({plant.num_positions()} positions); build it on the controller's plant"
            )
        self._model = singularities
        self._names = tuple(singularities.names)
        k = len(self._names)
        self._k = k
        gains = ControllerGains() if gains is None else gains
        if not isinstance(gains, ControllerGains):
            raise ValueError(f"gains must be a ControllerGains, got {type(gains).__name__}")
        for f in fields(gains):
            # validate() accepts anything float() converts ("400", True); the law needs numbers.
            val = getattr(gains, f.name)
            if isinstance(val, bool) or not isinstance(val, numbers.Real):
                raise ValueError(f"ControllerGains.{f.name} must be a number, got {val!r}")
        gains.validate()
        postures = dict(postures or {})
        for name, sign in postures.items():
            if name not in self._names:
                raise ValueError(f"posture for unknown singularity {name!r}; known: {self._names}")
            if sign not in (1, -1, 1.0, -1.0):
                raise ValueError(f"posture for {name!r} must be +1 or -1, got {sign!r}")
        self._config = StrategyConfig(
            gains=gains, postures=postures, dt=control_period, excluded_rows=excluded_rows
        )
        self._on_invalid = on_invalid_input
        self._limits = effort_limits_of(plant)
        if effort_limits is not None:
            lim = np.asarray(effort_limits, dtype=float)
            if lim.shape != (self._n,) or not np.all(lim > 0) or np.any(np.isnan(lim)):
                raise ValueError(
                    f"effort_limits must be {self._n} values > 0 (N·m), got {effort_limits!r}"
                )
            self._limits = lim
        self._B = plant.MakeActuationMatrix()
        nu = self._B.shape[1]

        self._state_port = self.DeclareVectorInputPort("estimated_state", self._nq + self._n)
        self._X_port = self.DeclareAbstractInputPort(
            "X_WE_desired", AbstractValue.Make(RigidTransform())
        )
        self._V_port = self.DeclareVectorInputPort("V_WE_desired", 6)
        self._A_port = self.DeclareVectorInputPort("A_WE_desired", 6)
        # Discrete state: the held Type 2 directions (k×3, zeros = not yet held).
        self._held_index = self.DeclareDiscreteState(3 * k)
        self.DeclarePeriodicDiscreteUpdateEvent(control_period, 0.0, self._update_held)

        # The singularity analysis depends on the state alone. Its own cache entry lets
        # the tick and the held-direction update share it: in a step Drake evaluates
        # them at different (state, held, time) — the update after the plant has
        # stepped — so a tick cache alone would run the analysis twice a step.
        self._analysis = self.DeclareCacheEntry(
            "singularity analysis",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(_TickHolder(plant.CreateDefaultContext())),
                calc=self._calc_analysis,
            ),
            {self._state_port.ticket()},
        )
        self._tick = self.DeclareCacheEntry(
            "singularity control tick",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(_TickHolder(plant.CreateDefaultContext())),
                calc=self._calc_tick,
            ),
            {
                self._state_port.ticket(),
                self._X_port.ticket(),
                self._V_port.ticket(),
                self._A_port.ticket(),
                self.discrete_state_ticket(self._held_index),
                self._analysis.ticket(),
            },
        )
        deps = {self._tick.ticket()}
        B = self._B
        outputs = (
            ("actuation", nu, lambda r: B.T @ r.tau),
            ("singularity_measures", k, lambda r: r.measures),
            ("singularity_active", k, lambda r: r.active),
            ("singular_directions", 6 * k, lambda r: r.directions.reshape(-1)),
            ("task_error", 6, lambda r: r.task_error),
            ("actuation_clipped", nu, lambda r: B.T @ r.clipped),
            ("input_fault", 1, lambda r: [1.0 if r.fault else 0.0]),
        )
        for name, size, value in outputs:
            self.DeclareVectorOutputPort(
                name,
                size,
                lambda c, o, value=value: o.SetFromVector(value(self._result(c))),
                prerequisites_of_calc=deps,
            )

    # -- public helpers -------------------------------------------------------------
    def singularity_names(self) -> tuple:
        """Names of the singularities, in the order of the measure/active outputs."""
        return self._names

    def singularity_model(self) -> SingularityModel:
        return self._model

    def effort_limits(self) -> np.ndarray:
        return self._limits.copy()

    def epsilons(self) -> np.ndarray:
        return np.array([self._model.epsilons[n] for n in self._names])

    # -- callbacks ---------------------------------------------------------------------
    def _result(self, context):
        return self._tick.Eval(context).result

    def _read_inputs(self, context):
        """Inputs as arrays; raises ValueError naming the port on bad values."""
        x = self._state_port.Eval(context)
        X = self._X_port.Eval(context)
        V = self._V_port.Eval(context)
        A = self._A_port.Eval(context)
        for name, val in (("estimated_state", x), ("V_WE_desired", V), ("A_WE_desired", A)):
            if not np.isfinite(val).all():
                raise ValueError(f"input port {name!r} has non-finite values: {np.asarray(val)}")
        M = X.GetAsMatrix4()
        if not np.isfinite(M).all():
            raise ValueError(f"input port 'X_WE_desired' has non-finite values:\n{M}")
        # RigidTransform does not check its rotation in release builds.
        R = M[:3, :3]
        if not np.abs(R.T @ R - _EYE3).max() < 1e-6:
            raise ValueError(f"input port 'X_WE_desired' has a non-orthonormal rotation:\n{R}")
        return np.asarray(x), X, np.asarray(V), np.asarray(A)

    def _calc_tick(self, context, abstract_value):
        holder = abstract_value.get_mutable_value()
        held = context.get_discrete_state(self._held_index).get_value().reshape(self._k, 3)
        plant = self._plant
        try:
            x, X_d, V_d, A_d = self._read_inputs(context)
            fault = False
        except ValueError:
            if self._on_invalid == "raise":
                raise
            fault = True
            x = self._state_port.Eval(context)
            x = np.where(np.isfinite(x), x, 0.0)
        v = x[self._nq :]
        if fault:
            pc = holder.plant_context
            plant.SetPositionsAndVelocities(pc, x)
            holder.result = self._hold_result(pc, v, held)
            return
        # The analysis entry's plant Context already holds this state (and its
        # kinematics): evaluate the plant terms there rather than in a second Context.
        analysis = self._analysis.Eval(context)
        terms = eval_opspace_terms(plant, analysis.plant_context, self._frame_E, self._p)
        holder.result = self._torque_law(terms, v, analysis.result, X_d, V_d, A_d, held)

    def _calc_analysis(self, context, abstract_value):
        holder = abstract_value.get_mutable_value()
        x = np.asarray(self._state_port.Eval(context))
        self._plant.SetPositionsAndVelocities(holder.plant_context, x)
        holder.result = self._model.analyze(self._plant, holder.plant_context, x[self._nq :])

    def _torque_law(self, terms, v, sings, X_d, V_d, A_d, held):
        """The TickResult of one tick from the plant terms and the inputs.

        Subclasses (the baselines of :mod:`drake_singular.systems.baselines`) override this
        to replace the singularity strategy and keep the ports, the input checks and
        the diagnostics.
        """
        return singularity_torques(
            terms,
            v,
            sings,
            X_d,
            V_d,
            A_d,
            held,
            self._config,
            self._model.type1_targets,
            self._limits,
        )

    def _hold_result(self, pc, v, held):
        from drake_singular.laws.chang_khatib import TickResult

        plant = self._plant
        g = -plant.CalcGravityGeneralizedForces(pc)
        A = plant.CalcMassMatrix(pc)
        tau = g - self._config.gains.kd_null * (A @ v)
        tau_c = np.clip(tau, -self._limits, self._limits)
        k = self._k
        r = TickResult(
            tau=tau_c,
            tau_unclipped=tau,
            clipped=(np.abs(tau) > self._limits).astype(float),
            task_error=np.zeros(6),
            measures=np.zeros(k),
            active=np.zeros(k),
            weights=np.zeros(k),
            directions=np.zeros((k, 6)),
            held=held.copy(),
            fault=True,
        )
        return r

    def _update_held(self, context, discrete_state):
        held = None
        if self._tick.is_out_of_date(context):
            held = self._held_outside_neighbourhoods(context)
        if held is None:
            held = self._result(context).held
        discrete_state.get_mutable_vector(self._held_index).SetFromVector(held.reshape(-1))

    def _held_outside_neighbourhoods(self, context):
        """The tick's ``held`` output without computing its torque, or None.

        When no singularity has a positive strategy weight (|sᵢ| ≥ εᵢ for all), the
        tick's held directions are each Type 2 direction's current axis (zeros for
        Type 1) — independent of the held input and of the desired motion — so the
        analysis alone gives them. Otherwise, and on invalid inputs (the tick handles
        those), None.
        """
        try:
            self._read_inputs(context)
        except ValueError:
            return None
        sings = self._analysis.Eval(context).result
        beta = self._config.gains.blend
        held = np.zeros((self._k, 3))
        for i, s in enumerate(sings):
            if blend_weight(s.measure, s.epsilon, beta) > 0.0:
                return None
            if s.type == 2:
                held[i] = s.axis
        return held


def add_singularity_controller(
    builder,
    plant: MultibodyPlant,
    control_plant: MultibodyPlant,
    frame_E: Frame,
    trajectory,
    *,
    model_instance=None,
    name: str = "singularity_controller",
    **controller_kwargs,
):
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
