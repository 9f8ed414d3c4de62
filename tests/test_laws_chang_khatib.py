"""laws.chang_khatib.singularity_torques, one tick at a time on the PUMA's plant terms.

Dynamics (opspace): A v̇ + b = τ − g (g the gravity torque the law compensates), so the
realized task acceleration of a torque τ is ẍ = J A⁻¹(τ − g − b) + J̇v.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RotationMatrix

from drake_singular.laws.chang_khatib import (
    ControllerGains,
    StrategyConfig,
    desired_task_acceleration,
    singularity_torques,
)
from drake_singular.opspace import eval_opspace_terms
from drake_singular.singularities import reduced_jacobian

NO_LIMITS = np.full(6, 1e6)  # N·m: nothing is clipped
Q_REGULAR = np.array([0.2, 0.5, -0.6, 0.3, 0.9, 0.2])  # far outside every ε
V = np.array([0.1, -0.2, 0.15, 0.3, -0.1, 0.2])


def _tick(puma, q, v, *, limits=NO_LIMITS, offset=0.004, gains=None):
    """(terms, singularities, F*, result) of one tick towards a pose ``offset`` away."""
    ctx = puma.context(q, v)
    terms = eval_opspace_terms(puma.plant, ctx, puma.frame)
    sings = puma.model.analyze(puma.plant, ctx, v)
    X = terms.X_WE
    R = RotationMatrix(AngleAxis(5 * offset, [0.6, 0.0, 0.8])) @ X.rotation()
    X_d = RigidTransform(R, X.translation() + offset * np.array([0.5, -0.75, 0.4]))
    V_d = np.array([0.05, -0.02, 0.03, 0.02, 0.01, -0.03])
    A_d = np.array([0.1, 0.2, -0.1, 0.3, -0.2, 0.1])
    config = StrategyConfig(gains=gains or ControllerGains(), dt=1e-3)
    held = np.zeros((len(sings), 3))
    result = singularity_torques(
        terms, v, sings, X_d, V_d, A_d, held, config, puma.model.type1_targets, limits
    )
    _, Fstar = desired_task_acceleration(terms, X_d, V_d, A_d, config.gains)
    return terms, sings, Fstar, result


def _task_acceleration(terms, tau):
    vdot = np.linalg.solve(terms.A, tau - terms.g - terms.b)
    return terms.J @ vdot + terms.Jdotv


def test_outside_every_neighbourhood_it_is_plain_osc(puma):
    terms, sings, Fstar, r = _tick(puma, Q_REGULAR, V)
    assert all(abs(s.measure) > s.epsilon for s in sings)
    np.testing.assert_array_equal(r.weights, 0.0)
    np.testing.assert_array_equal(r.active, 0.0)
    J, A = terms.J, terms.A
    Ainv = np.linalg.inv(A)
    Lam = np.linalg.inv(J @ Ainv @ J.T)
    mu = Lam @ J @ Ainv @ terms.b - Lam @ terms.Jdotv  # J̄ᵀb − ΛJ̇v
    expected = J.T @ (Lam @ Fstar + mu) + terms.g
    np.testing.assert_allclose(r.tau, expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(_task_acceleration(terms, r.tau), Fstar, rtol=0, atol=1e-9)
    assert r.finite and not np.any(r.clipped)


def test_at_the_elbow_lock_the_kept_rows_follow_f_star(puma, configs):
    q = np.array(configs["elbow"][0])
    terms, sings, Fstar, r = _tick(puma, q, V)
    S = {s.name: s for s in sings}
    assert S["elbow"].measure == pytest.approx(0.0, abs=1e-12)
    i = [s.name for s in sings].index("elbow")
    assert r.weights[i] == 1.0 and r.active[i] == 1.0
    assert all(r.weights[j] == 0.0 for j in range(len(sings)) if j != i)
    _, E, _ = reduced_jacobian(terms.J, [S["elbow"].direction], [S["elbow"].kind])
    assert E.shape == (6, 5)
    xdd = _task_acceleration(terms, r.tau)
    # the five kept rows realize F* exactly; the lost row is left to the elbow's own task
    np.testing.assert_allclose(E.T @ xdd, E.T @ Fstar, rtol=0, atol=1e-9)
    assert r.finite and not np.any(r.clipped)


@pytest.mark.parametrize(
    "name",
    ["elbow", "overhead", "wrist", "elbow+wrist", "elbow+overhead", "overhead+wrist", "all_three"],
)
@pytest.mark.parametrize("v_scale", [0.0, 1.0, 20.0])
def test_exact_locks_give_finite_torques_clipped_to_the_limits(puma, configs, name, v_scale):
    limits = np.array([97.6, 186.4, 89.4, 24.2, 20.1, 21.3])
    q = np.array(configs[name][0])
    _, _, _, r = _tick(puma, q, v_scale * V, limits=limits, offset=0.3)
    for x in (r.tau, r.tau_unclipped, r.measures, r.weights, r.directions, r.held):
        assert np.all(np.isfinite(x))
    assert r.finite
    assert np.all(np.abs(r.tau) <= limits)
    np.testing.assert_array_equal(r.tau, np.clip(r.tau_unclipped, -limits, limits))
    np.testing.assert_array_equal(r.clipped, (np.abs(r.tau_unclipped) > limits).astype(float))
    assert set(np.flatnonzero(r.active)) >= {
        [s for s in ("elbow", "overhead", "wrist")].index(x) for x in configs[name][1]
    }


def _held_after_one_tick(puma, q, v):
    """The wrist's held direction after one tick holding the current pose (V_d = 0), the
    held one being the current c; and c."""
    ctx = puma.context(q, v)
    terms = eval_opspace_terms(puma.plant, ctx, puma.frame)
    sings = puma.model.analyze(puma.plant, ctx, v)
    i = [s.name for s in sings].index("wrist")
    held = np.array([s.axis if s.type == 2 else np.zeros(3) for s in sings])
    config = StrategyConfig(dt=1e-3)
    zero = np.zeros(6)
    r = singularity_torques(
        terms, v, sings, terms.X_WE, zero, zero, held, config, puma.model.type1_targets, NO_LIMITS
    )
    assert r.weights[i] == 1.0 and r.finite
    return r.held[i], sings[i].axis, terms.J


def test_the_arms_rotation_of_the_hand_turns_the_wrists_lost_direction(puma):
    """At the wrist lock with nothing commanded, the arm joints' rotation of the hand
    (which has a part along the lost direction c the wrist cannot take back) turns c
    towards the plane ⟂ it, by max_turn_rate·dt a tick; the wrist's own rates do not."""
    q = np.array([0.3, -0.4, 0.5, 0.7, 0.0, -0.2])  # q5 = 0, elbow and overhead far
    step = ControllerGains().max_turn_rate * 1e-3  # rad per tick
    arm = np.array([0.4, -0.3, 0.5, 0.0, 0.0, 0.0])  # rad/s
    held, c, J = _held_after_one_tick(puma, q, arm)
    w = J[:3] @ arm
    w /= np.linalg.norm(w)
    assert abs(c @ w) > 0.2  # the arm rotates the hand along c
    assert np.arccos(min(held @ c, 1.0)) == pytest.approx(step, rel=1e-9)
    assert abs(held @ w) < abs(c @ w) - 0.3 * step  # turned away from the rotation
    wrist = np.array([0.0, 0.0, 0.0, 0.8, -0.5, 0.6])
    held, c, _ = _held_after_one_tick(puma, q, wrist)
    np.testing.assert_array_equal(held, c)  # held: nothing to take back along c
