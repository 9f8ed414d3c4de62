"""``run_stress``: every stress case, and the report's totals."""

from __future__ import annotations

import time
from collections.abc import Callable

from drake_singular.experiments.stress.common import (
    MAX_JOINT_SPEED_RAD_S,
    POSITION_ERROR_MARGIN_M,
    rss_mb,
)
from drake_singular.experiments.stress.extremes import extreme_commands
from drake_singular.experiments.stress.faults import (
    FAULT_VARIANTS,
    fault_variants,
    input_fault_run,
)
from drake_singular.experiments.stress.long_run import long_run
from drake_singular.experiments.stress.probe import random_actuation_checks

#: The 7-DoF scenario the model-error variants also run (KUKA iiwa 14).
REDUNDANT_ARM_SCENARIO = "iiwa_wrist_line"


def run_cases(*, quick: bool = False, say: Callable[[str], None] = lambda m: None) -> dict:
    """name → numbers of every closed-loop case (long run, input faults, extremes, variants)."""
    cases = {}
    say("long run")
    cases["long_run"] = long_run(duration=6.0 if quick else 60.0, window=2.0 if quick else 10.0)
    say("input faults")
    cases["input_fault_hold"] = input_fault_run(mode="hold")
    cases["input_fault_raise"] = input_fault_run(mode="raise")
    say("extreme commands")
    for name, case in extreme_commands(quick).items():
        cases[f"extreme/{name}"] = case
    say("model error and faults")
    variants = fault_variants(
        ("elbow_wrist_exit",) if quick else ("elbow_wrist_exit", "line_through_wrist")
    )
    # the redundant 7-DoF arm beside the PUMA (numeric model, posture level on)
    variants.update(
        fault_variants(
            (REDUNDANT_ARM_SCENARIO,),
            ("nominal", "payload_1kg") if quick else tuple(FAULT_VARIANTS),
        )
    )
    for sname, by_variant in variants.items():
        for vname, case in by_variant.items():
            cases[f"variant/{sname}/{vname}"] = case
    return cases


def run_stress(*, quick: bool = False, progress: Callable[[str], None] | None = None) -> dict:
    """Runs every stress case; returns the report (see ``drake-singular stress --help``).

    Totals: ``nan_count`` (non-finite steps over the runs, plus non-finite random
    actuations), ``max_torque_ratio`` (|τ|/limit), ``unbounded_count`` (see
    :func:`~drake_singular.experiments.stress.common.is_unbounded`) and
    ``raise_mode_names_port`` (the ``raise`` fault run stopped naming the bad port).
    """
    say = progress or (lambda msg: None)
    t0 = time.perf_counter()
    cases = run_cases(quick=quick, say=say)
    say("random inputs")
    props = random_actuation_checks(50 if quick else 200)
    nan_count = props["nonfinite_count"]
    max_ratio = props["max_torque_ratio"]
    unbounded = 0
    for name, case in cases.items():
        if name == "input_fault_raise":
            continue  # stopped on purpose at the fault
        nan_count += int(case.get("nonfinite_steps", 0))
        max_ratio = max(max_ratio, float(case.get("max_torque_ratio", 0.0)))
        unbounded += bool(case.get("unbounded"))
    raise_case = cases["input_fault_raise"]
    raise_ok = (
        not raise_case["completed"]
        and raise_case["error"] is not None
        and any(f"{p!r}" in raise_case["error"] for p in ("X_WE_desired", "V_WE_desired"))
    )
    return {
        "quick": quick,
        "cases": len(cases) + 1,
        "nan_count": nan_count,
        "max_torque_ratio": max_ratio,
        "unbounded_count": unbounded,
        "unbounded_definition": (
            f"non-finite value, or joint speed > {MAX_JOINT_SPEED_RAD_S} rad/s, or position "
            f"error > commanded excursion + {POSITION_ERROR_MARGIN_M} m"
        ),
        "raise_mode_names_port": raise_ok,
        "peak_rss_mb": rss_mb()["peak"],
        "wall_time_s": time.perf_counter() - t0,
        "random_inputs": props,
        "per_case": cases,
    }
