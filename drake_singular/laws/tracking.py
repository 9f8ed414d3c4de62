"""Task-space tracking shared by every law: the gains, the pose error and the desired
task acceleration F* (Khatib 1987, with velocity saturation)."""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from drake_singular.errors import ConfigurationError
from drake_singular.opspace import OpSpaceTerms


@dataclass
class ControllerGains:
    """Gains of :class:`~drake_singular.systems.controller.SingularityController`.

    Task-space gains act on accelerations (the controller multiplies by Λ), so they
    are per unit mass: kp in 1/s², kd in 1/s. The defaults give a critically damped
    20 rad/s task bandwidth, well below the 1 kHz control rate.

    Attributes:
        kp_position, kd_position: wrist-centre position (1/s², 1/s).
        kp_orientation, kd_orientation: orientation, error as a rotation vector.
        kp_measure, kd_measure: Type 1 measure sᵢ as a task coordinate.
        kp_direction, kd_direction: Type 2 singular-direction task of a translational or
            coupled direction (a rotational one without a coupling, a wrist, is turned at
            the orientation gains).
        kd_null: joint damping (1/s) in the null space left over by every task.
        blend: β in (0, 1): the singular strategy is fully on for |sᵢ| ≤ β εᵢ and
            blends into full operational-space control up to |sᵢ| = εᵢ.
        max_measure_accel: bound on the desired |s̈ᵢ| per unit |∂sᵢ/∂q| (rad/s²).
        turn_angular_speed, turn_linear_speed: a Type 2 direction starts turning when
            the demanded motion along it exceeds this (rad/s, m/s), fully at twice it.
        max_catchup_angular, max_catchup_linear: bound on the task speed (rad/s, m/s)
            the error terms may ask for (velocity saturation).
        max_turn_rate: bound on the rate (rad/s) at which a Type 2 direction is turned.
        max_measure_rate: bound on the desired |ṡᵢ| of a Type 1 measure, per unit
            |∂sᵢ/∂q| (rad/s), so leaving a singularity never asks for more joint speed.
    """

    kp_position: float = 400.0
    kd_position: float = 40.0
    kp_orientation: float = 400.0
    kd_orientation: float = 40.0
    kp_measure: float = 400.0
    kd_measure: float = 40.0
    kp_direction: float = 100.0
    kd_direction: float = 20.0
    kd_null: float = 20.0
    blend: float = 0.5
    max_measure_rate: float = 2.0
    max_measure_accel: float = 20.0
    turn_angular_speed: float = 0.02
    max_turn_rate: float = 2.0
    max_catchup_angular: float = 1.0
    max_catchup_linear: float = 0.25
    turn_linear_speed: float = 0.003

    def validate(self) -> ControllerGains:
        """Raises ConfigurationError naming the first field that is not a finite number > 0
        (``blend`` must also be < 1); returns self."""
        for f in fields(self):
            val = getattr(self, f.name)
            try:
                val = float(val)
            except (TypeError, ValueError):
                raise ConfigurationError(
                    f"ControllerGains.{f.name} must be a number, got {val!r}"
                ) from None
            if not math.isfinite(val) or val <= 0:
                raise ConfigurationError(
                    f"ControllerGains.{f.name} must be finite and > 0, got {val!r}"
                )
        if not self.blend < 1.0:
            raise ConfigurationError(f"ControllerGains.blend must be in (0, 1), got {self.blend!r}")
        return self


def checked_gains(gains: object) -> ControllerGains:
    """``gains`` if it is a ControllerGains of real numbers (not bools or strings, which
    ``validate`` would convert) passing :meth:`ControllerGains.validate`; a default
    ControllerGains for None. Raises ConfigurationError naming the field and value."""
    if gains is None:
        gains = ControllerGains()
    if not isinstance(gains, ControllerGains):
        raise ConfigurationError(f"gains must be a ControllerGains, got {type(gains).__name__}")
    for f in fields(gains):
        val = getattr(gains, f.name)
        if isinstance(val, bool) or not isinstance(val, numbers.Real):
            raise ConfigurationError(f"ControllerGains.{f.name} must be a number, got {val!r}")
    return gains.validate()


