"""The vocabulary of singularity analysis: :class:`Singularity`, :class:`Kind` and the
:class:`SingularityModel` interface.

Directions are unit 6-vectors ``[ω; v]`` in the world frame W. A *translational*
direction has ω = 0 and is a left null vector of the translational Jacobian block at
the singularity; a *rotational* one has v = 0 and is a left null vector of the
rotational block restricted to the motions that hold the operational point (for the
PUMA: the wrist joints' block).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np
from pydrake.multibody.plant import MultibodyPlant


class Kind(str, Enum):
    """Which block of ``[ω; v]`` a singular direction lives in.

    A ``str`` Enum: ``Kind.TRANSLATIONAL == "translational"``, it hashes, prints and
    serializes (JSON, f-strings) as that string, so logs and YAML stay the same.
    """

    TRANSLATIONAL = "translational"
    ROTATIONAL = "rotational"

    # Equal members must hash equal to their strings, so dicts keyed by the plain
    # strings find them (Enum hashes the member name by default).
    __hash__ = str.__hash__

    def __str__(self) -> str:
        return self.value

    def __format__(self, format_spec: str) -> str:
        return format(self.value, format_spec)


#: The controller reads a singularity's Type and what goes with it (turn axis, reach
#: sign, coupling, hold_jacobian) only where |sᵢ| < CONTROL_RADIUS·εᵢ: its strategy acts
#: within εᵢ and its joint-speed estimate (:func:`drake_singular.laws.joint_space.estimate_weight`)
#: within 2εᵢ. Beyond, a direction is only followed (its held direction is its axis).
CONTROL_RADIUS = 2.0

#: Aliases of the :class:`Kind` members (the names used before the Enum).
TRANSLATIONAL = Kind.TRANSLATIONAL
ROTATIONAL = Kind.ROTATIONAL


@dataclass
class Singularity:
    """One singularity of the model, evaluated at a configuration.

    Attributes:
        name: e.g. ``"elbow"``.
        type: 1 (the end-effector can be moved along the direction through the
            null space) or 2 (null-space motion only turns the direction); 0 (not
            classified) only from :meth:`SingularityModel.analyze_for_control`, for a
            singularity with |sᵢ| ≥ :data:`CONTROL_RADIUS` εᵢ.
        measure: sᵢ(q) (m for translational factors of the PUMA, dimensionless for
            the wrist; the generic model reports a singular value in the same units).
        gradient: ∂sᵢ/∂q (n).
        epsilon: εᵢ > 0; the neighbourhood is |sᵢ| < εᵢ (paper eq. 2).
        direction: unit 6-vector ``[ω; v]`` in W.
        kind: :class:`Kind` (``"translational"`` or ``"rotational"``).
        direction_jacobian: ∂(3-D part of direction)/∂q (3×n), or None.
        measure_bias: (d/dt ∂sᵢ/∂q)·v = vᵀ ∇²sᵢ v, the measure's bias acceleration.
        turn_axis: unit axis (W) about which null-space motion turns the direction
            (Type 2), or None.
        reach_sign: Type 1: the sign (±1) of the displacement along ``direction`` that
            null-space motion produces (second order), 0 if unknown.
        coupling: the other block's part of the lost coordinate, or None (= zero): the
            combination of the task twist that the arm loses is ``axis · V[own block] +
            coupling · V[other block]`` (W; 1/m for a rotational direction, m for a
            translational one). None when ``direction`` alone is lost (the analytic
            models; the numeric model's translational directions, whose hold space is
            the point's). A rotational direction of the numeric model whose lost wrench
            is a force off the operational point (an offset wrist) has one: there the
            rotation about ``axis`` is not lost, only its combination with the point's
            motion along the force.
        hold_jacobian: Type 2: the part of ``direction_jacobian`` that internal motion
            (the null space of the reduced Jacobian) produces, ∂c/∂q · N Nᵀ (3×n), or
            None (then the law holds c with ``direction_jacobian``).
    """

    name: str
    type: int
    measure: float
    gradient: np.ndarray
    epsilon: float
    direction: np.ndarray
    kind: Kind
    direction_jacobian: np.ndarray | None = None
    measure_bias: float = 0.0
    turn_axis: np.ndarray | None = None
    reach_sign: float = 0.0
    coupling: np.ndarray | None = None
    hold_jacobian: np.ndarray | None = None

    @property
    def active(self) -> bool:
        """True inside the neighbourhood |sᵢ| < εᵢ."""
        return abs(self.measure) < self.epsilon

    @property
    def axis(self) -> np.ndarray:
        """The 3-D part of :attr:`direction` (unit)."""
        return self.direction[:3] if self.kind == ROTATIONAL else self.direction[3:]

    def as_dict(self) -> dict[str, Any]:
        """The JSON-able summary: name, type, measure, ε, active, kind, direction, gradient."""
        return {
            "name": self.name,
            "type": self.type,
            "measure": float(self.measure),
            "epsilon": float(self.epsilon),
            "active": bool(self.active),
            "kind": str(self.kind),
            "direction": [float(x) for x in self.direction],
            "gradient": [float(x) for x in self.gradient],
        }


class SingularityModel(ABC):
    """Finds the singularities of an arm at a configuration.

    Subclasses evaluate on the control plant's context (q set by the caller) and keep
    the plant they were built on in ``self._plant`` (read through :attr:`plant`).
    ``names`` fixes the order of the measures reported by the controller.
    """

    names: tuple[str, ...] = ()
    epsilons: dict[str, float]  # name -> εᵢ
    _plant: MultibodyPlant | None = None
    #: True if a measure's sign tells the side of its singularity (the PUMA's factors);
    #: False for measures ≥ 0 (singular values), whose side the law remembers
    signed_measures: bool = False

    @property
    def plant(self) -> MultibodyPlant | None:
        """The plant the model was built on (its frames are evaluated), or None if a
        subclass does not say."""
        return self._plant

    @abstractmethod
    def analyze(
        self, plant: MultibodyPlant, context: Any, v: np.ndarray | None = None
    ) -> list[Singularity]:
        """All singularities of the model (active or not), in ``names`` order."""

    def analyze_for_control(
        self, plant: MultibodyPlant, context: Any, v: np.ndarray | None = None
    ) -> list[Singularity]:
        """What the controller reads of :meth:`analyze`: the same list, except that a
        model may leave the singularities with |sᵢ| ≥ :data:`CONTROL_RADIUS` εᵢ
        unclassified (``type`` 0, no turn axis, reach sign, coupling, hold_jacobian or
        direction_jacobian, measure_bias 0: what only the strategy within εᵢ reads),
        where they are costly (:class:`~.numeric.GenericSingularities`). This default
        returns :meth:`analyze`."""
        return self.analyze(plant, context, v)

    def type1_targets(
        self, name: str, p_d: np.ndarray, v_d: np.ndarray, a_d: np.ndarray, posture: float
    ) -> tuple[float, float, float] | None:
        """(s_d, ṡ_d, s̈_d) of Type 1 singularity ``name`` for a desired motion of the
        operational point in W (position m, velocity m/s, acceleration m/s²), or None
        if the model has no map from the task to sᵢ (the controller then uses rate
        control).
        """
        return None

    def type1_reach(
        self, name: str, p_d: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, float] | None:
        """(p*, n, r/D) where the desired position ``p_d`` (m, W) is beyond Type 1
        singularity ``name`` (a target beyond full reach): the reachable point p* nearest
        it, the unit direction n along which p_d lies beyond it, and the factor by which
        p*'s motion ⟂ n is p_d's (:func:`~.frame.sphere_projection`); None where p_d is
        not beyond it, or where the model has no map (:meth:`type1_targets`)."""
        return None
