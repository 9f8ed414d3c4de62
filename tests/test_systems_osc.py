"""systems.osc (and every baseline kind): same ports as ours, plain OSC where regular,
bounded at a lock.

The identities are checked without a simulator (FixValue the inputs, Eval the
outputs); one short closed-loop run per controller on a shortened elbow_wrist_exit
(paper Fig. 4: start at the elbow and wrist locks together, move inward along the
elbow's singular direction) records what each does there.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from _baselines import Q_REGULAR, V_REGULAR, desired_near, fixed_context, make, terms_at
from _robots import puma_dh
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RotationMatrix

from drake_singular.scenarios import load_scenario
from drake_singular.scenarios.controllers import CONTROLLERS
from drake_singular.scenarios.run import run_scenario
from drake_singular.systems.diffik import DiffIkController
from drake_singular.systems.osc import AdaptiveDampedOsc, DampedOsc, PinvOsc, TruncatedOsc

KINDS = tuple(k for k in CONTROLLERS if k != "singularity")
OSC_EXACT_WHEN_REGULAR = ("osc_pinv", "osc_adaptive_dls", "osc_truncated")
# Elbow and wrist locks together (the start of elbow_wrist_exit).
Q_LOCK = np.array([0.0, 0.3, puma_dh().q3_elbow_lock, 0.0, 0.0, 0.0])


def ports(system):
    return (
        {
            system.get_input_port(i).get_name(): system.get_input_port(i).size()
            for i in range(system.num_input_ports())
        },
        {
            system.get_output_port(i).get_name(): system.get_output_port(i).size()
            for i in range(system.num_output_ports())
        },
    )


def plain_osc_parts(terms, X_d, V_d, A_d, gains):
    """(Γ_plain, F*, Jᵀ-side force residual r) with Γ = Jᵀ Λ r + g, r = F* − J̇v + J A⁻¹ b,
    computed here from the definitions (Khatib 1987), not the library's."""
    R_err = RotationMatrix(X_d.rotation().matrix() @ terms.X_WE.rotation().matrix().T)
    aa = R_err.ToAngleAxis()
    e = np.r_[aa.angle() * aa.axis(), X_d.translation() - terms.X_WE.translation()]
    Kp = np.array([gains.kp_orientation] * 3 + [gains.kp_position] * 3)
    Kd = np.array([gains.kd_orientation] * 3 + [gains.kd_position] * 3)
    Fstar = A_d + Kd * (V_d - terms.V_WE) + Kp * e
    J, A = terms.J, terms.A
    Lam = np.linalg.inv(J @ np.linalg.inv(A) @ J.T)
    mu = np.linalg.inv(A) @ J.T @ Lam  # J̄
    mu = mu.T @ terms.b - Lam @ terms.Jdotv
    tau = J.T @ (Lam @ Fstar + mu) + terms.g
    r = Fstar - terms.Jdotv + J @ np.linalg.solve(A, terms.b)
    return tau, Fstar, r


# -- construction and ports --------------------------------------------------------------


@pytest.mark.parametrize("kind", KINDS)
def test_ports_match_ours(kind, baseline_setup):
    ours = make("singularity", baseline_setup)
    theirs = make(kind, baseline_setup)
    assert ports(theirs) == ports(ours)
    assert theirs.singularity_names() == ours.singularity_names()
    np.testing.assert_array_equal(theirs.epsilons(), ours.epsilons())


def test_registered_as_controller_kinds():
    assert set(KINDS) <= set(CONTROLLERS)
    assert set(KINDS) == {"osc_pinv", "osc_dls", "osc_adaptive_dls", "osc_truncated", "diffik"}


@pytest.mark.parametrize(
    "make_bad, match",
    [
        (lambda p, f: DampedOsc(p, f, damping=0.0), "damping"),
        (lambda p, f: DampedOsc(p, f, damping=float("nan")), "damping"),
        (lambda p, f: AdaptiveDampedOsc(p, f, sigma_threshold=-1.0), "sigma_threshold"),
        (lambda p, f: AdaptiveDampedOsc(p, f, max_damping="x"), "max_damping"),
        (lambda p, f: TruncatedOsc(p, f, sigma_threshold=0.0), "sigma_threshold"),
        (lambda p, f: PinvOsc(p, f, characteristic_length=-0.5), "characteristic_length"),
        (lambda p, f: DiffIkController(p, f, time_step=0.0), "time_step"),
        (lambda p, f: DiffIkController(p, f, kp=-1.0), "kp"),
        (lambda p, f: DiffIkController(p, f, effort_limits=[1.0] * 5), "effort_limits"),
    ],
)
def test_bad_arguments_raise_at_construction(make_bad, match, baseline_setup):
    _, plant, frame, _ = baseline_setup
    with pytest.raises(ValueError, match=match):
        make_bad(plant, frame)


