"""The scenario matrix: every scenario × every controller kind, metrics and pass/fail."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping

from drake_singular.scenarios.controllers import CONTROLLERS
from drake_singular.scenarios.run import ScenarioResult, run_scenario


def controller_kinds() -> list[str]:
    """Ours first, then the baselines, in the order of ``CONTROLLERS``."""
    return ["singularity"] + [k for k in CONTROLLERS if k != "singularity"]


_RUN_KEYS = (
    "max_orthogonal_error_m",
    "max_position_error_m",
    "max_orientation_error_rad",
    "final_position_error_m",
    "final_orientation_error_rad",
    "max_joint_speed_rad_s",
    "max_torque_ratio",
    "max_torque_step_ratio",
    "saturated_fraction",
    "nan",
    "singularities_entered",
    "final_active",
    "sim_time_s",
    "wall_time_s",
    "realtime_factor",
)


def _summary(result: ScenarioResult, scenario: str, controller: str) -> dict:
    m = result.metrics
    row = {"scenario": scenario, "controller": controller}
    row.update({k: m[k] for k in _RUN_KEYS})
    row["passed"] = bool(result.passed)
    row["failures"] = list(result.failures)
    return row


def run_matrix(
    scenarios: Iterable[str],
    controllers: Iterable[str],
    *,
    progress: Callable[[dict], None] | None = None,
    reuse: Mapping[tuple[str, str], ScenarioResult] | None = None,
) -> list[dict]:
    """One row of metrics per (scenario, controller); ``reuse`` maps such a pair to an
    already computed ScenarioResult."""
    rows = []
    controllers = list(controllers)
    for s in scenarios:
        for c in controllers:
            result = (reuse or {}).get((s, c))
            if result is None:
                result = run_scenario(s, controller=c)
            rows.append(_summary(result, s, c))
            if progress is not None:
                progress(rows[-1])
    return rows
