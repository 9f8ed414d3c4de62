"""Every script in examples/ runs as-is and prints physically sensible figures."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
pytestmark = pytest.mark.slow


def _run(args, cwd):
    proc = subprocess.run(args, cwd=cwd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def _number(pattern, text):
    match = re.search(pattern, text)
    assert match, f"{pattern!r} not in output:\n{text}"
    return float(match.group(1))


def test_compose_controller(tmp_path):
    out = _run([sys.executable, str(EXAMPLES / "compose_controller.py")], tmp_path)
    # It reaches the elbow lock (|s_e| in mm) ...
    assert _number(r"\|s_e\| = ([\d.]+) mm", out) < 1.0
    # ... tracks the part of the path orthogonal to the lock to the millimetre.
    assert _number(r"max orientation error: ([\d.]+) mrad", out) < 5.0


def test_nullspace_3r(tmp_path):
    out = _run([sys.executable, str(EXAMPLES / "nullspace_3r.py")], tmp_path)
    dyn = _number(r"dyn: end-effector deviation\s+([\d.]+) mm", out)
    pinv = _number(r"pinv: end-effector deviation\s+([\d.]+) mm", out)
    assert dyn <= 0.1 and pinv >= 50 * dyn
    assert (tmp_path / "nullspace_3r.png").stat().st_size > 20_000


def test_scenario_and_plot(tmp_path):
    out = _run([sys.executable, str(EXAMPLES / "scenario_and_plot.py")], tmp_path)
    assert out.splitlines()[0] == "passed"
    assert (tmp_path / "scenario_measures.png").stat().st_size > 10_000


def test_custom_scenario_from_python_and_from_the_cli(tmp_path):
    out = _run([sys.executable, str(EXAMPLES / "custom_scenario.py")], tmp_path)
    metrics = json.loads(out)
    assert metrics["passed"] and metrics["singularities_entered"] == ["wrist"]
    assert metrics["max_orthogonal_error_m"] < 1e-3
    cli = [
        sys.executable,
        "-m",
        "drake_singular.cli",
        "run",
        "--scenario-file",
        str(EXAMPLES / "custom_scenario.yaml"),
        "--out",
        str(tmp_path / "o"),
        "--no-replay",
    ]
    _run(cli, tmp_path)
    written = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert written["scenario"] == "custom_wrist_line"
    assert written["max_orthogonal_error_m"] == pytest.approx(metrics["max_orthogonal_error_m"])
