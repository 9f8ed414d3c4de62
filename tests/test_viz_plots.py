"""Figures: the scenario time history and the 3R null-space figure (paper Figs. 1/2)."""

from __future__ import annotations

import re

import matplotlib.image
import numpy as np
import pytest
from _sim_log import make_puma_log
from pydrake.multibody.plant import MultibodyPlant

from drake_singular import add_planar_3r
from drake_singular.viz import plots
from drake_singular.viz.plots import orientation_error, plot_nullspace_3r, plot_scenario


@pytest.fixture(scope="module")
def log():
    return make_puma_log()


@pytest.fixture
def captured(monkeypatch):
    """The figures the plot functions save, with their texts read before closing."""
    figures = []
    save = plots._save

    def spy(fig, path):
        figures.append(
            {
                "suptitle": fig._suptitle.get_text() if fig._suptitle else "",
                "titles": [ax.get_title() or ax.get_title(loc="left") for ax in fig.axes],
                "ylabels": [ax.get_ylabel() for ax in fig.axes],
                "legends": [ax.get_legend() is not None for ax in fig.axes],
                "n_axes": len(fig.axes),
            }
        )
        return save(fig, path)

    monkeypatch.setattr(plots, "_save", spy)
    return figures


def ink_fraction(path) -> float:
    """Fraction of pixels that are not (near) white."""
    image = matplotlib.image.imread(path)[..., :3]
    return float(np.mean(image.min(axis=2) < 0.9))


def planar_3r():
    plant = MultibodyPlant(0.0)
    add_planar_3r(plant)
    plant.Finalize()
    return plant, plant.CreateDefaultContext()


def link_lengths(plant, context) -> np.ndarray:
    """Link lengths read from the model: joint-to-joint distances at q = 0."""
    plant.SetPositions(context, np.zeros(3))
    points = [
        plant.GetBodyByName(name).EvalPoseInWorld(context).translation()
        for name in ("link1", "link2", "link3", "ee")
    ]
    return np.linalg.norm(np.diff(points, axis=0), axis=1)


def ik_2link(w, l1, l2):
    """Elbow-up planar IK of the first two links to the wrist point w (2,)."""
    c2 = (w @ w - l1**2 - l2**2) / (2 * l1 * l2)
    q2 = np.arccos(np.clip(c2, -1.0, 1.0))
    q1 = np.arctan2(w[1], w[0]) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    return q1, q2


def self_motion_run(drift_mm: float) -> dict:
    """A run that swings φ = q1+q2+q3 while the tip drifts by drift_mm·sin(πt/T) along x.

    The tip positions are Drake's forward kinematics of q.
    """
    plant, context = planar_3r()
    lengths = link_lengths(plant, context)
    t = np.linspace(0.0, 2.0, 201)
    p_held = np.array([0.6, 0.5, 0.0])
    q = []
    for tk in t:
        target = p_held[:2] + [1e-3 * drift_mm * np.sin(np.pi * tk / t[-1]), 0.0]
        phi = 0.4 + 0.5 * np.sin(2 * np.pi * tk)
        wrist = target - lengths[2] * np.array([np.cos(phi), np.sin(phi)])
        q1, q2 = ik_2link(wrist, lengths[0], lengths[1])
        q.append([q1, q2, phi - q1 - q2])
    q = np.array(q)
    p = []
    for qk in q:
        plant.SetPositions(context, qk)
        p.append(plant.GetBodyByName("ee").EvalPoseInWorld(context).translation())
    return {
        "t": t,
        "q": q,
        "p_WE": np.array(p),
        "p_WE_desired": p_held,
        "link_lengths": lengths,
    }


def test_scenario_figure(log, tmp_path, captured):
    path = plot_scenario(log, tmp_path / "scenario.png")
    assert path == tmp_path / "scenario.png"
    assert path.stat().st_size > 50_000
    image = matplotlib.image.imread(path)
    assert image.shape[:2] == (1320, 1100)  # 10 × 12 in at 110 dpi
    assert ink_fraction(path) > 0.02
    (figure,) = captured
    assert "wrist_pass_joint_space" in figure["suptitle"]
    assert "inverse_dynamics_controller" in figure["suptitle"]
    # Five panels plus the twin axis of the position error (mm).
    assert figure["n_axes"] == 6
    for label in figure["ylabels"]:
        assert re.search(r"\((m|mm|rad|–)[,)]", label), f"no unit in {label!r}"
    # Each panel has a legend (the twin axis shares the error panel's).
    assert sum(figure["legends"]) == 5
    # The error panel's title reports the measured peak errors of this log.
    position_mm = 1e3 * np.linalg.norm(log["p_WE"] - log["p_WE_desired"], axis=1).max()
    assert f"{position_mm:.3g} mm" in " ".join(figure["titles"])


def test_scenario_figure_names_a_missing_key(log, tmp_path):
    no_q = {k: v for k, v in log.items() if k != "q"}
    with pytest.raises(ValueError, match=r"\['q'\]"):
        plot_scenario(no_q, tmp_path / "x.png")
    with pytest.raises(ValueError, match="R_WE"):
        plot_scenario({**log, "R_WE": log["R_WE"][:10]}, tmp_path / "x.png")
    assert not (tmp_path / "x.png").exists()


def test_scenario_figure_reads_a_saved_npz(log, tmp_path):
    np.savez(tmp_path / "log.npz", **log)
    with np.load(tmp_path / "log.npz") as saved:
        path = plot_scenario(saved, tmp_path / "from_npz.png", title="saved log")
    assert ink_fraction(path) > 0.02


def test_orientation_error_is_the_rotation_angle():
    rng = np.random.default_rng(0)
    angles = np.array([0.0, 1e-9, 1e-4, 0.3, 2.0, np.pi - 1e-6])
    R_d = []
    R = []
    for angle in angles:
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        delta = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K
        base, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        base *= np.sign(np.linalg.det(base))
        R_d.append(base)
        R.append(base @ delta)
    np.testing.assert_allclose(orientation_error(np.array(R_d), np.array(R)), angles, atol=1e-12)


def test_nullspace_figure(tmp_path, captured):
    results = {"pinv": self_motion_run(drift_mm=25.0), "dyn": self_motion_run(drift_mm=0.0)}
    # The drawn tip (from q and the link lengths) is Drake's end effector.
    run = results["pinv"]
    tips = np.array([plots._posture_points(qk, run["link_lengths"])[-1] for qk in run["q"]])
    np.testing.assert_allclose(tips, run["p_WE"][:, :2], atol=1e-12)

    path = plot_nullspace_3r(results, tmp_path / "nullspace.png")
    assert path.stat().st_size > 40_000
    assert ink_fraction(path) > 0.02
    (figure,) = captured
    pinv_title, dyn_title = figure["titles"][:2]
    assert "pseudo-inverse" in pinv_title and "Fig. 1" in pinv_title
    assert "dynamically consistent" in dyn_title and "Fig. 2" in dyn_title
    assert "max end-effector deviation 25 mm" in pinv_title
    (dyn_mm,) = re.findall(r"deviation ([-+.0-9e]+) mm", dyn_title)
    assert float(dyn_mm) < 1e-6


def test_nullspace_figure_checks_its_input(tmp_path):
    run = self_motion_run(drift_mm=0.0)
    with pytest.raises(ValueError, match="dyn"):
        plot_nullspace_3r({"pinv": run}, tmp_path / "x.png")
    with pytest.raises(ValueError, match="link_lengths"):
        plot_nullspace_3r(
            {"pinv": run, "dyn": {k: v for k, v in run.items() if k != "link_lengths"}},
            tmp_path / "x.png",
        )
