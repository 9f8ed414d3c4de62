"""Identities of operational-space dynamics (Khatib 1987; Chang & Khatib 1995 eqs. 3–4).

Checked on the PUMA 560 at random regular configurations (task: the spatial velocity
of the origin of ``link6``, the wrist centre) and on the 3R arm with a redundant 2-D
position task, against Drake's own kinematics and forward dynamics.

For a square, invertible J (the PUMA's full 6-D task) J̄ = J⁺ = J⁻¹ and both null-space
projectors vanish, so there is nothing to decouple; the projector tests use redundant
tasks: the PUMA wrist-centre position (3×6), the PUMA task with one rotational row
deleted (5×6, the shape of a reduced Jacobian at a singularity) and the 3R position
(2×3).
"""

from __future__ import annotations

import numpy as np
import pytest
from _robots import puma_factors
from pydrake.multibody.tree import MultibodyForces

from drake_singular.opspace import (
    Task,
    dynamically_consistent_inverse,
    eval_opspace_terms,
    lambda_,
    mu,
    null_space_projector,
    osc_torques,
    p_gravity,
    pinv_null_space_projector,
    prioritized_torques,
)
from drake_singular.robots import joint_effort_limits

NUM_SAMPLES = 120
SEED = 1995

# Redundant sub-tasks of the PUMA's 6-D task (rows of [ω; v]).
PUMA_TASKS = {
    "position": slice(3, 6),  # wrist-centre position, 3×6
    "five_rows": slice(1, 6),  # ω_x deleted, 5×6
}


def test_actuators_are_in_joint_order(puma_plant, planar_3r_plant):
    for plant in (puma_plant, planar_3r_plant):
        B = plant.MakeActuationMatrix()
        assert np.array_equal(B, np.eye(plant.num_velocities())), "actuators in joint order"


def forward_dynamics(plant, context, Gamma):
    """v̇ from Drake's own forward dynamics with the actuation input fixed to Γ."""
    limits = np.array(joint_effort_limits(plant))
    # Drake clamps actuation at the effort limits; a clamped sample would not test anything.
    assert np.all(np.abs(Gamma) < limits), f"Γ = {Gamma} exceeds the effort limits {limits}"
    plant.get_actuation_input_port().FixValue(context, Gamma)
    return plant.get_generalized_acceleration_output_port().Eval(context).copy()


def rel(a, b):
    return np.linalg.norm(a) / np.linalg.norm(b)


@pytest.fixture(scope="module")
def puma_samples(puma_plant, puma_dh):
    """NUM_SAMPLES regular configurations within the joint limits, with random velocities."""
    rng = np.random.default_rng(SEED)
    lower, upper = puma_plant.GetPositionLowerLimits(), puma_plant.GetPositionUpperLimits()
    context = puma_plant.CreateDefaultContext()
    frame_E = puma_plant.GetFrameByName("link6")
    samples = []
    while len(samples) < NUM_SAMPLES:
        q = rng.uniform(lower, upper)
        s_e, s_o, s_w = puma_factors(q, puma_dh)
        if abs(s_w) < 0.1 or abs(s_e) < 0.05 or abs(s_o) < 0.05:
            continue
        v = rng.normal(scale=0.5, size=6)
        puma_plant.SetPositions(context, q)
        puma_plant.SetVelocities(context, v)
        samples.append((q, v, eval_opspace_terms(puma_plant, context, frame_E)))
    return samples


def test_samples_are_regular_with_the_factored_determinant(puma_samples, puma_dh):
    # Drake's rows are [ω; v], the toolbox's [v; ω]: three row swaps flip the sign.
    for q, _, T in puma_samples:
        s_e, s_o, s_w = puma_factors(q, puma_dh)
        expected = -puma_dh.a2 * s_e * s_o * s_w
        assert abs(expected) > puma_dh.a2 * 0.05 * 0.05 * 0.1
        assert np.linalg.det(T.J) == pytest.approx(expected, rel=1e-9)


def test_jbar_is_a_right_inverse(puma_samples):
    for _, _, T in puma_samples:
        for rows in [slice(0, 6), *PUMA_TASKS.values()]:
            J = T.J[rows]
            Jbar = dynamically_consistent_inverse(J, T.A)
            np.testing.assert_allclose(J @ Jbar, np.eye(J.shape[0]), rtol=0, atol=1e-9)


