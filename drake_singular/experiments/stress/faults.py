"""Input faults (NaN desired inputs for 50 ms, ``hold`` vs ``raise``) and the plant-fault
variants of built-in scenarios (friction, payload, sensor noise, halved torque limits)."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from drake_singular.experiments.stress.common import (
    NO_CRITERIA,
    Q_REGULAR,
    commanded_excursion,
    is_unbounded,
    scenario_case,
    simulate_closed_loop,
)
from drake_singular.scenarios import Scenario, Waypoint, load_scenario
from drake_singular.scenarios.closed_loop import build_closed_loop
from drake_singular.scenarios.run import check_criteria, run_scenario

#: Model error and faults of the simulated plant (Scenario fields), by variant name.
FAULT_VARIANTS = {
    "nominal": {},
    "friction": {"friction": True},
    "payload_1kg": {"payload_kg": 1.0},
    "sensor_noise": {"q_noise_rad": 1e-4, "v_noise_rad_s": 1e-2},
    "torque_limits_halved": {"torque_limit_scale": 0.5},
}
#: The controller outputs an input-fault run logs.
FAULT_LOG_PORTS = ("actuation", "task_error", "input_fault", "singularity_measures")


def fault_scenario(duration: float = 1.2) -> Scenario:
    """A short PUMA move (5 cm back, 5 cm up in 1 s from a regular pose) to inject into."""
    return Scenario(
        name="input_fault",
        description="short line; desired inputs NaN for 50 ms",
        q0=list(Q_REGULAR),
        waypoints=[Waypoint(time=min(1.0, duration), offset=[-0.05, 0.0, 0.05])],
        duration=duration,
        criteria=NO_CRITERIA,
    )


def input_fault_run(
    *,
    mode: str = "hold",
    start: float = 0.3,
    duration: float = 0.05,
    corrupt: Sequence[str] = ("X_WE", "V_WE"),
    value: float = float("nan"),
    run_duration: float = 1.2,
) -> dict:
    """Injects a fault into the desired inputs of a short run; returns its numbers.

    An InputFaultInjector between the trajectory source and the controller sets the
    ``corrupt`` desired inputs to ``value`` from ``start`` for ``duration`` s; the
    controller runs with ``on_invalid_input=mode``.

    Keys: ``mode``, ``completed``, ``error`` (the exception that stopped the run, if
    any), ``fault_steps`` and ``fault_steps_expected``, ``input_fault_during`` (min
    of ``input_fault`` over the window), ``input_fault_outside`` (max outside),
    ``max_torque_ratio``, ``nonfinite_steps``, the position error before the fault,
    its peak after it, the time to get back within 1 mm, the final error, and
    ``unbounded``.
    """
    scenario = fault_scenario(run_duration)
    fault = {"start": start, "duration": duration, "corrupt": corrupt, "value": value}
    loop = build_closed_loop(
        scenario,
        on_invalid_input=mode,
        fault=fault,
        log_ports=FAULT_LOG_PORTS,
        monitor_window=10.0,
    )
    res = simulate_closed_loop(loop)
    st = res["statistics"]
    out = {
        "mode": mode,
        "fault_window_s": [start, start + duration],
        "corrupted_ports": [f"{n}_desired" for n in corrupt],
        "completed": res["error"] is None,
        "error": res["error"],
        "sim_time_s": res["sim_time_s"],
        "wall_time_s": res["wall_time_s"],
        "fault_steps": st["fault_steps"],
        "fault_steps_expected": int(round(duration / scenario.time_step)),
        "nonfinite_steps": st["nonfinite_steps"],
        "max_torque_ratio": st["max_torque_ratio"],
        "max_joint_speed_rad_s": st["max_joint_speed_rad_s"],
        "max_position_error_m": st["max_position_error_m"],
    }
    lg = res["log"]
    if lg is not None and len(lg["t"]):
        out.update(_fault_window_numbers(lg, start, start + duration))
    out["unbounded"] = is_unbounded(
        nonfinite=st["nonfinite_steps"] > 0,
        max_joint_speed=st["max_joint_speed_rad_s"],
        max_position_error=st["max_position_error_m"],
        excursion=commanded_excursion(loop.trajectory, scenario.duration),
    )
    return out


def _fault_window_numbers(lg: dict, start: float, end: float) -> dict:
    """The flag and the position error (m) before, during and after the fault [start, end) s."""
    t, e_p = lg["t"], np.linalg.norm(lg["task_error"][:, 3:], axis=1)
    inside = (t >= start) & (t < end)
    after = t >= end
    out = {
        "input_fault_during": float(np.min(lg["input_fault"][inside])) if inside.any() else None,
        "input_fault_outside": float(np.max(lg["input_fault"][~inside])),
        "position_error_before_m": float(np.max(e_p[t < start])) if (t < start).any() else 0.0,
    }
    if after.any():
        # During the fault task_error is zeroed by the hold; judge from the end of it.
        e_after = e_p[after]
        out["peak_position_error_after_m"] = float(np.max(e_after))
        # Time from the end of the fault until the error stays below 1 mm (None: never).
        bad = np.nonzero(e_after > 1e-3)[0]
        if not bad.size:
            out["recovery_time_s"] = 0.0
        elif bad[-1] == e_after.size - 1:
            out["recovery_time_s"] = None
        else:
            out["recovery_time_s"] = float(t[after][bad[-1] + 1] - end)
        out["final_position_error_m"] = float(e_p[-1])
    out["tau_finite"] = bool(np.all(np.isfinite(lg["tau"])))
    return out


def fault_variants(
    scenarios: Sequence[str] = ("elbow_wrist_exit", "line_through_wrist"),
    variants: Sequence[str] = tuple(FAULT_VARIANTS),
) -> dict:
    """scenario → variant → numbers, each variant a Scenario with the fields of
    :data:`FAULT_VARIANTS` changed (the simulated plant only; the controller keeps the
    nominal model)."""
    out = {}
    for sname in scenarios:
        base = load_scenario(sname)
        out[sname] = {}
        for vname in variants:
            scenario = dataclasses.replace(
                base, name=f"{sname}+{vname}", criteria=NO_CRITERIA, **FAULT_VARIANTS[vname]
            )
            r = run_scenario(scenario)
            case = scenario_case(r, scenario)
            case["variant"] = FAULT_VARIANTS[vname]
            # Against the scenario's own criteria, for reference.
            case["fails_scenario_criteria"] = check_criteria(r.metrics, base)[1]
            out[sname][vname] = case
    return out
