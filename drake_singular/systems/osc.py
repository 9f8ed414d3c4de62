"""The operational-space baselines as controller systems (method.md, "Baselines").

Each is a :class:`~drake_singular.systems.controller.SingularityController` built with
a law of :mod:`drake_singular.laws.osc` — the same LeafSystem, ports (same names,
sizes and units), input checks, effort-limit clipping, NaN fallback and diagnostics
(singularity measures, neighbourhoods and directions from the same singularity model,
the task error) — so a scenario runs and is scored identically whatever the
controller. The classes only name the law and its parameters; ``kind`` is the
controller kind a scenario names.
"""

from __future__ import annotations

from typing import Any

from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame

from drake_singular.laws.osc import (
    AdaptiveDampedOscLaw,
    DampedOscLaw,
    OscLaw,
    PinvOscLaw,
    TruncatedOscLaw,
)
from drake_singular.systems.controller import SingularityController


class _OscController(SingularityController):
    """A SingularityController running ``law_class`` (an OscLaw).

    Args:
        plant, frame_E: as SingularityController.
        characteristic_length: L (m) of the scaling ``S = diag(L,L,L,1,1,1)``; default
            the arm's largest lever arm (GenericSingularities).
        law_params: the law's own parameters (damping, thresholds).
        **kwargs: the other SingularityController arguments (gains, effort_limits,
            singularities, control_period, on_invalid_input, p_EoEp_E, task_rows);
            ``postures`` is ignored (no strategy).
    """

    law_class: type[OscLaw] = OscLaw
    kind = "osc"

    def __init__(
        self,
        plant: MultibodyPlant,
        frame_E: Frame,
        *,
        characteristic_length: float | None = None,
        law_params: dict | None = None,
        **kwargs: Any,
    ):
        kwargs.pop("postures", None)  # no strategy, no posture
        factory = self.law_class.factory(
            characteristic_length=characteristic_length, **(law_params or {})
        )
        super().__init__(plant, frame_E, law=factory, **kwargs)

    def osc_law(self) -> OscLaw:
        law = self.law()
        assert isinstance(law, OscLaw)
        return law

    def characteristic_length(self) -> float:
        """L (m) of the task scaling."""
        return self.osc_law().characteristic_length


class PinvOsc(_OscController):
    """``osc_pinv``: :class:`~drake_singular.laws.osc.PinvOscLaw` (Λ = pinv(J A⁻¹ Jᵀ)).

    Args:
        rtol: relative eigenvalue cut-off of the pseudo-inverse (default 1e-15).
    """

    law_class = PinvOscLaw
    kind = "osc_pinv"

    def __init__(
        self,
        plant: MultibodyPlant,
        frame_E: Frame,
        *,
        rtol: float = PinvOscLaw.DEFAULT_RTOL,
        **kwargs: Any,
    ):
        super().__init__(plant, frame_E, law_params={"rtol": rtol}, **kwargs)


class DampedOsc(_OscController):
    """``osc_dls``: :class:`~drake_singular.laws.osc.DampedOscLaw` (fixed damping λ).

    Args:
        damping: λ in kg^-½ (> 0), default 0.05.
    """

    law_class = DampedOscLaw
    kind = "osc_dls"
    DEFAULT_DAMPING = DampedOscLaw.DEFAULT_DAMPING

    def __init__(
        self,
        plant: MultibodyPlant,
        frame_E: Frame,
        *,
        damping: float = DEFAULT_DAMPING,
        **kwargs: Any,
    ):
        super().__init__(plant, frame_E, law_params={"damping": damping}, **kwargs)

    def damping(self) -> float:
        """λ (kg^-½)."""
        law = self.law()
        assert isinstance(law, DampedOscLaw)
        return law.damping


class AdaptiveDampedOsc(_OscController):
    """``osc_adaptive_dls``: :class:`~drake_singular.laws.osc.AdaptiveDampedOscLaw`
    (damping scheduled on σ_min, Chiaverini 1994).

    Args:
        sigma_threshold: σ_ε (kg^-½) below which damping starts (default 0.08).
        max_damping: λ_max (kg^-½) reached at σ_min = 0 (default 0.04).
    """

    law_class = AdaptiveDampedOscLaw
    kind = "osc_adaptive_dls"
    DEFAULT_SIGMA_THRESHOLD = AdaptiveDampedOscLaw.DEFAULT_SIGMA_THRESHOLD
    DEFAULT_MAX_DAMPING = AdaptiveDampedOscLaw.DEFAULT_MAX_DAMPING

    def __init__(
        self,
        plant: MultibodyPlant,
        frame_E: Frame,
        *,
        sigma_threshold: float = DEFAULT_SIGMA_THRESHOLD,
        max_damping: float = DEFAULT_MAX_DAMPING,
        **kwargs: Any,
    ):
        params = {"sigma_threshold": sigma_threshold, "max_damping": max_damping}
        super().__init__(plant, frame_E, law_params=params, **kwargs)


class TruncatedOsc(_OscController):
    """``osc_truncated``: :class:`~drake_singular.laws.osc.TruncatedOscLaw` (directions
    with σ < σ_t dropped).

    Args:
        sigma_threshold: σ_t (kg^-½), default 0.03.
    """

    law_class = TruncatedOscLaw
    kind = "osc_truncated"
    DEFAULT_SIGMA_THRESHOLD = TruncatedOscLaw.DEFAULT_SIGMA_THRESHOLD

    def __init__(
        self,
        plant: MultibodyPlant,
        frame_E: Frame,
        *,
        sigma_threshold: float = DEFAULT_SIGMA_THRESHOLD,
        **kwargs: Any,
    ):
        params = {"sigma_threshold": sigma_threshold}
        super().__init__(plant, frame_E, law_params=params, **kwargs)
