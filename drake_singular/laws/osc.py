"""Operational-space baselines as torque laws (method.md, "Baselines").

They differ from the Chang–Khatib law *only* in how they invert the task-space
mobility ``Λ⁻¹ = J A⁻¹ Jᵀ``; F* (gains, velocity saturation), μ, gravity
compensation and the null-space joint damping are the same::

    Γ = Jᵀ Λ (F* − J̇v + J A⁻¹ b) + Nᵀ (−k_null A v) + g,   Nᵀ = I − Jᵀ Λ J A⁻¹

(``Jᵀ Λ J A⁻¹ b − Jᵀ Λ J̇v = Jᵀ μ``; for the non-redundant PUMA away from
singularities Nᵀ = 0, and the torque is plain OSC ``Jᵀ(Λ F* + μ) + g``.) No singularity
strategy: the held directions are unused (zeros) and the strategy weights are 0.

Mixed units. ``J A⁻¹ Jᵀ`` has rotational rows in 1/(kg·m²), translational rows in
1/kg. Damping and thresholds act on the *scaled* mobility ``M = S J A⁻¹ Jᵀ S`` with
``S = diag(L, L, L, 1, 1, 1)`` (rows ``[L ω; v]``, both m/s) and ``L`` the arm's
characteristic length (its largest lever arm, see
:class:`~drake_singular.singularities.numeric.GenericSingularities`); M is in 1/kg and
``Λ = S f(M) S``. Its eigenvalues mᵢ = σᵢ² are the squared singular values of the
mass-weighted Jacobian ``S J A^(−1/2)`` (σ in kg^-½).

- :class:`PinvOscLaw`: ``Λ = pinv(J A⁻¹ Jᵀ)`` with numpy's default relative cut-off
  1e-15 (robosuite's ``opspace_matrices``). No singularity handling.
- :class:`DampedOscLaw`: ``Λ = S (M + λ² I)⁻¹ S``, fixed λ.
- :class:`AdaptiveDampedOscLaw`: the same with λ scheduled on the smallest singular
  value (Chiaverini 1994): ``λ² = λ_max² (1 − (σ_min/σ_ε)²)`` for σ_min < σ_ε, else 0.
- :class:`TruncatedOscLaw`: ``Λ = S Σ_{σᵢ ≥ σ_t} uᵢuᵢᵀ/σᵢ² S``.

The measurements behind each default are in BUILD_NOTES.md.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from drake_singular.laws.base import (
    DesiredMotion,
    LawSetup,
    TickResult,
    TorqueLaw,
    check_positive,
    finish_tick,
)
from drake_singular.laws.tracking import ControllerGains, checked_gains, desired_task_acceleration
from drake_singular.opspace import OpSpaceTerms, psd_pinv, spd_inverse

if TYPE_CHECKING:
    from drake_singular.singularities import Singularity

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
    return psd_pinv(Lambda_inv, rtol=rtol)[0]


def damped_lambda(M: np.ndarray, lambda2: float) -> np.ndarray:
    """``(M + λ² I)⁻¹`` by Cholesky (M PSD, λ² > 0; units of 1/M)."""
    return spd_inverse(M + lambda2 * np.eye(M.shape[0]))


def chiaverini_damping(sigma_min: float, sigma_eps: float, lambda_max: float) -> float:
    """λ² = λ_max² (1 − (σ_min/σ_ε)²) inside σ_min < σ_ε, else 0 (Chiaverini 1994)."""
    if sigma_min >= sigma_eps:
        return 0.0
    return lambda_max**2 * (1.0 - (sigma_min / sigma_eps) ** 2)


def truncated_lambda(M: np.ndarray, sigma_t: float) -> tuple[np.ndarray, int]:
    """(Σ_{σᵢ ≥ σ_t} uᵢuᵢᵀ/σᵢ², number dropped), σᵢ² the eigenvalues of M."""
    return psd_pinv(M, atol=sigma_t**2, keep_equal=True)


def osc_torques_with_lambda(
    A: np.ndarray,
    b: np.ndarray,
    g: np.ndarray,
    J: np.ndarray,
    Jdotv: np.ndarray,
    Fstar: np.ndarray,
    v: np.ndarray,
    Lambda: np.ndarray,
    kd_null: float,
) -> np.ndarray:
    """Γ = Jᵀ Λ (F* − J̇v + J A⁻¹ b) + Nᵀ(−k_null A v) + g for a given Λ (N·m).

    ``Nᵀ = I − Jᵀ Λ J A⁻¹`` is the null-space projector of that Λ; with the exact
    ``Λ = (J A⁻¹ Jᵀ)⁻¹`` this is Khatib's Γ = Jᵀ(Λ F* + μ) + Nᵀ Γ₀ + g.
    """
    f = Lambda @ (Fstar - Jdotv + J @ np.linalg.solve(A, b))
    Av = A @ v
    return J.T @ f - kd_null * (Av - J.T @ (Lambda @ (J @ v))) + g


def default_characteristic_length(plant: Any, frame_E: Any, p_EoEp_E: Any) -> float:
    """L (m): the arm's largest lever arm to Ep, as the numeric model infers it."""
    from drake_singular.singularities.numeric import GenericSingularities

    return float(GenericSingularities(plant, frame_E, p_EoEp_E=p_EoEp_E).characteristic_length)


