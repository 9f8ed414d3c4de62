"""The whole benchmark (:func:`run_bench`) and its markdown tables (:func:`markdown`)."""

from __future__ import annotations

import math
import os
import platform
import time
from collections.abc import Callable, Sequence
from importlib import metadata

from drake_singular.experiments.bench.jit import jit_warmup
from drake_singular.experiments.bench.matrix import controller_kinds, run_matrix
from drake_singular.experiments.bench.scaling import scaling
from drake_singular.experiments.bench.tick import TICK_SCENARIO, tick_cost
from drake_singular.scenarios import list_scenarios
from drake_singular.scenarios.run import run_scenario

#: The scenarios of ``--quick``.
QUICK_SCENARIOS = ("elbow_wrist_exit", "line_through_wrist")


def _fmt(x, scale=1.0, digits=3):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    v = x * scale
    if abs(v) < 1e-6:
        return "0"  # round-off (e.g. an arm that never moves)
    return f"{v:.{digits}g}" if abs(v) < 1e4 else f"{v:.2e}"


def markdown(report: dict) -> str:
    """The report as markdown: a pass pivot, the metrics table, the tick cost, scaling."""
    rows = report["runs"]
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    by = {(r["scenario"], r["controller"]): r for r in rows}
    lines = [f"### drake-singular bench{' --quick' if report.get('quick') else ''}", ""]
    load = report.get("load_average_1_5_15_min")
    lines.append(
        f"drake {report['drake_version']}, Python {report['python']}, {report['machine']}"
        + (f" (load average {load[0]:.1f} at the end)" if load and load[0] is not None else "")
        + ". Pass = the scenario's own criteria."
    )
    lines += _pass_pivot(scenarios, controllers, by)
    lines += _metrics_table(scenarios, controllers, by)
    if report.get("tick_cost"):
        lines += ["", _tick_paragraph(report["tick_cost"])]
    if report.get("scaling"):
        lines += _scaling_table(report["scaling"])
    if report.get("jit_warmup_s") is not None:
        lines += [
            "",
            f"JIT of the compiled tick: {report['jit_warmup_s']:.1f} s in a fresh process "
            f"with an empty numba cache, {report['jit_cached_s']:.2f} s in the next one "
            "(cached on disk).",
        ]
    return "\n".join(lines) + "\n"


def _pass_pivot(scenarios, controllers, by) -> list[str]:
    lines = [
        "",
        "| scenario | " + " | ".join(controllers) + " |",
        "|---|" + "---|" * len(controllers),
    ]
    for s in scenarios:
        cells = []
        for c in controllers:
            r = by.get((s, c))
            cells.append("—" if r is None else ("**pass**" if r["passed"] else "fail"))
        lines.append(f"| {s} | " + " | ".join(cells) + " |")
    return lines


