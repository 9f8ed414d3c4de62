"""(d) Load the custom scenario YAML next to this file and run it from Python.

Run:  python examples/custom_scenario.py   (or, from the shell:
      drake-singular run --scenario-file examples/custom_scenario.yaml --out out/custom)
"""

import json
from pathlib import Path

from drake_singular.scenarios import load_scenario_file
from drake_singular.scenarios.run import run_scenario

scenario = load_scenario_file(Path(__file__).with_name("custom_scenario.yaml"))
result = run_scenario(scenario)
keys = (
    "max_orthogonal_error_m",
    "max_orientation_error_rad",
    "max_joint_speed_rad_s",
    "max_torque_step_ratio",
    "singularities_entered",
    "passed",
)
print(json.dumps({k: result.metrics[k] for k in keys}, indent=2))
