"""The controller of the 3R null-space experiment (paper eqs. 3-5, one projector or the other)."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable
from pydrake.systems.framework import Context, InputPort, LeafSystem, OutputPort, ValueProducer

from drake_singular.errors import ConfigurationError
from drake_singular.opspace import (
    dynamically_consistent_inverse,
    lambda_,
    mu,
    null_space_projector,
    pinv_null_space_projector,
)

PROJECTORS = ("dyn", "pinv")


class NullSpaceDemoController(LeafSystem):
    """Operational-space position control of a point plus a projected null-space torque.

    .. pydrake_system::

        name: NullSpaceDemoController
        input_ports:
        - estimated_state
        output_ports:
        - actuation

    With ``x`` the position of point E (origin of ``frame_E``) along the world axes
    ``task_axes``, ``J`` (m×n) the matching rows of its translational Jacobian in W and
    ``A, b, g`` the plant's mass matrix, Coriolis and gravity terms, the generalized
    force is (paper eqs. 3–5)::

        F* = Kp (x_d − x) − Kv ẋ
        Γ  = Jᵀ (Λ F* + μ) + Nᵀ Γ₀ + g,        Γ₀ = −A k₀ (q − q_post)

    with ``Λ = (J A⁻¹ Jᵀ)⁻¹``, ``μ = J̄ᵀ b − Λ J̇v`` and ``Nᵀ = I − Jᵀ J̄ᵀ`` for
    ``projector="dyn"`` or ``Nᵀ = I − Jᵀ J⁺ᵀ`` for ``projector="pinv"``. Γ₀ has no
    dissipation (the paper's Figs. 1–2). Gravity is compensated in full (``+g``,
    since ``Jᵀ p + Nᵀ g = g`` only holds for the dynamically consistent Nᵀ); for
    the horizontal 3R arm g = 0. ``actuation`` is Γ mapped to the plant's actuators.

    The controller's plant Context lives in a cache entry keyed on
    ``estimated_state``, so the system works with cloned contexts.

    Args:
        plant: the controller's model, a finalized ``MultibodyPlant`` (float) with one
            actuator per velocity (e.g. from :func:`drake_singular.add_planar_3r`).
        projector: ``"dyn"`` (dynamically consistent) or ``"pinv"`` (pseudo-inverse).
        frame_E: the frame whose origin is the operational point E.
        x_desired: desired position of E along ``task_axes`` in W (m).
        q_posture: q_post, the minimum of the posture potential (rad), size n.
        kp: task stiffness Kp per unit task mass (1/s²).
        kv: task damping Kv per unit task mass (1/s).
        k_posture: k₀ of the posture potential (1/s²); 0 switches Γ₀ off.
        task_axes: the world axes (0 = x, 1 = y, 2 = z) of the position task.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        *,
        projector: str = "dyn",
        frame_E: Frame,
        x_desired: np.ndarray,
        q_posture: np.ndarray,
        kp: float,
        kv: float,
        k_posture: float,
        task_axes: tuple[int, ...] = (0, 1),
    ):
        super().__init__()
        task_axes, x_desired, q_posture = _checked_arguments(
            plant, projector, frame_E, x_desired, q_posture, kp, kv, k_posture, task_axes
        )
        B = plant.MakeActuationMatrix()

        self._plant = plant
        self._frame_E = frame_E
        self._projector = projector
        self._rows = [3 + a for a in task_axes]  # translational rows of [ω; v]
        self._axes = list(task_axes)
        self._x_d = x_desired
        self._q_post = q_posture
        self._kp, self._kv, self._k0 = float(kp), float(kv), float(k_posture)
        self._B = B

        self._state_port = self.DeclareVectorInputPort(
            "estimated_state", plant.num_multibody_states()
        )
        state_ticket = {self.input_port_ticket(self._state_port.get_index())}
        self._plant_context_cache = self.DeclareCacheEntry(
            description="plant context at estimated_state",
            value_producer=ValueProducer(
                allocate=AbstractValue.Make(plant.CreateDefaultContext()).Clone,
                calc=self._CalcPlantContext,
            ),
            prerequisites_of_calc=state_ticket,
        )
        self._actuation_port = self.DeclareVectorOutputPort(
            "actuation",
            plant.num_actuated_dofs(),
            self._CalcActuation,
            prerequisites_of_calc=state_ticket,
        )

    def get_estimated_state_input_port(self) -> InputPort:
        return self._state_port

    def get_actuation_output_port(self) -> OutputPort:
        return self._actuation_port

    def _CalcPlantContext(self, context, abstract_value):
        plant_context = abstract_value.get_mutable_value()
        self._plant.SetPositionsAndVelocities(plant_context, self._state_port.Eval(context))

    def _CalcActuation(self, context, output):
        output.SetFromVector(
            self._B.T @ self.CalcGeneralizedForce(self._plant_context_cache.Eval(context))
        )

    def CalcGeneralizedForce(self, plant_context: Context) -> np.ndarray:
        """Γ (N·m) at the state of ``plant_context`` (a context of the controller's plant)."""
        plant = self._plant
        W = plant.world_frame()
        q = plant.GetPositions(plant_context)
        v = plant.GetVelocities(plant_context)
        A = plant.CalcMassMatrix(plant_context)
        b = plant.CalcBiasTerm(plant_context)
        g = -plant.CalcGravityGeneralizedForces(plant_context)
        origin = np.zeros(3)
        J = plant.CalcJacobianSpatialVelocity(
            plant_context, JacobianWrtVariable.kV, self._frame_E, origin, W, W
        )[self._rows]
        Jdotv = plant.CalcBiasSpatialAcceleration(
            plant_context, JacobianWrtVariable.kV, self._frame_E, origin, W, W
        ).get_coeffs()[self._rows]
        x = self._frame_E.CalcPoseInWorld(plant_context).translation()[self._axes]
        F_star = self._kp * (self._x_d - x) - self._kv * (J @ v)

        Lambda = lambda_(J, A)
        Jbar = dynamically_consistent_inverse(J, A, Lambda=Lambda)
        mu_ = mu(J, A, b, Jdotv, Lambda=Lambda, Jbar=Jbar)
        if self._projector == "dyn":
            NT = null_space_projector(J, A, Jbar=Jbar)
        else:
            NT = pinv_null_space_projector(J)
        Gamma0 = -A @ (self._k0 * (q - self._q_post))
        return J.T @ (Lambda @ F_star + mu_) + NT @ Gamma0 + g