def rotation_error(R_desired: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Rotation vector (axis·angle, rad, in W) of R_desired Rᵀ."""
    Re = R_desired @ R.T
    cos = np.clip((np.trace(Re) - 1.0) / 2.0, -1.0, 1.0)
    angle = math.acos(cos)
    w = np.array([Re[2, 1] - Re[1, 2], Re[0, 2] - Re[2, 0], Re[1, 0] - Re[0, 1]])
    if angle < 1e-6:
        return 0.5 * w
    if math.pi - angle < 1e-4:
        # Near π: axis from the symmetric part.
        B = 0.5 * (Re + np.eye(3))
        k = int(np.argmax(np.diag(B)))
        axis = B[:, k] / math.sqrt(max(B[k, k], 1e-16))
        if axis @ w < 0:
            axis = -axis
        return angle * axis / np.linalg.norm(axis)
    return angle / (2.0 * math.sin(angle)) * w


def pose_error(X_desired: Any, X: Any) -> np.ndarray:
    """Task error ``[rotation vector; position]`` in W (rad, m)."""
    e = np.empty(6)
    e[:3] = rotation_error(X_desired.rotation().matrix(), X.rotation().matrix())
    e[3:] = X_desired.translation() - X.translation()
    return e


def per_row(angular: float, linear: float) -> np.ndarray:
    """[a, a, a, l, l, l] (np.r_ costs ~20 µs a call; this ~1 µs)."""
    return np.array((angular, angular, angular, linear, linear, linear), dtype=float)


def velocity_command(
    terms: OpSpaceTerms,
    X_desired: Any,
    gains: ControllerGains,
    lost: Sequence[tuple[int, np.ndarray, float]] = (),
) -> tuple[np.ndarray, np.ndarray]:
    """(e, catch-up): the pose error ``[rotation vector; position]`` (rad, m) and the task
    speed it asks for, ``sat(K_p/K_v e)`` (rad/s, m/s), each block's norm bounded by
    ``max_catchup_*`` (velocity saturation, Khatib 1987).

    ``lost``: (block start 0 or 3, unit axis, weight w) of the Type 1 directions whose
    neighbourhood the arm is in. In each block the part w (u·c) u along them is
    saturated apart from the rest, each to the block's bound: an error along a direction
    the arm has lost (a target beyond full reach, 95 mm out) used up the bound, and the
    reachable part was caught up at a quarter of its speed — the hand lagged the target's
    motion on the reach sphere by 3.8 mm. At w = 0 (the neighbourhood's edge) it is the
    plain saturation; the axes of one block are orthogonal (the PUMA's elbow and overhead
    directions; singular vectors)."""
    e = pose_error(X_desired, terms.X_WE)
    Kp = per_row(gains.kp_orientation, gains.kp_position)
    Kd = per_row(gains.kd_orientation, gains.kd_position)
    catchup = (Kp / Kd) * e
    for o, vmax in ((0, gains.max_catchup_angular), (3, gains.max_catchup_linear)):
        c = catchup[o : o + 3].copy()
        along = np.zeros(3)
        for start, axis, w in lost:
            if start == o:
                along += w * float(axis @ c) * axis
        catchup[o : o + 3] = _saturated(c - along, vmax) + _saturated(along, vmax)
    return e, catchup


def _saturated(x: np.ndarray, vmax: float) -> np.ndarray:
    """x with its norm bounded by vmax."""
    nrm = math.sqrt(float(x @ x))  # = np.linalg.norm, without its overhead
    return x * (vmax / nrm) if nrm > vmax else x


def desired_task_acceleration(
    terms: OpSpaceTerms,
    X_desired: Any,
    V_desired: np.ndarray,
    A_desired: np.ndarray,
    gains: ControllerGains,
) -> tuple[np.ndarray, np.ndarray]:
    """(e, F*): the pose error ``[rotation vector; position]`` (rad, m) and the desired
    task acceleration F* = ẍ_d + K_v (ẋ_d + sat(K_p/K_v e) − ẋ) (rad/s², m/s²), in W.

    The error-driven part is velocity-saturated (Khatib 1987): a large error is caught
    up at a bounded task speed (``max_catchup_*``) instead of a burst.
    """
    e, catchup = velocity_command(terms, X_desired, gains)
    Kd = per_row(gains.kd_orientation, gains.kd_position)
    return e, A_desired + Kd * (V_desired + catchup - terms.V_WE)
