"""The command line: `run` / `list` (the main job's folder, scenario files, errors),
`analyze` and `nullspace-3r` (output files, usage errors with exit code 2).
"""

import importlib.util
import json
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from drake_singular import cli
from drake_singular.viz.replay import check_self_contained

FIGURE_KEYS = {"max_ee_deviation_m", "null_space_swing_rad"}  # nullspace-3r --json


@pytest.fixture(scope="module")
def main_job(tmp_path_factory):
    out = tmp_path_factory.mktemp("out")
    code = cli.main(["run", "elbow_wrist_exit", "--out", str(out), "--quiet"])
    return code, out


@pytest.mark.slow
def test_main_job_writes_its_folder(main_job, capsys):
    code, out = main_job
    assert code == 0
    assert {p.name for p in out.iterdir()} == {
        "replay.html",
        "figure.png",
        "metrics.json",
        "log.npz",
    }
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["passed"] and metrics["scenario"] == "elbow_wrist_exit"
    assert metrics["max_orthogonal_error_m"] < 0.002  # m
    log = np.load(out / "log.npz")
    assert log["q"].shape == (len(log["t"]), 6)
    html = (out / "replay.html").read_text()
    assert check_self_contained(html) == []
    assert (out / "figure.png").stat().st_size > 50_000