def _checked_arguments(
    plant, projector, frame_E, x_desired, q_posture, kp, kv, k_posture, task_axes
):
    """NullSpaceDemoController's arguments, checked; (task_axes, x_desired, q_posture)."""
    if not isinstance(plant, MultibodyPlant) or not plant.is_finalized():
        raise ConfigurationError("plant must be a finalized MultibodyPlant (float)")
    if projector not in PROJECTORS:
        raise ConfigurationError(f"projector must be one of {PROJECTORS}, got {projector!r}")
    if not isinstance(frame_E, Frame):
        raise ConfigurationError(f"frame_E must be a Frame of plant, got {type(frame_E).__name__}")
    n = plant.num_velocities()
    if plant.num_positions() != n:
        raise ConfigurationError("plant must have q̇ = v (revolute/prismatic joints only)")
    B = plant.MakeActuationMatrix()
    if B.shape != (n, n) or not np.array_equal(B @ B.T, np.eye(n)):
        raise ConfigurationError("plant must have exactly one actuator per velocity")
    task_axes = tuple(int(a) for a in task_axes)
    if (
        not task_axes
        or any(a not in (0, 1, 2) for a in task_axes)
        or len(set(task_axes)) != len(task_axes)
    ):
        raise ConfigurationError(
            f"task_axes must be distinct world axes in (0, 1, 2), got {task_axes}"
        )
    if len(task_axes) > n:
        raise ConfigurationError(
            f"a {len(task_axes)}-D task needs at least that many joints (n = {n})"
        )
    x_desired = np.asarray(x_desired, dtype=float).reshape(-1)
    if x_desired.shape != (len(task_axes),):
        raise ConfigurationError(
            f"x_desired must have {len(task_axes)} entries, got {x_desired.size}"
        )
    q_posture = np.asarray(q_posture, dtype=float).reshape(-1)
    if q_posture.shape != (n,):
        raise ConfigurationError(f"q_posture must have {n} entries, got {q_posture.size}")
    if not (kp > 0 and kv > 0 and k_posture >= 0):
        raise ConfigurationError(
            f"need kp > 0, kv > 0, k_posture >= 0; got {kp}, {kv}, {k_posture}"
        )
    if not all(np.isfinite([kp, kv, k_posture])) or not np.all(np.isfinite(x_desired)):
        raise ConfigurationError("gains and x_desired must be finite")
    return task_axes, x_desired, q_posture