def test_lambda_is_symmetric_positive_definite(puma_samples):
    for _, _, T in puma_samples:
        Lambda = lambda_(T.J, T.A)
        scale = np.linalg.norm(Lambda)
        assert np.linalg.norm(Lambda - Lambda.T) <= 1e-12 * scale
        assert np.linalg.eigvalsh(0.5 * (Lambda + Lambda.T)).min() > 0
        inv_lambda = T.J @ np.linalg.solve(T.A, T.J.T)
        np.testing.assert_allclose(Lambda @ inv_lambda, np.eye(6), rtol=0, atol=1e-9)


def test_full_task_leaves_no_null_space(puma_samples):
    # With J square and invertible, J̄ = J⁺ = J⁻¹ and both projectors are zero.
    for _, _, T in puma_samples:
        assert np.abs(null_space_projector(T.J, T.A)).max() < 1e-9
        assert np.abs(pinv_null_space_projector(T.J)).max() < 1e-9


@pytest.mark.parametrize("task", PUMA_TASKS)
def test_dynamically_consistent_null_space_causes_no_task_acceleration(puma_samples, task):
    rng = np.random.default_rng(SEED + 1)
    worst = 0.0
    for _, _, T in puma_samples:
        J = T.J[PUMA_TASKS[task]]
        Gamma0 = rng.normal(size=6)
        NT = null_space_projector(J, T.A)
        worst = max(
            worst, rel(J @ np.linalg.solve(T.A, NT @ Gamma0), J @ np.linalg.solve(T.A, Gamma0))
        )
    assert worst <= 1e-9


@pytest.mark.parametrize("task", PUMA_TASKS)
def test_pseudo_inverse_null_space_disturbs_the_task(puma_samples, task):
    # Measured (seed 1995, 120 configurations): smallest worst-case ratio 3.1e-3
    # (position) and 1.8e-3 (five rows), medians 8.4e-3 and 2.7e-2; J̄: ≤ 7e-15.
    ratios = []
    for _, _, T in puma_samples:
        J = T.J[PUMA_TASKS[task]]
        J_Ainv = np.linalg.solve(T.A, J.T).T
        # Worst case over Γ₀: the operator norm of Γ₀ ↦ J A⁻¹ Nᵀ Γ₀, relative to J A⁻¹.
        ratios.append(
            np.linalg.norm(J_Ainv @ pinv_null_space_projector(J), 2) / np.linalg.norm(J_Ainv, 2)
        )
        dyn = np.linalg.norm(J_Ainv @ null_space_projector(J, T.A), 2) / np.linalg.norm(J_Ainv, 2)
        assert dyn <= 1e-9
    assert min(ratios) >= 1e-3, f"min {min(ratios):.3g}, median {np.median(ratios):.3g}"


def test_closed_loop_full_task_follows_f_star(puma_plant, puma_samples):
    """Γ = Jᵀ(Λ F* + μ + p) through Drake's forward dynamics gives J v̇ + J̇v = F*."""
    rng = np.random.default_rng(SEED + 2)
    context = puma_plant.CreateDefaultContext()
    for q, v, T in puma_samples:
        puma_plant.SetPositions(context, q)
        puma_plant.SetVelocities(context, v)
        F_star = rng.normal(scale=0.2, size=6)  # rad/s², m/s²
        Lambda = lambda_(T.J, T.A)
        Jbar = dynamically_consistent_inverse(T.J, T.A, Lambda=Lambda)
        Gamma = T.J.T @ (
            Lambda @ F_star
            + mu(T.J, T.A, T.b, T.Jdotv, Lambda=Lambda, Jbar=Jbar)
            + p_gravity(T.J, T.A, T.g, Jbar=Jbar)
        )
        vdot = forward_dynamics(puma_plant, context, Gamma)
        assert rel(T.J @ vdot + T.Jdotv - F_star, F_star) <= 1e-8
        # Consistency with Drake's inverse dynamics: A v̇ + b + g = Γ.
        tau_id = puma_plant.CalcInverseDynamics(context, vdot, MultibodyForces(puma_plant)) + T.g
        assert rel(tau_id - Gamma, Gamma) <= 1e-10


def _closed_loop_with_null_torque(plant, context, q, v, T, rows, projector, F_star, Gamma0):
    J, Jdotv = T.J[rows], T.Jdotv[rows]
    Lambda = lambda_(J, T.A)
    Jbar = dynamically_consistent_inverse(J, T.A, Lambda=Lambda)
    NT = (
        null_space_projector(J, T.A, Jbar=Jbar)
        if projector == "dyn"
        else (pinv_null_space_projector(J))
    )
    Gamma = (
        J.T
        @ (
            Lambda @ F_star
            + mu(J, T.A, T.b, Jdotv, Lambda=Lambda, Jbar=Jbar)
            + p_gravity(J, T.A, T.g, Jbar=Jbar)
        )
        + NT @ Gamma0
    )
    plant.SetPositions(context, q)
    plant.SetVelocities(context, v)
    vdot = forward_dynamics(plant, context, Gamma)
    return rel(J @ vdot + Jdotv - F_star, F_star), vdot