# -- the math ---------------------------------------------------------------------------


# -- at a regular configuration ------------------------------------------------------------


@pytest.mark.parametrize("kind", ("singularity",) + OSC_EXACT_WHEN_REGULAR)
def test_regular_configuration_torque_is_plain_osc(kind, baseline_setup):
    scenario, plant, frame, limits = baseline_setup
    ctrl = make(kind, baseline_setup)
    terms = terms_at(plant, frame, Q_REGULAR, V_REGULAR)
    X_d, V_d, A_d = desired_near(terms.X_WE)
    ctx = fixed_context(ctrl, np.r_[Q_REGULAR, V_REGULAR], X_d, V_d, A_d)
    tau = ctrl.GetOutputPort("actuation").Eval(ctx)
    expected, _, _ = plain_osc_parts(terms, X_d, V_d, A_d, scenario.gains)
    assert np.all(np.abs(expected) < limits)  # nothing clipped, so the identity is exact
    np.testing.assert_allclose(tau, expected, rtol=0, atol=1e-6)
    assert not np.any(ctrl.GetOutputPort("actuation_clipped").Eval(ctx))
    assert not np.any(ctrl.GetOutputPort("singularity_active").Eval(ctx))


def test_dls_regular_configuration_within_the_damping_bound(baseline_setup):
    """Λ_dls = S (M + λ² I)⁻¹ S differs from the exact S M⁻¹ S by at most
    λ²/(m_min (m_min + λ²)) in norm (M = S J A⁻¹ Jᵀ S, eigenvalues mᵢ), so

        |Γ_dls − Γ_osc| ≤ σ_max(S J) · λ²/(m_min(m_min + λ²)) · (|S r| + k_null |S J v|)

    with r = F* − J̇v + J A⁻¹ b (the null-space damping term is k_null Jᵀ ΔΛ J v)."""
    scenario, plant, frame, _ = baseline_setup
    ctrl = make("osc_dls", baseline_setup)
    lam2 = ctrl.damping() ** 2
    terms = terms_at(plant, frame, Q_REGULAR, V_REGULAR)
    X_d, V_d, A_d = desired_near(terms.X_WE)
    ctx = fixed_context(ctrl, np.r_[Q_REGULAR, V_REGULAR], X_d, V_d, A_d)
    tau = ctrl.GetOutputPort("actuation").Eval(ctx)
    expected, _, r = plain_osc_parts(terms, X_d, V_d, A_d, scenario.gains)
    L = ctrl.characteristic_length()
    S = np.diag([L] * 3 + [1.0] * 3)
    M = S @ terms.J @ np.linalg.solve(terms.A, terms.J.T) @ S
    m_min = np.linalg.eigvalsh(M)[0]
    delta = lam2 / (m_min * (m_min + lam2))
    sigma_max = np.linalg.norm(S @ terms.J, 2)
    bound = (
        sigma_max
        * delta
        * (np.linalg.norm(S @ r) + scenario.gains.kd_null * np.linalg.norm(S @ terms.J @ V_REGULAR))
    )
    err = np.linalg.norm(tau - expected)
    assert err <= bound
    assert err > 1e-3 * bound  # the damping really acts (it is not the exact inverse)
    # And the damped formula itself, to round-off.
    Lam = S @ np.linalg.inv(M + lam2 * np.eye(6)) @ S
    J, A = terms.J, terms.A
    exact_dls = (
        J.T @ Lam @ r
        - scenario.gains.kd_null * (A @ V_REGULAR - J.T @ Lam @ J @ V_REGULAR)
        + terms.g
    )
    np.testing.assert_allclose(tau, exact_dls, rtol=0, atol=1e-9)


