"""Baseline controllers users compare the singularity strategy against (method.md, "Baselines").

Every baseline has the ports of :class:`~drake_singular.systems.controller.SingularityController`
(same names, sizes and units), clips to the same effort limits and reports it on
``actuation_clipped``, never emits NaN, and reports the same diagnostics (singularity
measures, neighbourhoods and directions from the same singularity model, the task
error) — so a scenario runs and is scored identically whatever the controller.

Operational-space baselines (:class:`OpSpaceBaseline` subclasses) differ from ours
*only* in how they invert the task-space mobility ``Λ⁻¹ = J A⁻¹ Jᵀ``; F* (gains,
velocity saturation), μ, gravity compensation and the null-space joint damping are
the same::

    Γ = Jᵀ Λ (F* − J̇v + J A⁻¹ b) + Nᵀ (−k_null A v) + g,   Nᵀ = I − Jᵀ Λ J A⁻¹

(``Jᵀ Λ J A⁻¹ b − Jᵀ Λ J̇v = Jᵀ μ``; for the non-redundant PUMA away from
singularities Nᵀ = 0, and the torque is plain OSC ``Jᵀ(Λ F* + μ) + g``.)

Mixed units. ``J A⁻¹ Jᵀ`` has rotational rows in 1/(kg·m²), translational rows in
1/kg. Damping and thresholds act on the *scaled* mobility
``M = S J A⁻¹ Jᵀ S`` with ``S = diag(L, L, L, 1, 1, 1)`` (rows ``[L ω; v]``, both m/s)
and ``L`` the arm's characteristic length (PUMA wrist centre: 0.625 m, the largest
lever arm, see :class:`~drake_singular.singularities.numeric.GenericSingularities`); M is in 1/kg
and ``Λ = S f(M) S``. Its eigenvalues mᵢ = σᵢ² are the squared singular values of the
mass-weighted Jacobian ``S J A^(−1/2)`` (σ in kg^-½); on the PUMA, measured:
σ ≈ 0.40 |s_e| kg^-½/m at the elbow lock, σ ≈ 0.84 |s_w| kg^-½ at the wrist lock,
σ_min ≈ 0.055 kg^-½ at the regular pose q = (0, 0.3, −1.2, 0, 0.2, 0).

- ``osc_pinv`` (:class:`PinvOsc`): ``Λ = pinv(J A⁻¹ Jᵀ)`` with numpy's default
  relative cut-off 1e-15 — robosuite's ``opspace_matrices``; Isaac Lab inverts
  outright. No singularity handling.
- ``osc_dls`` (:class:`DampedOsc`): ``Λ = S (M + λ² I)⁻¹ S``, fixed λ.
- ``osc_adaptive_dls`` (:class:`AdaptiveDampedOsc`): the same with λ scheduled on the
  smallest singular value (Chiaverini 1994): ``λ² = λ_max² (1 − (σ_min/σ_ε)²)`` for
  σ_min < σ_ε, else 0 — exact OSC outside the band.
- ``osc_truncated`` (:class:`TruncatedOsc`): ``Λ = S Σ_{σᵢ ≥ σ_t} uᵢuᵢᵀ/σᵢ² S`` —
  task directions whose σ falls below σ_t are dropped.
- ``diffik`` (:class:`DiffIkController`): Drake's DifferentialInverseKinematicsIntegrator
  (a QP: max α with J v = α V, joint position and speed limits) producing joint
  positions from the desired pose, differentiated twice and tracked by Drake's C++
  InverseDynamicsController.

The tuning of each default, and why, is in the class docstrings; ``drake-singular
bench`` measures all of them on every scenario.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem, ValueProducer

from drake_singular.laws.chang_khatib import TickResult, desired_task_acceleration, pose_error
from drake_singular.systems.controller import SingularityController, _TickHolder, effort_limits_of

# -- the math, on numpy arrays ----------------------------------------------------------


def scaling_matrix(characteristic_length: float) -> np.ndarray:
    """S = diag(L, L, L, 1, 1, 1): task rows ``[L ω; v]`` (both m/s) from ``[ω; v]``."""
    return np.diag([characteristic_length] * 3 + [1.0] * 3)


def mobility(J: np.ndarray, A: np.ndarray, S: np.ndarray | None = None) -> np.ndarray:
    """``J A⁻¹ Jᵀ`` (scaled: ``S J A⁻¹ Jᵀ S``), symmetrized — the inverse of Λ."""
    Js = J if S is None else S @ J
    M = Js @ np.linalg.solve(A, Js.T)
    return 0.5 * (M + M.T)


def pinv_lambda(Lambda_inv: np.ndarray, rtol: float = 1e-15) -> np.ndarray:
    """pinv of a symmetric PSD ``J A⁻¹ Jᵀ``: eigenvalues ≤ rtol·max dropped (numpy's
    ``pinv`` default, as robosuite calls it)."""
    w, U = np.linalg.eigh(Lambda_inv)
    keep = w > rtol * max(float(w[-1]), 0.0)
    Uk = U[:, keep]
    return (Uk / w[keep]) @ Uk.T


def damped_lambda(M: np.ndarray, lambda2: float) -> np.ndarray:
    """``(M + λ² I)⁻¹`` by Cholesky (M PSD, λ² > 0)."""
    L = np.linalg.cholesky(M + lambda2 * np.eye(M.shape[0]))
    Linv = np.linalg.solve(L, np.eye(M.shape[0]))
    return Linv.T @ Linv


def chiaverini_damping(sigma_min: float, sigma_eps: float, lambda_max: float) -> float:
    """λ² = λ_max² (1 − (σ_min/σ_ε)²) inside σ_min < σ_ε, else 0 (Chiaverini 1994)."""
    if sigma_min >= sigma_eps:
        return 0.0
    return lambda_max**2 * (1.0 - (sigma_min / sigma_eps) ** 2)


def truncated_lambda(M: np.ndarray, sigma_t: float) -> tuple[np.ndarray, int]:
    """(Σ_{σᵢ ≥ σ_t} uᵢuᵢᵀ/σᵢ², number dropped), σᵢ² the eigenvalues of M."""
    w, U = np.linalg.eigh(M)
    keep = w >= sigma_t**2
    Uk = U[:, keep]
    return (Uk / w[keep]) @ Uk.T, int(np.count_nonzero(~keep))


def osc_torques(A, b, g, J, Jdotv, Fstar, v, Lambda, kd_null) -> np.ndarray:
    """Γ = Jᵀ Λ (F* − J̇v + J A⁻¹ b) + Nᵀ(−k_null A v) + g for a given Λ (N·m).

    ``Nᵀ = I − Jᵀ Λ J A⁻¹`` is the null-space projector of that Λ; with the exact
    ``Λ = (J A⁻¹ Jᵀ)⁻¹`` this is Khatib's Γ = Jᵀ(Λ F* + μ) + Nᵀ Γ₀ + g.
    """
    f = Lambda @ (Fstar - Jdotv + J @ np.linalg.solve(A, b))
    Av = A @ v
    return J.T @ f - kd_null * (Av - J.T @ (Lambda @ (J @ v))) + g


def finish_tick(tau, g, A, v, effort_limits, kd_null, task_error, sings, held=None) -> TickResult:
    """Clips ``tau`` to the limits (never NaN: non-finite → gravity + joint damping) and
    packs the diagnostics of ``sings`` into a TickResult (no strategy: weights 0)."""
    finite = bool(np.all(np.isfinite(tau)))
    if not finite:
        tau = g - kd_null * (A @ v)
    tau_c = np.clip(tau, -effort_limits, effort_limits)
    k = len(sings)
    return TickResult(
        tau=tau_c,
        tau_unclipped=tau,
        clipped=(np.abs(tau) > effort_limits).astype(float),
        task_error=task_error,
        measures=np.array([s.measure for s in sings], dtype=float),
        active=np.array([1.0 if s.active else 0.0 for s in sings]),
        weights=np.zeros(k),
        directions=np.array([s.direction for s in sings], dtype=float).reshape(k, 6),
        held=np.zeros((k, 3)) if held is None else held,
        finite=finite,
    )


def _characteristic_length(plant, frame_E, p_EoEp_E) -> float:
    from drake_singular.singularities.numeric import GenericSingularities

    return float(GenericSingularities(plant, frame_E, p_EoEp_E=p_EoEp_E).characteristic_length)


def _positive(name, value) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number > 0, got {value!r}") from None
    if not (math.isfinite(x) and x > 0):
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return x


# -- operational-space baselines ----------------------------------------------------------


class OpSpaceBaseline(SingularityController):
    """Operational-space control of the full pose with one inverse of ``J A⁻¹ Jᵀ``.

    A SingularityController whose torque law (``_torque_law``) is replaced: same
    ports, input checks, gains (``ControllerGains``: F*, velocity saturation,
    ``kd_null``), clipping and diagnostics; no singularity strategy. Subclasses
    define :meth:`task_inertia`.

    .. pydrake_system::

        name: OpSpaceBaseline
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

    Args:
        plant, frame_E: as SingularityController (the PUMA's diagnostics come from its
            analytic model).
        characteristic_length: L (m) of the scaling ``S = diag(L,L,L,1,1,1)``; default
            the arm's largest lever arm (GenericSingularities).
        **kwargs: the other SingularityController arguments (gains, effort_limits,
            singularities, control_period, on_invalid_input, p_EoEp_E, task_rows —
            only those rows of J, F* and J̇v are controlled).
    """

    kind = "osc"

    def __init__(
        self, plant: MultibodyPlant, frame_E: Frame, *, characteristic_length=None, **kwargs
    ):
        kwargs.pop("postures", None)  # no strategy, no posture
        super().__init__(plant, frame_E, **kwargs)
        rows = kwargs.get("task_rows")
        self._rows = np.array(range(6) if rows is None else [int(r) for r in rows])
        if characteristic_length is None:
            characteristic_length = _characteristic_length(plant, frame_E, self._p)
        self._L = _positive("characteristic_length", characteristic_length)
        self._S = scaling_matrix(self._L)[np.ix_(self._rows, self._rows)]

    def characteristic_length(self) -> float:
        return self._L

    def task_inertia(self, J: np.ndarray, A: np.ndarray) -> np.ndarray:
        """Λ (m×m, kg and kg·m² blocks) used in place of ``(J A⁻¹ Jᵀ)⁻¹``; J holds
        the controlled task rows."""
        raise NotImplementedError

    def _scaled_back(self, Lambda_s: np.ndarray) -> np.ndarray:
        return self._S @ Lambda_s @ self._S

    def _update_held(self, context, discrete_state):
        pass  # no Type 2 strategy: the held directions stay zero, unused

    def _torque_law(self, terms, v, sings, X_d, V_d, A_d, held):
        gains = self._config.gains
        e, Fstar = desired_task_acceleration(terms, X_d, V_d, A_d, gains)
        A, r = terms.A, self._rows
        J = terms.J[r]
        try:
            Lambda = self.task_inertia(J, A)
            tau = osc_torques(
                A, terms.b, terms.g, J, terms.Jdotv[r], Fstar[r], v, Lambda, gains.kd_null
            )
        except np.linalg.LinAlgError:
            tau = np.full(self._n, np.nan)  # finish_tick falls back to gravity + damping
        return finish_tick(tau, terms.g, A, v, self._limits, gains.kd_null, e, sings)


class PinvOsc(OpSpaceBaseline):
    """``osc_pinv``: Λ = pinv(J A⁻¹ Jᵀ), numpy's default cut-off (robosuite practice).

    Not tuned on purpose: this is what the common frameworks ship. Exactly at a
    singularity the eigenvalue that vanishes is round-off (≈ 1e-16 of the largest),
    which the 1e-15 cut-off may or may not drop; just off it, Λ has eigenvalues
    ≈ 1/σ² and the torque saturates.

    Args:
        rtol: relative eigenvalue cut-off of the pseudo-inverse (default 1e-15).
    """

    kind = "osc_pinv"

    def __init__(self, plant, frame_E, *, rtol: float = 1e-15, **kwargs):
        super().__init__(plant, frame_E, **kwargs)
        self._rtol = _positive("rtol", rtol)

    def task_inertia(self, J, A):
        return pinv_lambda(mobility(J, A), self._rtol)


class DampedOsc(OpSpaceBaseline):
    """``osc_dls``: Λ = S (S J A⁻¹ Jᵀ S + λ² I)⁻¹ S with a fixed λ (kg^-½).

    Default λ = 0.05 kg^-½ (λ² = 2.5e-3 /kg, the mobility of a 400 kg effective
    mass). The force in a task direction of mobility σ² is scaled by σ²/(σ² + λ²)
    and the largest force gain is 1/(2λ) at σ = λ, so λ trades accuracy everywhere
    for smoothness at the locks. Measured on the five PUMA scenarios (λ = 0.005, 0.01,
    0.02, 0.05): below 0.05 some scenario leaves a lock violently (λ = 0.02:
    overhead_cross 95 mm error, 4.7 rad/s, torque saturation; wrist_turn 4.9 rad/s),
    at 0.05 none does (≤ 3.3 rad/s, torque steps ≤ 2.3 % of the limit), and
    line_through_wrist still passes (0.5 mm). The price: at the regular pose
    q = (0, 0.3, −1.2, 0, 0.2, 0) (σ_min ≈ 0.055) the weakest direction gets 55 % of
    its force. In kinematic units (M ≈ S J Jᵀ S / I, I ≈ 2 kg·m² the mean of diag A)
    λ ≈ 0.07 m, inside the usual 0.01–0.2 m.

    Args:
        damping: λ in kg^-½ (> 0).
    """

    kind = "osc_dls"
    DEFAULT_DAMPING = 0.05

    def __init__(self, plant, frame_E, *, damping: float = DEFAULT_DAMPING, **kwargs):
        super().__init__(plant, frame_E, **kwargs)
        self._lambda = _positive("damping", damping)

    def damping(self) -> float:
        return self._lambda

    def task_inertia(self, J, A):
        return self._scaled_back(damped_lambda(mobility(J, A, self._S), self._lambda**2))


class AdaptiveDampedOsc(OpSpaceBaseline):
    """``osc_adaptive_dls``: damping scheduled on σ_min (Chiaverini 1994).

    ``λ² = λ_max² (1 − (σ_min/σ_ε)²)`` when the smallest singular value σ_min of the
    scaled, mass-weighted Jacobian is below σ_ε; exact OSC (λ = 0) outside.

    Defaults σ_ε = 0.08 kg^-½, λ_max = 0.04 kg^-½ (σ_ε = 2 λ_max, so the damped gain
    σ/(σ² + λ²) stays monotone across the band). σ_ε = 0.08 starts the damping at
    |s_e| ≈ 0.2 m (elbow) or |q5| ≈ 5.5° (wrist). Measured (σ_ε, λ_max) = (0.02, 0.01),
    (0.04, 0.02), (0.08, 0.04): the two smaller leave the overhead lock violently
    (83–95 mm error, ≈ 5–8.6 rad/s, torque saturation), (0.08, 0.04) does not
    (≤ 3.8 rad/s, steps ≤ 3 %) and is exact where σ_min > 0.08 (line_through_wrist:
    0.13 mm).

    Args:
        sigma_threshold: σ_ε (kg^-½) below which damping starts.
        max_damping: λ_max (kg^-½) reached at σ_min = 0.
    """

    kind = "osc_adaptive_dls"
    DEFAULT_SIGMA_THRESHOLD = 0.08
    DEFAULT_MAX_DAMPING = 0.04

    def __init__(
        self,
        plant,
        frame_E,
        *,
        sigma_threshold: float = DEFAULT_SIGMA_THRESHOLD,
        max_damping: float = DEFAULT_MAX_DAMPING,
        **kwargs,
    ):
        super().__init__(plant, frame_E, **kwargs)
        self._sigma_eps = _positive("sigma_threshold", sigma_threshold)
        self._lambda_max = _positive("max_damping", max_damping)

    def damping_squared(self, J, A) -> float:
        """λ² (1/kg) at this configuration."""
        w = np.linalg.eigvalsh(mobility(J, A, self._S))
        sigma_min = math.sqrt(max(float(w[0]), 0.0))
        return chiaverini_damping(sigma_min, self._sigma_eps, self._lambda_max)

    def task_inertia(self, J, A):
        M = mobility(J, A, self._S)
        w = np.linalg.eigvalsh(M)
        lam2 = chiaverini_damping(
            math.sqrt(max(float(w[0]), 0.0)), self._sigma_eps, self._lambda_max
        )
        return self._scaled_back(damped_lambda(M, lam2))


class TruncatedOsc(OpSpaceBaseline):
    """``osc_truncated``: directions of the scaled mobility with σ < σ_t are dropped.

    Default σ_t = 0.03 kg^-½ (|s_e| ≈ 0.075 m at the elbow, |q5| ≈ 2° at the wrist).
    While a direction is kept its force gain is up to 1/σ_t² ≈ 1100 kg; when it
    crosses σ_t the torque jumps (that is the method). Measured σ_t = 0.003, 0.01,
    0.03, 0.05: at 0.003 and 0.01 wrist_turn reaches 11–13 rad/s with full-range
    torque steps; 0.03 keeps joint speeds ≤ 2.3 rad/s (one 117 % step there) and
    line_through_wrist passes; 0.05 is smoother on wrist_turn but drops more of the
    task (elbow_enter, wrist_turn end farther from the goal).

    Args:
        sigma_threshold: σ_t (kg^-½).
    """

    kind = "osc_truncated"
    DEFAULT_SIGMA_THRESHOLD = 0.03

    def __init__(
        self, plant, frame_E, *, sigma_threshold: float = DEFAULT_SIGMA_THRESHOLD, **kwargs
    ):
        super().__init__(plant, frame_E, **kwargs)
        self._sigma_t = _positive("sigma_threshold", sigma_threshold)

    def task_inertia(self, J, A):
        Lambda_s, _ = truncated_lambda(mobility(J, A, self._S), self._sigma_t)
        return self._scaled_back(Lambda_s)


# -- Drake's differential IK + inverse dynamics ----------------------------------------------


class _DiffIkOutputs(LeafSystem):
    """Clips the inverse-dynamics torque and computes the diagnostics of the diffik diagram.

    .. pydrake_system::

        name: _DiffIkOutputs
        input_ports:
        - estimated_state
        - X_WE_desired
        - V_WE_desired
        - A_WE_desired
        - raw_actuation
        output_ports:
        - actuation
        - singularity_measures
        - singularity_active
        - singular_directions
        - task_error
        - actuation_clipped
        - input_fault
    """

    def __init__(self, plant, frame_E, model, limits, on_invalid_input, kd_null):
        super().__init__()
        self._plant, self._frame_E, self._model = plant, frame_E, model
        self._limits = limits
        self._on_invalid = on_invalid_input
        self._kd_null = kd_null
        self._nq, self._n = plant.num_positions(), plant.num_velocities()
        self._B = plant.MakeActuationMatrix()
        nu = self._B.shape[1]
        k = len(model.names)
        self._state = self.DeclareVectorInputPort("estimated_state", self._nq + self._n)
        self._X = self.DeclareAbstractInputPort(
            "X_WE_desired", AbstractValue.Make(RigidTransform())
        )
        self._V = self.DeclareVectorInputPort("V_WE_desired", 6)
        self._A = self.DeclareVectorInputPort("A_WE_desired", 6)
        self._raw = self.DeclareVectorInputPort("raw_actuation", nu)
        self._tick = self.DeclareCacheEntry(
            "diffik outputs",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(_TickHolder(plant.CreateDefaultContext())),
                calc=self._calc,
            ),
            {p.ticket() for p in (self._state, self._X, self._V, self._A, self._raw)},
        )
        deps = {self._tick.ticket()}

        def out(name, size, fn):
            self.DeclareVectorOutputPort(
                name,
                size,
                lambda c, o: o.SetFromVector(fn(self._tick.Eval(c).result)),
                prerequisites_of_calc=deps,
            )

        out("actuation", nu, lambda r: self._B.T @ r.tau)
        out("singularity_measures", k, lambda r: r.measures)
        out("singularity_active", k, lambda r: r.active)
        out("singular_directions", 6 * k, lambda r: r.directions.reshape(-1))
        out("task_error", 6, lambda r: r.task_error)
        out("actuation_clipped", nu, lambda r: self._B.T @ r.clipped)
        out("input_fault", 1, lambda r: np.array([1.0 if r.fault else 0.0]))

    def _calc(self, context, value):
        holder = value.get_mutable_value()
        plant, pc = self._plant, holder.plant_context
        x = np.asarray(self._state.Eval(context))
        X_d = self._X.Eval(context)
        bad = [
            name
            for name, val in (
                ("estimated_state", x),
                ("V_WE_desired", self._V.Eval(context)),
                ("A_WE_desired", self._A.Eval(context)),
                ("X_WE_desired", X_d.GetAsMatrix4()),
            )
            if not np.all(np.isfinite(val))
        ]
        if bad and self._on_invalid == "raise":
            raise ValueError(f"input port {bad[0]!r} has non-finite values")
        plant.SetPositionsAndVelocities(pc, np.where(np.isfinite(x), x, 0.0))
        v = plant.GetVelocities(pc)
        g = -plant.CalcGravityGeneralizedForces(pc)
        sings = self._model.analyze(plant, pc, v)
        X = plant.CalcRelativeTransform(pc, plant.world_frame(), self._frame_E)
        if bad:
            A = plant.CalcMassMatrix(pc)
            tau = g - self._kd_null * (A @ v)
            e = np.zeros(6)
        else:
            A = None
            tau = self._B @ np.asarray(self._raw.Eval(context))
            e = pose_error(X_d, X)
        if not np.all(np.isfinite(tau)) and A is None:
            A = plant.CalcMassMatrix(pc)
        r = finish_tick(tau, g, A, v, self._limits, self._kd_null, e, sings)
        r.fault = bool(bad)
        holder.result = r


class DiffIkController(Diagram):
    """``diffik``: Drake's DifferentialInverseKinematicsIntegrator + InverseDynamicsController.

    The integrator solves, every ``time_step``, Drake's differential-IK QP (maximize
    the scaling α ∈ [0, 1] of the twist that closes the pose error of its internal
    joint command in one step, subject to joint position limits and joint speed
    limits) and integrates the joint command q_c. Discrete derivatives give v_c and
    v̇_c; Drake's C++ InverseDynamicsController tracks them:
    τ = M (v̇_c + k_p (q_c − q) + k_d (v_c − v)) + C v − τ_g. The torque is clipped,
    and diagnostics computed, by a small Python system.

    Tuning: k_p = 400 1/s², k_d = 40 1/s (the 20 rad/s critically damped bandwidth of
    our task gains), k_i = 0, no reference acceleration (the second difference of
    the command spikes whenever the QP's solution jumps, measured: full-range torque
    steps); joint speed limits ±``max_joint_speed`` = 1.5 rad/s (the PUMA model has
    none; 1.5× the fastest joint speed our controller needs on these scenarios,
    0.98 rad/s; with the scenarios' 3 rad/s bound the command chatters at the wrist
    lock, 96 % of wrist_turn's ticks saturated) and the model's position limits. The
    integrator starts from the measured state (its ``robot_state`` input) and then
    runs open loop on its own command (Drake's default; closing it on the measured q
    oscillates, drake#9773). Near a singularity α → 0 when the command has a
    component along a lost direction: the command stalls (method.md).

    .. pydrake_system::

        name: DiffIkController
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

    ``V_WE_desired`` and ``A_WE_desired`` are only checked (the integrator works from
    poses).

    Args:
        plant: finalized control plant; frame_E: the operational frame (its origin
            is the operational point).
        time_step: period of the integrator and the derivatives (s).
        kp, kd: joint-space gains (1/s², 1/s), scalars or n-vectors.
        max_joint_speed: |v_c| bound of the QP (rad/s).
        singularities: SingularityModel for the diagnostics (default as ours).
        effort_limits: |τ| limits in generalized-velocity order.
        kd_null: joint damping (1/s) of the fallback torque on bad input.
        on_invalid_input: ``"raise"`` or ``"hold"`` as SingularityController.
    """

    kind = "diffik"

    def __init__(
        self,
        plant: MultibodyPlant,
        frame_E: Frame,
        *,
        time_step: float = 1e-3,
        kp=400.0,
        kd=40.0,
        max_joint_speed: float = 1.5,
        singularities=None,
        reference_acceleration: bool = False,
        effort_limits=None,
        kd_null: float = 20.0,
        on_invalid_input: str = "raise",
    ):
        from pydrake.multibody.inverse_kinematics import (
            DifferentialInverseKinematicsIntegrator,
            DifferentialInverseKinematicsParameters,
        )
        from pydrake.systems.controllers import InverseDynamicsController
        from pydrake.systems.primitives import DiscreteDerivative, Multiplexer

        super().__init__()
        if not isinstance(plant, MultibodyPlant) or not plant.is_finalized():
            raise ValueError("plant must be a finalized MultibodyPlant")
        if not isinstance(frame_E, Frame):
            raise ValueError(f"frame_E must be a Frame, got {type(frame_E).__name__}")
        try:
            same = plant.get_frame(frame_E.index()).name() == frame_E.name()
        except Exception:
            same = False
        if not same:
            raise ValueError(f"frame_E {frame_E.name()!r} is not a frame of this plant")
        if on_invalid_input not in ("raise", "hold"):
            raise ValueError(
                f"on_invalid_input must be 'raise' or 'hold', got {on_invalid_input!r}"
            )
        dt = _positive("time_step", time_step)
        vmax = _positive("max_joint_speed", max_joint_speed)
        nq, n = plant.num_positions(), plant.num_velocities()
        if nq != n:
            raise ValueError("DiffIkController needs q̇ = v (revolute/prismatic joints)")
        kp = np.broadcast_to(np.asarray(kp, float), (n,)).copy()
        kd = np.broadcast_to(np.asarray(kd, float), (n,)).copy()
        if not (np.all(kp > 0) and np.all(kd > 0)):
            raise ValueError(f"kp and kd must be > 0, got {kp}, {kd}")
        if singularities is None:
            from drake_singular.robots import is_puma560
            from drake_singular.singularities import Puma560Singularities

            if is_puma560(plant):
                singularities = Puma560Singularities(plant)
            else:
                from drake_singular.singularities.numeric import GenericSingularities

                singularities = GenericSingularities(plant, frame_E)
        limits = (
            effort_limits_of(plant) if effort_limits is None else np.asarray(effort_limits, float)
        )
        if limits.shape != (n,) or not np.all(limits > 0):
            raise ValueError(f"effort_limits must be {n} values > 0 (N·m), got {effort_limits!r}")
        self._plant, self._model, self._limits = plant, singularities, limits

        params = DifferentialInverseKinematicsParameters(num_positions=nq, num_velocities=n)
        params.set_time_step(dt)
        params.set_joint_velocity_limits((-np.full(n, vmax), np.full(n, vmax)))
        lo, hi = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
        if np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)):
            params.set_joint_position_limits((lo, hi))

        builder = DiagramBuilder()
        ik = builder.AddSystem(
            DifferentialInverseKinematicsIntegrator(
                robot=plant,
                frame_E=frame_E,
                time_step=dt,
                parameters=params,
                log_only_when_result_state_changes=True,
            )
        )
        ik.set_name("diff_ik_integrator")
        vel = builder.AddSystem(
            DiscreteDerivative(num_inputs=nq, time_step=dt, suppress_initial_transient=True)
        )
        vel.set_name("command_velocity")
        mux = builder.AddSystem(Multiplexer([nq, n]))
        mux.set_name("desired_state")
        idc = builder.AddSystem(
            InverseDynamicsController(
                robot=plant,
                kp=kp,
                ki=np.zeros(n),
                kd=kd,
                has_reference_acceleration=reference_acceleration,
            )
        )
        idc.set_name("inverse_dynamics_controller")
        if reference_acceleration:
            acc = builder.AddSystem(
                DiscreteDerivative(num_inputs=n, time_step=dt, suppress_initial_transient=True)
            )
            acc.set_name("command_acceleration")
            builder.Connect(vel.get_output_port(), acc.get_input_port())
            builder.Connect(acc.get_output_port(), idc.GetInputPort("desired_acceleration"))
        outputs = builder.AddSystem(
            _DiffIkOutputs(plant, frame_E, singularities, limits, on_invalid_input, kd_null)
        )
        outputs.set_name("clip_and_diagnostics")

        builder.Connect(ik.GetOutputPort("joint_positions"), vel.get_input_port())
        builder.Connect(ik.GetOutputPort("joint_positions"), mux.get_input_port(0))
        builder.Connect(vel.get_output_port(), mux.get_input_port(1))
        builder.Connect(mux.get_output_port(0), idc.GetInputPort("desired_state"))
        builder.Connect(idc.GetOutputPort("actuation"), outputs.GetInputPort("raw_actuation"))

        builder.ExportInput(idc.GetInputPort("estimated_state"), "estimated_state")
        builder.ConnectInput("estimated_state", ik.GetInputPort("robot_state"))
        builder.ConnectInput("estimated_state", outputs.GetInputPort("estimated_state"))
        builder.ExportInput(ik.GetInputPort("X_AE_desired"), "X_WE_desired")
        builder.ConnectInput("X_WE_desired", outputs.GetInputPort("X_WE_desired"))
        builder.ExportInput(outputs.GetInputPort("V_WE_desired"), "V_WE_desired")
        builder.ExportInput(outputs.GetInputPort("A_WE_desired"), "A_WE_desired")
        for name in (
            "actuation",
            "singularity_measures",
            "singularity_active",
            "singular_directions",
            "task_error",
            "actuation_clipped",
            "input_fault",
        ):
            builder.ExportOutput(outputs.GetOutputPort(name), name)
        builder.BuildInto(self)

    def singularity_names(self) -> tuple:
        return tuple(self._model.names)

    def singularity_model(self):
        return self._model

    def effort_limits(self) -> np.ndarray:
        return self._limits.copy()

    def epsilons(self) -> np.ndarray:
        return np.array([self._model.epsilons[n] for n in self._model.names])