# -- the laws ---------------------------------------------------------------------------


class OscLaw(TorqueLaw):
    """Operational-space control of the task rows with one inverse of ``J A⁻¹ Jᵀ``.

    Subclasses define :meth:`task_inertia`.

    Args:
        effort_limits: |τ| limits (N·m) in generalized-velocity order.
        characteristic_length: L (m) of the scaling ``S = diag(L,L,L,1,1,1)``.
        gains: ControllerGains (F*, velocity saturation, ``kd_null``); defaults if None.
        task_rows: the controlled rows of ``[ω; v]`` (default all six): only those rows
            of J, F* and J̇v are controlled.
    """

    def __init__(
        self,
        *,
        effort_limits: np.ndarray,
        characteristic_length: float,
        gains: ControllerGains | None = None,
        task_rows: Sequence[int] | None = None,
    ):
        self.gains = checked_gains(gains)
        self.kd_null = self.gains.kd_null
        self.effort_limits = np.asarray(effort_limits, dtype=float)
        self._rows = np.array(range(6) if task_rows is None else [int(r) for r in task_rows])
        self.characteristic_length = check_positive("characteristic_length", characteristic_length)
        self._S = scaling_matrix(self.characteristic_length)[np.ix_(self._rows, self._rows)]

    @classmethod
    def from_setup(
        cls, setup: LawSetup, *, characteristic_length: float | None = None, **params: Any
    ) -> OscLaw:
        """The law for a controller's setup; L defaults to the arm's largest lever arm."""
        if characteristic_length is None:
            characteristic_length = default_characteristic_length(
                setup.plant, setup.frame_E, setup.p_EoEp_E
            )
        return cls(
            effort_limits=setup.effort_limits,
            characteristic_length=characteristic_length,
            gains=setup.gains,
            task_rows=setup.task_rows,
            **params,
        )

    @classmethod
    def factory(cls, **params: Any) -> Callable[[LawSetup], OscLaw]:
        """``setup -> law``: :meth:`from_setup` with these parameters, for a controller's
        ``law`` argument."""
        return functools.partial(cls.from_setup, **params)

    def task_inertia(self, J: np.ndarray, A: np.ndarray) -> np.ndarray:
        """Λ (m×m, kg and kg·m² blocks) used in place of ``(J A⁻¹ Jᵀ)⁻¹``; J holds
        the controlled task rows."""
        raise NotImplementedError

    def _scaled_back(self, Lambda_s: np.ndarray) -> np.ndarray:
        return self._S @ Lambda_s @ self._S

    def compute(
        self,
        terms: OpSpaceTerms,
        v: np.ndarray,
        singularities: Sequence[Singularity],
        desired: DesiredMotion,
        held: np.ndarray,
    ) -> TickResult:
        gains = self.gains
        e, Fstar = desired_task_acceleration(terms, desired.X, desired.V, desired.A, gains)
        A, r = terms.A, self._rows
        J = terms.J[r]
        try:
            Lambda = self.task_inertia(J, A)
            tau = osc_torques_with_lambda(
                A, terms.b, terms.g, J, terms.Jdotv[r], Fstar[r], v, Lambda, gains.kd_null
            )
        except np.linalg.LinAlgError:
            tau = np.full(v.shape[0], np.nan)  # finish_tick falls back to gravity + damping
        return finish_tick(tau, terms.g, A, v, self.effort_limits, gains.kd_null, e, singularities)