# -- at the exact elbow + wrist lock ---------------------------------------------------------


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("v", [np.zeros(6), 0.05 * np.ones(6)], ids=["at_rest", "moving"])
def test_exact_singularity_actuation_finite_within_limits(kind, v, baseline_setup):
    _, plant, frame, limits = baseline_setup
    ctrl = make(kind, baseline_setup)
    terms = terms_at(plant, frame, Q_LOCK, v)
    s = ctrl.GetOutputPort  # noqa: E731
    # Ask for motion along the lost elbow direction (inward) and about the lost wrist axis.
    ctx0 = fixed_context(ctrl, np.r_[Q_LOCK, v], terms.X_WE, np.zeros(6), np.zeros(6))
    d = s("singular_directions").Eval(ctx0).reshape(-1, 6)
    u_elbow, u_wrist = d[0, 3:], d[2, :3]
    X_d = RigidTransform(
        RotationMatrix(AngleAxis(0.05, u_wrist)) @ terms.X_WE.rotation(),
        terms.X_WE.translation() - 0.02 * u_elbow,
    )
    V_d = np.r_[0.1 * u_wrist, -0.05 * u_elbow]
    ctx = fixed_context(ctrl, np.r_[Q_LOCK, v], X_d, V_d, np.r_[0.2 * u_wrist, -0.1 * u_elbow])
    if kind == "diffik":
        ik = ctrl.GetSubsystemByName("diff_ik_integrator")
        ik.SetPositions(ctrl.GetMutableSubsystemContext(ik, ctx), Q_LOCK)
    tau = s("actuation").Eval(ctx)
    assert np.all(np.isfinite(tau))
    assert np.all(np.abs(tau) <= limits)
    np.testing.assert_allclose(s("singularity_active").Eval(ctx), [1.0, 0.0, 1.0])
    np.testing.assert_allclose(s("singularity_measures").Eval(ctx)[[0, 2]], 0.0, atol=1e-12)
    assert s("input_fault").Eval(ctx)[0] == 0.0


# -- closed loop on a shortened Fig. 4 scenario ---------------------------------------------------

SHORT_DISTANCE = 0.0375  # m inward along the elbow direction, in 0.5 s (the full run's speed)


def shortened_exit():
    sc = load_scenario("elbow_wrist_exit")
    wp = dataclasses.replace(sc.waypoints[0], time=0.5, distance=-SHORT_DISTANCE)
    return dataclasses.replace(sc, name="elbow_wrist_exit_short", waypoints=[wp], duration=0.8)


@pytest.fixture(scope="module")
def short_runs():
    sc = shortened_exit()
    return {kind: run_scenario(sc, controller=kind).metrics for kind in ("singularity",) + KINDS}


@pytest.mark.slow
@pytest.mark.parametrize("kind", ("singularity",) + KINDS)
def test_short_exit_finite_and_within_limits(kind, short_runs):
    m = short_runs[kind]
    assert not m["nan"]
    assert m["max_torque_ratio"] <= 1.0 + 1e-12
    assert m["sim_time_s"] == pytest.approx(0.8)


@pytest.mark.slow
def test_short_exit_ours_leaves_both_locks(short_runs):
    m = short_runs["singularity"]
    assert m["singularities_entered"] == ["elbow", "wrist"]
    assert m["final_active"] == []
    assert m["final_measures"]["elbow"] < -0.2  # posture "up": s_e < 0, out of ε = 0.04
    assert m["max_orthogonal_error_m"] < 1e-3
    assert m["final_position_error_m"] < 1e-5
    assert m["max_torque_step_ratio"] < 0.05


@pytest.mark.slow
@pytest.mark.parametrize("kind", ("osc_pinv", "osc_dls", "osc_adaptive_dls", "osc_truncated"))
def test_short_exit_osc_baselines_stay_at_the_lock(kind, short_runs):
    """At the exact elbow lock Jᵀu = 0 for the lost direction u: whatever Λ does with
    the force along u, no torque results, and the commanded motion (which is along u)
    never starts. Measured (drake 1.51): the arm does not move (|v| < 1e-13 rad/s)."""
    m = short_runs[kind]
    assert m["final_position_error_m"] == pytest.approx(SHORT_DISTANCE, rel=1e-3)
    assert "elbow" in m["final_active"] and "wrist" in m["final_active"]
    assert abs(m["final_measures"]["elbow"]) < 1e-6
    assert m["max_joint_speed_rad_s"] < 1e-6
    # ... and the error it cannot correct is all along the lost direction.
    assert m["max_orthogonal_error_m"] < 1e-9


@pytest.mark.slow
def test_short_exit_diffik_leaves_with_a_torque_jump(short_runs):
    """Drake's differential IK stalls at the lock (α → 0) and then, when round-off lets
    the QP find a solution, its joint command jumps: measured a 97 % (of the limit)
    torque step and 6.3 mm of orthogonal error; it does leave both locks."""
    m, ours = short_runs["diffik"], short_runs["singularity"]
    assert m["final_active"] == []
    assert m["max_torque_step_ratio"] > 0.5
    assert m["max_torque_step_ratio"] > 10 * ours["max_torque_step_ratio"]
    assert m["max_orthogonal_error_m"] > 5 * ours["max_orthogonal_error_m"]
