"""Scenarios: YAML-described experiments, the closed-loop diagram that runs them, metrics."""

from drake_singular.scenarios.schema import (
    NAMED_SINGULARITIES,
    ROBOTS,
    Criteria,
    Scenario,
    Waypoint,
    list_scenarios,
    load_scenario,
    load_scenario_file,
    scenarios_dir,
)

__all__ = [
    "NAMED_SINGULARITIES",
    "ROBOTS",
    "load_scenario_file",
    "Criteria",
    "Scenario",
    "Waypoint",
    "list_scenarios",
    "load_scenario",
    "scenarios_dir",
]