def _metrics_table(scenarios, controllers, by) -> list[str]:
    lines = [
        "",
        "| scenario | controller | orth. err (mm) | orient. err (mrad) | "
        "final pos. err (mm) | max joint speed (rad/s) | max torque step (% limit) | "
        "saturated (% ticks) | pass |",
        "|---|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    for s in scenarios:
        for c in controllers:
            r = by.get((s, c))
            if r is None:
                continue
            lines.append(
                f"| {s} | {c} | {_fmt(r['max_orthogonal_error_m'], 1e3)} | "
                f"{_fmt(r['max_orientation_error_rad'], 1e3)} | "
                f"{_fmt(r['final_position_error_m'], 1e3)} | "
                f"{_fmt(r['max_joint_speed_rad_s'])} | {_fmt(r['max_torque_step_ratio'], 100)} | "
                f"{_fmt(r['saturated_fraction'], 100)} | "
                f"{'**pass**' if r['passed'] else 'fail' + (' (NaN)' if r['nan'] else '')} |"
            )
    return lines


def _tick_paragraph(tc: dict) -> str:
    return (
        f"Cost of our controller on {tc['scenario']} ({tc['ticks_timed']} ticks "
        f"replayed): **{tc['controller_us_per_tick_median']:.0f} µs** per 1 kHz tick "
        f"(median; p95 {tc['controller_us_per_tick_p95']:.0f} µs, p99 "
        f"{tc['controller_us_per_tick_p99']:.0f} µs; median "
        f"{tc['controller_us_per_tick_median_outside']:.0f} µs outside the singular "
        f"neighbourhoods, {tc['controller_us_per_tick_median_inside_neighbourhood']:.0f} µs "
        f"on the {100 * tc['fraction_of_ticks_inside_neighbourhood']:.0f} % of ticks inside);"
        f" closed-loop "
        f"realtime factor **{tc['realtime_factor']:.2f}** (C++ InverseDynamicsController "
        f"on the same plant and q(t): {tc['cpp_idc_realtime_factor']:.1f}); wall-time "
        f"ratio to it **{tc['wall_ratio_vs_cpp_idc']:.1f}** (median of "
        f"{len(tc['pairs'])} alternated pairs; a bare Python OSC LeafSystem in the same "
        f"pairs: {tc['python_floor_ratio_vs_cpp_idc']:.1f}). The numeric model on the "
        f"same plant: {tc['numeric_6dof_us_per_tick_median']:.0f} µs per tick (median). "
        f"Targets: ratio ≤ 3, realtime ≥ 10."
    )


def _scaling_table(sc: dict) -> list[str]:
    return [
        "",
        "| planar chain joints | " + " | ".join(sc) + " |",
        "|---|" + "---:|" * len(sc),
        "| µs per tick (median), generic SVD model | "
        + " | ".join(f"{v['us_per_tick_median']:.0f}" for v in sc.values())
        + " |",
        "| p95 | " + " | ".join(f"{v['us_per_tick_p95']:.0f}" for v in sc.values()) + " |",
    ]


#: The tick-cost figures copied to the top of the report.
HEADLINE_KEYS = (
    "controller_us_per_tick_median",
    "controller_us_per_tick_p95",
    "controller_us_per_tick_p99",
    "realtime_factor",
    "wall_ratio_vs_cpp_idc",
    "python_floor_ratio_vs_cpp_idc",
    "numeric_6dof_us_per_tick_median",
)


def run_bench(
    *,
    quick: bool = False,
    scenarios: Sequence[str] | None = None,
    controllers: Sequence[str] | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict:
    """The whole benchmark as a JSON-able dict (see :mod:`drake_singular.experiments.bench`)."""
    say = progress or (lambda msg: None)
    if scenarios is None:
        scenarios = list(QUICK_SCENARIOS) if quick else sorted(list_scenarios())
    if controllers is None:
        controllers = controller_kinds()
    t_start = time.perf_counter()
    reuse = {}
    first = None
    if "singularity" in controllers:
        first = run_scenario(TICK_SCENARIO)  # the tick cost's first pair, reused below
        if TICK_SCENARIO in scenarios:
            reuse[(TICK_SCENARIO, "singularity")] = first

    def row_done(r):
        say(
            f"{r['scenario']:>20s} × {r['controller']:<17s} "
            f"{'pass' if r['passed'] else 'FAIL'}  ({r['wall_time_s']:.1f} s)"
        )

    rows = run_matrix(scenarios, controllers, progress=row_done, reuse=reuse)
    report = {
        "drake_version": metadata.version("drake"),
        "python": platform.python_version(),
        "machine": f"{platform.machine()}, {_cpu_count()} cores",
        "quick": quick,
        "scenarios": list(scenarios),
        "controllers": list(controllers),
        "runs": rows,
    }
    if first is not None:
        tc = tick_cost(min_ticks=5000, pairs=3, first_run=first, progress=say)
        report["tick_cost"] = tc
        report.update({key: tc[key] for key in HEADLINE_KEYS})
    report["scaling"] = scaling(ticks=200 if quick else 1000, progress=say)
    say("JIT warm-up: a fresh process with an empty numba cache, then a cached one")
    report.update(jit_warmup())
    report["bench_wall_time_s"] = time.perf_counter() - t_start
    report["load_average_1_5_15_min"] = list(_load_average())
    return report


def _load_average() -> tuple[float, float, float]:
    # Wall-clock figures on a shared machine depend on its load: record it.
    return os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3


def _cpu_count() -> int:
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1
