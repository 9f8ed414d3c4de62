"""`drake-singular run` / `list`: the main job's folder, scenario files, and errors."""

import json
import subprocess
import sys

import numpy as np
import pytest

from drake_singular import cli
from drake_singular.viz.replay import check_self_contained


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