@pytest.mark.parametrize("task", PUMA_TASKS)
def test_closed_loop_redundant_task_ignores_null_space_torque(puma_plant, puma_samples, task):
    rng = np.random.default_rng(SEED + 3)
    context = puma_plant.CreateDefaultContext()
    rows = PUMA_TASKS[task]
    errors = {"dyn": [], "pinv": []}
    for q, v, T in puma_samples:
        m = T.J[rows].shape[0]
        F_star = rng.normal(scale=0.2, size=m)
        Gamma0 = rng.normal(scale=2.0, size=6)  # N·m
        for projector in errors:
            err, _ = _closed_loop_with_null_torque(
                puma_plant, context, q, v, T, rows, projector, F_star, Gamma0
            )
            errors[projector].append(err)
    assert max(errors["dyn"]) <= 1e-8  # measured ≤ 3e-13
    # The same torque through the pseudo-inverse projector accelerates the task: measured
    # relative task-acceleration error median 1.5e-2 (position), 0.44 (five rows).
    assert np.median(errors["pinv"]) >= 5e-3, f"median {np.median(errors['pinv']):.3g}"


# --- 3R arm, 2-D position task (redundant by one) ------------------------------------


@pytest.fixture(scope="module")
def arm3r_samples(planar_3r_plant):
    rng = np.random.default_rng(SEED + 4)
    context = planar_3r_plant.CreateDefaultContext()
    frame_E = planar_3r_plant.GetFrameByName("ee")
    samples = []
    while len(samples) < NUM_SAMPLES:
        q = rng.uniform(-np.pi, np.pi, size=3)
        v = rng.normal(scale=1.0, size=3)
        planar_3r_plant.SetPositions(context, q)
        planar_3r_plant.SetVelocities(context, v)
        T = eval_opspace_terms(planar_3r_plant, context, frame_E)
        # Reject near the stretched/folded singularities of the x-y task.
        if np.linalg.svd(T.J[3:5], compute_uv=False).min() < 0.05:
            continue
        samples.append((q, v, T))
    return samples


XY = slice(3, 5)  # rows v_x, v_y of [ω; v]


def test_3r_task_jacobian_is_the_xy_position_jacobian(arm3r_samples):
    for _, _, T in arm3r_samples:
        assert T.J.shape == (6, 3)
        # The arm moves in the x-y plane: no v_z, and ω only about z.
        assert np.abs(T.J[[0, 1, 5]]).max() < 1e-12
        np.testing.assert_allclose(T.J[2], np.ones(3), atol=1e-12)


def test_3r_identities_and_non_trivial_null_space(arm3r_samples):
    rng = np.random.default_rng(SEED + 5)
    pinv_ratios = []
    for _, _, T in arm3r_samples:
        J = T.J[XY]
        Jbar = dynamically_consistent_inverse(J, T.A)
        np.testing.assert_allclose(J @ Jbar, np.eye(2), rtol=0, atol=1e-9)
        Lambda = lambda_(J, T.A)
        assert np.linalg.norm(Lambda - Lambda.T) <= 1e-12 * np.linalg.norm(Lambda)
        assert np.linalg.eigvalsh(Lambda).min() > 0
        NT = null_space_projector(J, T.A, Jbar=Jbar)
        # A projector of rank n − m = 1: the null space is one-dimensional, not trivial.
        np.testing.assert_allclose(NT @ NT, NT, atol=1e-9)
        assert np.trace(NT) == pytest.approx(1.0, abs=1e-9)
        assert np.linalg.matrix_rank(NT, tol=1e-6) == 1
        # N = I − J̄J maps joint velocities into ker J (self-motion).
        np.testing.assert_allclose(J @ NT.T, 0, atol=1e-9)
        Gamma0 = rng.normal(size=3)
        J_Ainv = np.linalg.solve(T.A, J.T).T
        assert rel(J_Ainv @ NT @ Gamma0, J_Ainv @ Gamma0) <= 1e-9
        pinv_ratios.append(
            np.linalg.norm(J_Ainv @ pinv_null_space_projector(J), 2) / np.linalg.norm(J_Ainv, 2)
        )
    # Measured: min 3.8e-2, median 0.75.
    assert min(pinv_ratios) >= 1e-2, f"min {min(pinv_ratios):.3g}"


