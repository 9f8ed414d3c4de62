"""The paper's first experiment (Figs. 1–2): with J̄ the end-effector stays put while the
null space swings; with J⁺ the null-space torque moves it."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant

from drake_singular.experiments.nullspace_3r import (
    NullSpaceDemoController,
    make_planar_3r_plant,
    run_nullspace_3r,
    self_motion_posture,
)
from drake_singular.opspace import eval_opspace_terms
from drake_singular.robots import add_planar_3r

FIGURE_KEYS = {"max_ee_deviation_m", "null_space_swing_rad"}


@pytest.fixture(scope="module")
def results():
    return run_nullspace_3r(duration=5.0)


def test_dynamically_consistent_projector_holds_the_end_effector(results):
    dyn = results["dyn"]
    assert dyn["duration_s"] == pytest.approx(5.0)
    assert dyn["null_space_swing_rad"] >= 0.5
    assert dyn["max_ee_deviation_m"] <= 1e-4


def test_pseudo_inverse_projector_moves_the_end_effector(results):
    dyn, pinv = results["dyn"], results["pinv"]
    assert pinv["null_space_swing_rad"] >= 0.5  # a comparable null-space motion
    assert pinv["max_ee_deviation_m"] >= 50 * dyn["max_ee_deviation_m"]
    assert pinv["max_ee_deviation_m"] >= 1e-3  # millimetres, not round-off


@pytest.mark.parametrize("projector", ["dyn", "pinv"])
def test_logs_are_consistent(results, projector):
    run = results[projector]
    t, q, p_WE = run["t"], run["q"], run["p_WE"]
    assert q.shape == (len(t), 3) and p_WE.shape == (len(t), 3)
    assert np.all(np.diff(t) > 0) and t[0] == 0
    l1, l2, l3 = run["link_lengths"]
    np.testing.assert_allclose(run["link_lengths"], (0.6, 0.5, 0.4), atol=1e-12)
    # Planar forward kinematics from the logged q and link lengths = the logged p_WE.
    angles = np.cumsum(q, axis=1)
    lengths = np.array([l1, l2, l3])
    np.testing.assert_allclose(p_WE[:, 0], np.cos(angles) @ lengths, atol=1e-12)
    np.testing.assert_allclose(p_WE[:, 1], np.sin(angles) @ lengths, atol=1e-12)
    # Null-space coordinate φ = q1 + q2 + q3; the swing is its peak-to-peak.
    phi = q.sum(axis=1)
    assert run["null_space_swing_rad"] == pytest.approx(np.ptp(phi))
    deviation = np.linalg.norm(p_WE - run["p_WE_desired"], axis=1)
    assert run["max_ee_deviation_m"] == pytest.approx(deviation.max())
    np.testing.assert_allclose(p_WE[0], run["p_WE_desired"], atol=1e-12)
    # Physically sensible: the torques stay well inside the effort limits (no clamping).
    assert np.all(np.array(run["max_abs_actuation_Nm"]) < 0.5 * np.array(run["effort_limits_Nm"]))


def test_null_space_keeps_swinging_without_dissipation(results):
    # Γ₀ = −A∇V₀ has no damping: φ still swings over the last second as over the first.
    run = results["dyn"]
    t, phi = run["t"], run["q"].sum(axis=1)
    first, last = np.ptp(phi[t <= 1.5]), np.ptp(phi[t >= 3.5])
    assert last >= 0.5 * first and last >= 0.3


def test_posture_is_on_the_self_motion_manifold(results):
    run = results["dyn"]
    plant = make_planar_3r_plant()
    q0, q_post = run["q"][0], run["q_posture"]
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q_post)
    p_post = plant.GetFrameByName("ee").CalcPoseInWorld(context).translation()
    np.testing.assert_allclose(p_post, run["p_WE_desired"], atol=1e-12)
    assert q_post.sum() - q0.sum() == pytest.approx(run["config"]["posture_offset"])
    with pytest.raises(ValueError, match="out of reach"):
        self_motion_posture(plant, (0.0, 0.0, 0.0), np.pi)  # wrist 1.9 m out


def test_dyn_deviation_is_time_discretization(results):
    """Halving the plant's time step halves the J̄ deviation (first order in h)
    and leaves the J⁺ deviation (a physical coupling) unchanged."""
    coarse = run_nullspace_3r(duration=1.0, time_step=1e-3)
    fine = run_nullspace_3r(duration=1.0, time_step=5e-4)
    ratio = coarse["dyn"]["max_ee_deviation_m"] / fine["dyn"]["max_ee_deviation_m"]
    assert ratio == pytest.approx(2.0, rel=0.1)
    assert fine["pinv"]["max_ee_deviation_m"] == pytest.approx(
        coarse["pinv"]["max_ee_deviation_m"], rel=0.01
    )


# --- the controller on its own (no simulator) -----------------------------------------


def make_controller(plant, projector, q, **kwargs):
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    frame_E = plant.GetFrameByName("ee")
    args = dict(
        projector=projector,
        frame_E=frame_E,
        x_desired=frame_E.CalcPoseInWorld(context).translation()[:2],
        q_posture=np.asarray(q) + (0.3, -0.2, 0.5),
        kp=400.0,
        kv=40.0,
        k_posture=16.0,
    )
    args.update(kwargs)
    return NullSpaceDemoController(plant, **args)


@pytest.mark.parametrize("projector", ["dyn", "pinv"])
def test_controller_task_acceleration(projector):
    """At rest on the target, Γ accelerates the arm; with J̄ the point E not at all."""
    plant = make_planar_3r_plant()
    q = np.array([-0.3, 1.4, 1.3])
    controller = make_controller(plant, projector, q)
    context = controller.CreateDefaultContext()
    controller.GetInputPort("estimated_state").FixValue(context, np.r_[q, 0, 0, 0])
    Gamma = controller.GetOutputPort("actuation").Eval(context)
    # The same actuation on a cloned context (the plant context is cached per context).
    np.testing.assert_array_equal(
        controller.GetOutputPort("actuation").Eval(context.Clone()), Gamma
    )
    plant_context = plant.CreateDefaultContext()
    plant.SetPositions(plant_context, q)
    T = eval_opspace_terms(plant, plant_context, plant.GetFrameByName("ee"))
    vdot = np.linalg.solve(T.A, Gamma)
    task_acceleration = T.J[3:5] @ vdot  # J̇v = 0 at rest
    assert np.linalg.norm(vdot) > 1.0  # the null space is driven (rad/s²)
    if projector == "dyn":
        assert np.linalg.norm(task_acceleration) < 1e-10
    else:
        assert np.linalg.norm(task_acceleration) > 0.1  # m/s²


def test_controller_rejects_bad_arguments():
    plant = make_planar_3r_plant()
    q = (-0.3, 1.4, 1.3)
    with pytest.raises(ValueError, match="projector"):
        make_controller(plant, "svd", q)
    with pytest.raises(ValueError, match="kp"):
        make_controller(plant, "dyn", q, kp=-1.0)
    with pytest.raises(ValueError, match="q_posture"):
        make_controller(plant, "dyn", q, q_posture=(0.0, 0.0))
    with pytest.raises(ValueError, match="x_desired"):
        make_controller(plant, "dyn", q, x_desired=(0.0, 0.0, 0.0))
    unfinalized = MultibodyPlant(0.0)
    add_planar_3r(unfinalized)
    with pytest.raises(ValueError, match="finalized"):
        NullSpaceDemoController(
            unfinalized,
            frame_E=plant.GetFrameByName("ee"),
            x_desired=(0, 0),
            q_posture=q,
            kp=1.0,
            kv=1.0,
            k_posture=1.0,
        )


# --- command line ---------------------------------------------------------------------
