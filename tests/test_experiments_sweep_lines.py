"""Joint-line sweep families (any robot, the numeric model) and the scenarios' joint
waypoints they are made of: the desired pose is the forward kinematics of the joint path."""

from __future__ import annotations

import numpy as np
import pytest

from drake_singular.experiments.sweep import expand_cases, load_sweep_spec, run_sweep
from drake_singular.experiments.sweep.report import markdown_report
from drake_singular.experiments.sweep.rows import read_rows
from drake_singular.robots import get_robot
from drake_singular.scenarios import JointWaypoint, Scenario
from drake_singular.scenarios.closed_loop import build_closed_loop
from drake_singular.systems.trajectory import min_jerk

LINES = """
name: lines
seed: 5
controllers: [singularity]
families:
  - name: iiwa_elbow
    singularity: elbow_q4
    samples: 3
    line:
      q_singular: [0.0, 0.5, 0.0, 0.0, 0.0, 0.85, 0.0]
      direction: [0, 0, 0, 2, 0, 0, 0]
      jitter_joints: [0, 1, 2, 4, 5, 6]
      jitter_rad: 0.2
      half_width_rad: [0.1, 0.15]
      start_fraction: [-1.0, 0.2]
      exact: 1
    durations: [1.2]
    base: {robot: iiwa14, singularity_model: numeric}
  - name: puma_wrist
    singularity: wrist
    samples: 1
    line:
      q_singular: [0.0, 0.5, -1.0, 0.3, 0.0, 0.0]
      direction: [0, 0, 0, 0, 1, 0]
      half_width_rad: [0.1, 0.1]
    durations: [1.2]
    base: {robot: puma560, singularity_model: numeric}
"""


def write(tmp_path, text=LINES):
    path = tmp_path / "lines.yaml"
    path.write_text(text)
    return path


def test_joint_waypoints_follow_the_forward_kinematics():
    q0 = [0.0, 0.5, 0.0, -0.4, 0.0, 0.85, 0.0]
    q1 = [0.2, 0.4, 0.1, 0.4, -0.1, 0.6, 0.3]
    sc = Scenario(
        name="jw", robot="iiwa14", q0=q0, joint_waypoints=[JointWaypoint(1.0, q1)], duration=1.2
    ).validate()
    loop = build_closed_loop(sc)
    traj, plant, frame = loop.trajectory, loop.control_plant, loop.frame
    ctx = plant.CreateDefaultContext()
    for t in (0.0, 0.37, 0.5, 1.0, 1.2):
        s = min_jerk(min(t, 1.0))
        plant.SetPositions(ctx, (1 - s) * np.array(q0) + s * np.array(q1))
        X = plant.CalcRelativeTransform(ctx, plant.world_frame(), frame)
        Xd = traj.GetPose(t)
        assert np.linalg.norm(Xd.translation() - X.translation()) < 2e-4  # m (25 ms knots)
        R_err = Xd.rotation().matrix().T @ X.rotation().matrix()
        assert np.arccos(np.clip((np.trace(R_err) - 1) / 2, -1, 1)) < 1e-3  # rad
    # the point at rest at both ends (orientation: piecewise slerp, as every pose trajectory)
    assert np.linalg.norm(traj.GetVelocity(0.0)[3:]) < 1e-9
    assert np.linalg.norm(traj.GetVelocity(1.2)[3:]) < 1e-9
    # the numeric model drives this PUMA-less run
    assert sc.singularity_model == "default" and loop.controller.singularity_names()[0] == "trans0"