def test_list_has_one_line_per_scenario(capsys):
    assert cli.main(["list"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    names = [line.split()[0] for line in lines]
    assert {
        "elbow_wrist_exit",
        "elbow_enter",
        "wrist_turn",
        "overhead_cross",
        "line_through_wrist",
    } <= set(names)


def test_unknown_scenario_is_a_usage_error(capsys):
    assert cli.main(["run", "elbow_wrist_exot", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "elbow_wrist_exot" in err and "elbow_wrist_exit" in err


def test_scenario_file_errors_name_the_file_and_key(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nrobot: puma560\nq0: [0, 0.3, -1.2, 0, 0.5, 0]\nduraton: 2.0\n")
    assert cli.main(["run", "--scenario-file", str(bad), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "bad.yaml" in err and "duraton" in err
    worse = tmp_path / "worse.yaml"
    worse.write_text("name: x\nrobot: puma560\nq0: [0, 0.3, -1.2, 0, 0.5, 0]\nduration: -1\n")
    assert cli.main(["run", "--scenario-file", str(worse), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "worse.yaml" in err and "duration" in err
    missing = tmp_path / "nope.yaml"
    assert cli.main(["run", "--scenario-file", str(missing), "--quiet"]) == 2
    assert "nope.yaml" in capsys.readouterr().err


def test_console_script_version():
    proc = subprocess.run(
        [sys.executable, "-m", "drake_singular.cli", "--version"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0 and proc.stdout.strip() == "drake-singular 0.1.0"


def test_a_planar_3r_scenario_file_runs(tmp_path):
    """The 3R arm's scenarios use the generic model on its planar task rows."""
    spec = tmp_path / "planar.yaml"
    spec.write_text(
        "name: planar_line\nrobot: planar_3r\nq0: [0.2, 0.9, 0.7]\n"
        "waypoints:\n  - {time: 1.0, offset: [0.1, 0.0, 0.0]}\nduration: 1.5\n"
    )
    out = tmp_path / "o"
    assert (
        cli.main(["run", "--scenario-file", str(spec), "--out", str(out), "--no-replay", "--quiet"])
        == 0
    )
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["max_position_error_m"] < 1e-3  # m, tip tracking in the plane
    assert metrics["final_position_error_m"] < 1e-4
    assert metrics["max_torque_ratio"] < 1.0


# --------------------------------------------------------------------------------- CLI
def test_analyze_cli_prints_and_writes_json(tmp_path, capsys, configs):
    q = configs["elbow+wrist"][0]
    path = tmp_path / "analysis.json"
    argv = ["analyze", "--q=" + ",".join(repr(x) for x in q), "--json", str(path)]
    assert cli.main(argv) == 0
    out = capsys.readouterr().out
    assert "rank J = 4 of 6" in out and "elbow" in out and "L*w" in out
    data = json.loads(path.read_text())
    assert data["rank"] == 4 and len(data["singular_values"]) == 6
    assert data["singular_values"][4] < 1e-12 < data["singular_values"][3]
    names = {s["name"]: s for s in data["singularities"]}
    assert names["elbow"]["active"] and names["wrist"]["active"] and not names["overhead"]["active"]
    assert names["elbow"]["type"] == 1 and names["wrist"]["kind"] == "rotational"

    assert cli.main(["analyze", "--robot", "planar_3r", "--q", "0.3,0,0.7"]) == 0
    out = capsys.readouterr().out
    assert "rank J = 2 of 3" in out and "rot0" in out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["analyze", "--q", "0,0.3,abc,0,0,0"], "q[2] = 'abc' is not a number"),
        (["analyze", "--q", "0,0.3,0"], "puma560 has 6 joints"),
        (["analyze", "--robot", "planar_3r", "--q", "0,0.3,0,1"], "planar_3r has 3 joints"),
        (["analyze", "--robot", "ur5", "--q", "0"], "unknown robot 'ur5'"),
        (["analyze", "--q", "0,0,nan,0,0,0"], "q[2] = 'nan' is not a finite number"),
    ],
)
def test_analyze_cli_errors_exit_2(argv, message, capsys):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


@pytest.fixture
def plots_module(monkeypatch):
    """The real drake_singular.viz.plots if it exists, else a stand-in that records its call."""
    calls = []
    if importlib.util.find_spec("drake_singular.viz.plots") is not None:
        return None, calls
    stub = types.ModuleType("drake_singular.viz.plots")

    def plot_nullspace_3r(results, path):
        calls.append(results)
        Path(path).write_bytes(b"\x89PNG stand-in")

    stub.plot_nullspace_3r = plot_nullspace_3r
    monkeypatch.setitem(sys.modules, "drake_singular.viz.plots", stub)
    return stub, calls


def test_cli_writes_json_and_plot(tmp_path, plots_module, capsys):
    json_path, plot_path = tmp_path / "out.json", tmp_path / "out.png"
    argv = ["nullspace-3r", "--json", str(json_path), "--plot", str(plot_path), "--duration", "1"]
    assert cli.main(argv) == 0
    figures = json.loads(json_path.read_text())
    for projector in ("dyn", "pinv"):
        assert FIGURE_KEYS <= figures[projector].keys()
        assert figures[projector]["duration_s"] == pytest.approx(1.0)
        assert "q" not in figures[projector]  # figures only, no logs
    assert figures["pinv"]["max_ee_deviation_m"] > 50 * figures["dyn"]["max_ee_deviation_m"]
    assert plot_path.stat().st_size > 0
    stub, calls = plots_module
    if stub is None:
        assert plot_path.read_bytes().startswith(b"\x89PNG")
    else:
        assert set(calls[0]) == {"dyn", "pinv"}
        assert {"q", "t", "p_WE", "link_lengths"} <= calls[0]["dyn"].keys()
    assert "max end-effector deviation" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["nullspace-3r", "--duration", "-1"], "--duration must be a positive"),
        (["nullspace-3r", "--duration", "soon"], "invalid float value"),
        (["nullspace-3r", "--json", "/no/such/dir/out.json"], "does not exist"),
        (["no-such-command"], "invalid choice"),
        ([], "required"),
    ],
)
def test_cli_reports_bad_input_without_traceback(argv, message, capsys):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_cli_version_in_a_subprocess():
    done = subprocess.run(
        [sys.executable, "-m", "drake_singular.cli", "--version"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "drake-singular 0.1.0"
    script = Path(sys.executable).with_name("drake-singular")
    if script.exists():  # the console script of an installed (editable) package
        done = subprocess.run([str(script), "--version"], capture_output=True, text=True)
        assert done.stdout.strip() == "drake-singular 0.1.0"