def test_3r_closed_loop_ignores_null_space_torque(planar_3r_plant, arm3r_samples):
    rng = np.random.default_rng(SEED + 6)
    context = planar_3r_plant.CreateDefaultContext()
    errors = {"dyn": [], "pinv": []}
    for q, v, T in arm3r_samples:
        assert np.abs(T.g).max() < 1e-12  # horizontal plane
        F_star = rng.normal(scale=1.0, size=2)
        Gamma0 = rng.normal(scale=2.0, size=3)
        for projector in errors:
            err, vdot = _closed_loop_with_null_torque(
                planar_3r_plant, context, q, v, T, XY, projector, F_star, Gamma0
            )
            errors[projector].append(err)
            if projector == "dyn":
                # The null-space torque does move the arm: v̇ differs from the task-only one.
                _, vdot0 = _closed_loop_with_null_torque(
                    planar_3r_plant, context, q, v, T, XY, projector, F_star, 0 * Gamma0
                )
                assert np.linalg.norm(vdot - vdot0) > 1e-3
    assert max(errors["dyn"]) <= 1e-8  # measured ≤ 2e-13
    # Measured: median 5.7, min 3.8e-2 (relative to ‖F*‖ with ‖Γ₀‖ ≈ 3.5 N·m).
    assert min(errors["pinv"]) >= 1e-2, f"min {min(errors['pinv']):.3g}"


# ------------------------------------------------------------------ prioritized_torques
def _vdot(T, Gamma):
    """v̇ = A⁻¹(Γ − b) for torques Γ with gravity excluded (A v̇ + b = Γ)."""
    return np.linalg.solve(T.A, Gamma - T.b)


def test_one_task_hierarchy_is_osc(puma_samples):
    rng = np.random.default_rng(SEED)
    for _, _, T in puma_samples[:30]:
        xdd = rng.normal(size=6)
        G = prioritized_torques(T.A, T.b, [Task(T.J, xdd, T.Jdotv)])
        np.testing.assert_allclose(
            G, osc_torques(T.A, T.b, T.J, xdd, T.Jdotv), rtol=1e-9, atol=1e-9
        )
        Lam = lambda_(T.J, T.A)
        expected = T.J.T @ (Lam @ xdd + mu(T.J, T.A, T.b, T.Jdotv, Lambda=Lam))
        np.testing.assert_allclose(G, expected, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(T.J @ _vdot(T, G) + T.Jdotv, xdd, rtol=0, atol=1e-9)


@pytest.mark.parametrize("upper, lower", [("position", "orientation"), ("position", "full")])
def test_the_lower_task_does_not_disturb_the_upper_one(puma_samples, upper, lower):
    rows = {"position": slice(3, 6), "orientation": slice(0, 3), "full": slice(0, 6)}
    u, lo = rows[upper], rows[lower]
    rng = np.random.default_rng(SEED)
    for _, _, T in puma_samples[:30]:
        x1, x2 = rng.normal(size=3), rng.normal(size=lo.stop - lo.start)
        t1 = Task(T.J[u], x1, T.Jdotv[u])
        t2 = Task(T.J[lo], x2, T.Jdotv[lo], rcond=1e-12 if lower == "full" else 0.0)
        G1 = prioritized_torques(T.A, T.b, [t1])
        G12 = prioritized_torques(T.A, T.b, [t1, t2])
        Gamma2 = G12 - G1  # what the lower level adds: N₁ᵀ Γ₂
        J1, Ainv = T.J[u], np.linalg.inv(T.A)
        scale = np.linalg.norm(J1 @ Ainv) * np.linalg.norm(Gamma2)
        assert np.linalg.norm(J1 @ Ainv @ Gamma2) <= 1e-9 * max(scale, 1.0)
        # the upper task is realized exactly, whatever the lower one asks
        np.testing.assert_allclose(J1 @ _vdot(T, G12) + T.Jdotv[u], x1, rtol=0, atol=1e-9)
        if lower == "orientation":  # 3 + 3 rows of a regular J: both are realized
            np.testing.assert_allclose(T.J[lo] @ _vdot(T, G12) + T.Jdotv[lo], x2, rtol=0, atol=1e-8)
        else:  # the 6-D lower task gets only what is left: its position rows stay x1
            xdd = T.J @ _vdot(T, G12) + T.Jdotv
            np.testing.assert_allclose(xdd[u], x1, rtol=0, atol=1e-9)