def test_line_cases_are_placed_on_the_line(tmp_path):
    spec = load_sweep_spec(write(tmp_path))
    cases = expand_cases(spec)
    assert [c.params["family"] for c in cases] == ["iiwa_elbow"] * 3 + ["puma_wrist"]
    assert cases == expand_cases(load_sweep_spec(write(tmp_path)))  # deterministic
    for c in cases:
        p, sc = c.params, c.scenario
        q_s, q_a = np.array(p["q_singular"]), np.array(sc.q0)
        q_b = np.array(sc.joint_waypoints[0].q)
        d = (q_b - q_s) / p["line_half_width_rad"]
        assert np.linalg.norm(d) == pytest.approx(1.0)  # unit direction, h from the spec range
        assert np.allclose(q_a, q_s + p["start_fraction"] * p["line_half_width_rad"] * d)
        assert sc.singularity_model == "numeric"
    first = cases[0]
    assert first.params["start_exact"] and first.params["start_fraction"] == 0.0
    assert first.scenario.q0[3] == 0.0  # on q4 = 0: the jitter leaves joint 4 alone
    assert abs(cases[1].scenario.joint_waypoints[0].q[3]) > 0.09  # along q4 only


@pytest.mark.parametrize(
    "old, new, key",
    [
        (
            "      direction: [0, 0, 0, 2, 0, 0, 0]\n",
            "      direction: [0, 0, 0]\n",
            "line.direction",
        ),
        (
            "      direction: [0, 0, 0, 2, 0, 0, 0]\n",
            "      direction: [0, 0, 0, 0, 0, 0, 0]\n",
            "line.direction",
        ),
        (
            "      jitter_joints: [0, 1, 2, 4, 5, 6]\n",
            "      jitter_joints: [9]\n",
            "line.jitter_joints[0]",
        ),
        (
            "      half_width_rad: [0.1, 0.15]\n",
            "      half_width_rad: [0.3, 0.2]\n",
            "line.half_width",
        ),
        (
            "      start_fraction: [-1.0, 0.2]\n",
            "      start_fraction: [-2.0, 0.2]\n",
            "line.start_fr",
        ),
        ("      exact: 1\n", "      exact: 5\n", "line.exact"),
        ("      exact: 1\n", "      exact: 1\n      bogus: 2\n", "line.bogus"),
        (
            "    durations: [1.2]\n",
            "    durations: [1.2]\n    epsilons: [{elbow: 0.1}]\n",
            "epsilons",
        ),
        ("    durations: [1.2]\n", "    durations: [1.2]\n    postures: [down]\n", "postures"),
        ("{robot: iiwa14, ", "{robot: iiwa7, ", "base.robot"),
    ],
)
def test_bad_line_families_name_the_key(tmp_path, old, new, key):
    assert old in LINES
    path = write(tmp_path, LINES.replace(old, new, 1))
    with pytest.raises(ValueError) as info:
        load_sweep_spec(path)
    assert str(path) in str(info.value) and f"families[0].{key}" in str(info.value)


@pytest.mark.slow
def test_line_sweep_runs_and_passes_at_the_floors(tmp_path):
    spec = load_sweep_spec(write(tmp_path))
    out = tmp_path / "rows.jsonl"
    summary = run_sweep(expand_cases(spec), out, workers=1, quiet=True)
    rows = read_rows(out)
    assert len(rows) == 4 and summary.errors == 0
    for r in rows:
        assert r["passed"], (r["family"], r["failures"])
        assert r["metrics"]["max_orthogonal_error_m"] <= 0.002
        assert r["metrics"]["max_torque_step_ratio"] <= 0.05
        assert r["robot"] == ("iiwa14" if r["family"] == "iiwa_elbow" else "puma560")
    text = markdown_report(rows)
    assert "iiwa_elbow" in text and "puma_wrist" in text
    # the figures too (the success-vs-distance one needs each row's start distance)
    from drake_singular.experiments.sweep.report import (
        plot_metric_distributions,
        plot_success_vs_distance,
    )

    assert plot_success_vs_distance(rows, tmp_path / "s.png").stat().st_size > 1000
    assert plot_metric_distributions(rows, tmp_path / "d.png").stat().st_size > 1000
    assert get_robot("iiwa14").num_joints == 7
