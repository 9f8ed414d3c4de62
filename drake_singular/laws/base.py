"""The torque-law interface: what one control tick takes and returns.

A torque law maps the plant terms at the measured state, the model's singularities
and the desired motion to joint torques. :class:`TorqueLaw` is the one-method ABC
the controller LeafSystem (:class:`~drake_singular.systems.controller.SingularityController`)
calls each tick; the Chang–Khatib strategy and the operational-space baselines are
implementations. What every law shares is here, once:

- clipping to the effort limits, with the clipped joints reported;
- never emitting NaN: a non-finite torque is replaced by gravity compensation plus
  joint damping, ``Γ = g − k_null A v`` (:func:`fallback_torque`);
- the result of a tick whose inputs were invalid (``on_invalid_input="hold"``).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from drake_singular.errors import ConfigurationError

if TYPE_CHECKING:
    from drake_singular.opspace import OpSpaceTerms
    from drake_singular.singularities import Singularity


class DesiredMotion(NamedTuple):
    """The desired motion of the operational point Ep, in W.

    Attributes:
        X: pose (RigidTransform).
        V: spatial velocity ``[ω; v]`` (rad/s, m/s), 6.
        A: spatial acceleration ``[α; a]`` (rad/s², m/s²), 6.
        q_nominal: the nominal posture (rad, n) of a law's posture level, or None.
    """

    X: Any
    V: np.ndarray
    A: np.ndarray
    q_nominal: np.ndarray | None = None


@dataclass
class TickResult:
    """What one control tick computed (all in SI units, W frame)."""

    tau: np.ndarray  # generalized forces after clipping (n)
    tau_unclipped: np.ndarray
    clipped: np.ndarray  # 0/1 per joint
    task_error: np.ndarray  # [rotation vector; position] (6)
    measures: np.ndarray
    active: np.ndarray
    weights: np.ndarray
    directions: np.ndarray  # k×6
    held: np.ndarray  # k×3: Type 2 directions to hold, a mapped Type 1's target filter
    finite: bool = True
    fault: bool = False  # set by the controller when a bad input was replaced
    sides: np.ndarray | None = None  # k×n remembered sides of unsigned measures, or None


class LawSetup(NamedTuple):
    """What the controller validated and resolved, for a law factory to build a law from.

    A controller's ``law`` argument may be a callable ``LawSetup -> TorqueLaw`` (e.g.
    :meth:`~drake_singular.laws.chang_khatib.ChangKhatibLaw.from_setup`): it is called
    after every controller argument has been checked.

    Attributes:
        plant: the controller's finalized MultibodyPlant.
        frame_E: the operational frame, a frame of ``plant``.
        p_EoEp_E: the operational point Ep in E (m), 3.
        singularities: the SingularityModel.
        gains: validated ControllerGains.
        postures: name → ±1 (validated against the model's names).
        control_period: period of the held-direction update (s).
        task_rows: the controlled rows of ``[ω; v]``.
        effort_limits: |τ| limits (N·m) in generalized-velocity order, n.
        joint_limits, velocity_limits, posture: the joint-space levels of the Chang–Khatib
            law (:mod:`drake_singular.laws.joint_space`), resolved; None where off.
    """

    plant: Any
    frame_E: Any
    p_EoEp_E: np.ndarray
    singularities: Any
    gains: Any
    postures: dict
    control_period: float
    task_rows: tuple[int, ...]
    effort_limits: np.ndarray
    joint_limits: Any = None
    velocity_limits: Any = None
    posture: Any = None

    @property
    def excluded_rows(self) -> tuple[int, ...]:
        """The rows of ``[ω; v]`` not in ``task_rows``."""
        return tuple(r for r in range(6) if r not in self.task_rows)


def check_positive(name: str, value: object) -> float:
    """``value`` as a float if it is a finite number > 0; else ConfigurationError naming it."""
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ConfigurationError(f"{name} must be a number > 0, got {value!r}") from None
    if not (math.isfinite(x) and x > 0):
        raise ConfigurationError(f"{name} must be finite and > 0, got {value!r}")
    return x


def fallback_torque(g: np.ndarray, A: np.ndarray, v: np.ndarray, kd_null: float) -> np.ndarray:
    """Gravity compensation plus joint damping, ``Γ = g − k_null A v`` (N·m; k_null in 1/s).

    What a law emits when its own torque is not finite, and the controller when an
    input is invalid in ``"hold"`` mode.
    """
    return g - kd_null * (A @ v)


def finish_tick(
    tau: np.ndarray,
    g: np.ndarray,
    A: np.ndarray | None,
    v: np.ndarray,
    effort_limits: np.ndarray,
    kd_null: float,
    task_error: np.ndarray,
    sings: Sequence[Singularity],
    *,
    weights: np.ndarray | None = None,
    held: np.ndarray | None = None,
    sides: np.ndarray | None = None,
) -> TickResult:
    """The TickResult of a torque ``tau`` (gravity included, N·m): never NaN, clipped.

    A non-finite ``tau`` is replaced by :func:`fallback_torque` (``finite`` False; ``A``
    may be None only when ``tau`` is finite); the result is clipped to
    ±``effort_limits`` and ``clipped`` marks the joints where it was. The diagnostics
    of ``sings`` are packed in model order; ``weights`` (strategy weights) and ``held``
    (k×3 held Type 2 directions) default to zeros.
    """
    finite = bool(np.isfinite(tau).all())
    if not finite:
        assert A is not None, "a non-finite torque needs A for the fallback"
        tau = fallback_torque(g, A, v, kd_null)
    tau_c = np.clip(tau, -effort_limits, effort_limits)
    k = len(sings)
    return TickResult(
        tau=tau_c,
        tau_unclipped=tau,
        clipped=(np.abs(tau) > effort_limits).astype(float),
        task_error=task_error,
        measures=np.array([s.measure for s in sings], dtype=float).reshape(k),
        active=np.array([1.0 if s.active else 0.0 for s in sings]).reshape(k),
        weights=np.zeros(k) if weights is None else weights,
        directions=np.array([s.direction for s in sings], dtype=float).reshape(k, 6),
        held=np.zeros((k, 3)) if held is None else held,
        finite=finite,
        sides=sides,
    )


def hold_result(
    g: np.ndarray,
    A: np.ndarray,
    v: np.ndarray,
    effort_limits: np.ndarray,
    kd_null: float,
    held: np.ndarray,
) -> TickResult:
    """The result of a tick whose inputs were invalid (``on_invalid_input="hold"``):
    :func:`fallback_torque`, clipped; zero diagnostics, ``held`` kept, ``fault`` set."""
    tau = fallback_torque(g, A, v, kd_null)
    k = held.shape[0]
    return TickResult(
        tau=np.clip(tau, -effort_limits, effort_limits),
        tau_unclipped=tau,
        clipped=(np.abs(tau) > effort_limits).astype(float),
        task_error=np.zeros(6),
        measures=np.zeros(k),
        active=np.zeros(k),
        weights=np.zeros(k),
        directions=np.zeros((k, 6)),
        held=held.copy(),
        fault=True,
    )


class TorqueLaw(ABC):
    """One control tick: plant terms, singularities and desired motion → torques.

    Implementations set ``effort_limits`` (|τ| limits, N·m, generalized-velocity
    order) and ``kd_null`` (joint damping of the fallback torque, 1/s), and return
    their TickResult through :func:`finish_tick` so that clipping and the NaN
    fallback are the same for every law.

    Attributes:
        uses_held: whether the law reads and updates the held Type 2 directions (the
            controller's periodic discrete update); False: they stay zero.
        uses_nominal_posture: whether the law reads ``DesiredMotion.q_nominal`` (the
            controller then declares a ``nominal_posture`` input port).
        uses_sides: whether ``compute`` takes and returns ``sides`` (k×n, the remembered
            sides of unsigned measures; the controller keeps them as discrete state and
            calls ``sides_without_torques`` when it can skip the tick).
    """

    effort_limits: np.ndarray
    kd_null: float
    uses_held: bool = False
    uses_nominal_posture: bool = False
    uses_sides: bool = False

    @abstractmethod
    def compute(
        self,
        terms: OpSpaceTerms,
        v: np.ndarray,
        singularities: Sequence[Singularity],
        desired: DesiredMotion,
        held: np.ndarray,
    ) -> TickResult:
        """The torques of one tick.

        Args:
            terms: plant terms at the measured state (opspace.OpSpaceTerms).
            v: generalized velocities (rad/s), n.
            singularities: the model's singularities at this state, in model order.
            desired: desired pose, twist and acceleration of Ep, in W.
            held: k×3 held Type 2 directions (zeros where none is held yet).
        """

    def sides_without_torques(
        self, singularities: Sequence[Singularity], sides: np.ndarray
    ) -> np.ndarray:
        """The ``sides`` a tick would return, without torques (laws with ``uses_sides``);
        by default they are kept as they are."""
        return sides

    def held_without_torques(self, singularities: Sequence[Singularity]) -> np.ndarray | None:
        """The ``held`` a tick would return, if it follows from the singularities alone
        (so the periodic update can skip computing torques), else None."""
        return None

    def hold_result(
        self, g: np.ndarray, A: np.ndarray, v: np.ndarray, held: np.ndarray
    ) -> TickResult:
        """The TickResult of a tick with invalid inputs (see :func:`hold_result`)."""
        return hold_result(g, A, v, self.effort_limits, self.kd_null, held)