class PinvOscLaw(OscLaw):
    """``osc_pinv``: Λ = pinv(J A⁻¹ Jᵀ), numpy's default cut-off (robosuite practice).

    Not tuned on purpose: this is what the common frameworks ship.

    Args:
        rtol: relative eigenvalue cut-off of the pseudo-inverse (default 1e-15).
        (others as OscLaw)
    """

    DEFAULT_RTOL = 1e-15

    def __init__(self, *, rtol: float = DEFAULT_RTOL, **kwargs: Any):
        super().__init__(**kwargs)
        self.rtol = check_positive("rtol", rtol)

    def task_inertia(self, J: np.ndarray, A: np.ndarray) -> np.ndarray:
        return pinv_lambda(mobility(J, A), self.rtol)


class DampedOscLaw(OscLaw):
    """``osc_dls``: Λ = S (S J A⁻¹ Jᵀ S + λ² I)⁻¹ S with a fixed λ (kg^-½).

    The force in a task direction of mobility σ² is scaled by σ²/(σ² + λ²) and the
    largest force gain is 1/(2λ) at σ = λ, so λ trades accuracy everywhere for
    smoothness at the locks. Default λ = 0.05 kg^-½ (λ² = 2.5e-3 /kg, the mobility of
    a 400 kg effective mass): the smallest of the values measured that leaves no
    PUMA scenario's lock violently.

    Args:
        damping: λ in kg^-½ (> 0).
        (others as OscLaw)
    """

    DEFAULT_DAMPING = 0.05

    def __init__(self, *, damping: float = DEFAULT_DAMPING, **kwargs: Any):
        super().__init__(**kwargs)
        self.damping = check_positive("damping", damping)

    def task_inertia(self, J: np.ndarray, A: np.ndarray) -> np.ndarray:
        return self._scaled_back(damped_lambda(mobility(J, A, self._S), self.damping**2))


class AdaptiveDampedOscLaw(OscLaw):
    """``osc_adaptive_dls``: damping scheduled on σ_min (Chiaverini 1994).

    ``λ² = λ_max² (1 − (σ_min/σ_ε)²)`` when the smallest singular value σ_min of the
    scaled, mass-weighted Jacobian is below σ_ε; exact OSC (λ = 0) outside. Defaults
    σ_ε = 0.08 kg^-½, λ_max = 0.04 kg^-½ (σ_ε = 2 λ_max, so the damped gain
    σ/(σ² + λ²) stays monotone across the band).

    Args:
        sigma_threshold: σ_ε (kg^-½) below which damping starts.
        max_damping: λ_max (kg^-½) reached at σ_min = 0.
        (others as OscLaw)
    """

    DEFAULT_SIGMA_THRESHOLD = 0.08
    DEFAULT_MAX_DAMPING = 0.04

    def __init__(
        self,
        *,
        sigma_threshold: float = DEFAULT_SIGMA_THRESHOLD,
        max_damping: float = DEFAULT_MAX_DAMPING,
        **kwargs: Any,
    ):
        super().__init__(**kwargs)
        self.sigma_threshold = check_positive("sigma_threshold", sigma_threshold)
        self.max_damping = check_positive("max_damping", max_damping)

    def _damping_squared(self, M: np.ndarray) -> float:
        w = np.linalg.eigvalsh(M)
        sigma_min = math.sqrt(max(float(w[0]), 0.0))
        return chiaverini_damping(sigma_min, self.sigma_threshold, self.max_damping)

    def damping_squared(self, J: np.ndarray, A: np.ndarray) -> float:
        """λ² (1/kg) at this configuration (J: the controlled task rows)."""
        return self._damping_squared(mobility(J, A, self._S))

    def task_inertia(self, J: np.ndarray, A: np.ndarray) -> np.ndarray:
        M = mobility(J, A, self._S)
        return self._scaled_back(damped_lambda(M, self._damping_squared(M)))


class TruncatedOscLaw(OscLaw):
    """``osc_truncated``: directions of the scaled mobility with σ < σ_t are dropped.

    While a direction is kept its force gain is up to 1/σ_t²; when it crosses σ_t the
    torque jumps (that is the method). Default σ_t = 0.03 kg^-½.

    Args:
        sigma_threshold: σ_t (kg^-½).
        (others as OscLaw)
    """

    DEFAULT_SIGMA_THRESHOLD = 0.03

    def __init__(self, *, sigma_threshold: float = DEFAULT_SIGMA_THRESHOLD, **kwargs: Any):
        super().__init__(**kwargs)
        self.sigma_threshold = check_positive("sigma_threshold", sigma_threshold)

    def task_inertia(self, J: np.ndarray, A: np.ndarray) -> np.ndarray:
        Lambda_s, _ = truncated_lambda(mobility(J, A, self._S), self.sigma_threshold)
        return self._scaled_back(Lambda_s)
