"""One case of a shipped sweep spec, for the closed-loop tests of single sweep cases."""

from __future__ import annotations

from drake_singular.experiments.sweep import expand_cases, load_sweep_spec


def sweep_case(family: str, sample: int, posture: str | None = None, spec: str = "puma_space"):
    """Our controller's case ``sample`` of ``family`` (and ``posture``, if given)."""
    return next(
        c
        for c in expand_cases(load_sweep_spec(spec))
        if c.controller == "singularity"
        and c.params["family"] == family
        and c.params["sample"] == sample
        and (posture is None or c.params["posture"] == posture)
    )
