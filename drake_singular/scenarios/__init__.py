"""Scenarios: YAML-described experiments, the closed-loop diagram that runs them, metrics."""

from drake_singular.scenarios.schema import (
    Criteria,
    JointWaypoint,
    Scenario,
    Waypoint,
    list_scenarios,
    load_scenario,
    load_scenario_file,
    scenarios_dir,
)

__all__ = [
    "load_scenario_file",
    "Criteria",
    "JointWaypoint",
    "Scenario",
    "Waypoint",
    "list_scenarios",
    "load_scenario",
    "scenarios_dir",
]
