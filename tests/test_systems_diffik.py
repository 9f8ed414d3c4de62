"""systems.diffik: Drake's differential IK + inverse dynamics baseline."""

from __future__ import annotations

import numpy as np
from _baselines import Q_REGULAR, V_REGULAR, desired_near, fixed_context, make, terms_at


def test_diffik_is_inverse_dynamics_of_its_command(baseline_setup):
    """With the integrator's command at the measured q and no command velocity yet,
    Drake's InverseDynamicsController gives M(k_p·0 + k_d(0 − v)) + C v − τ_g."""
    _, plant, frame, limits = baseline_setup
    ctrl = make("diffik", baseline_setup)
    terms = terms_at(plant, frame, Q_REGULAR, V_REGULAR)
    X_d, V_d, A_d = desired_near(terms.X_WE)
    ctx = fixed_context(ctrl, np.r_[Q_REGULAR, V_REGULAR], X_d, V_d, A_d)
    ik = ctrl.GetSubsystemByName("diff_ik_integrator")
    ik.SetPositions(ctrl.GetMutableSubsystemContext(ik, ctx), Q_REGULAR)
    expected = np.clip(terms.A @ (-40.0 * V_REGULAR) + terms.b + terms.g, -limits, limits)
    np.testing.assert_allclose(ctrl.GetOutputPort("actuation").Eval(ctx), expected, atol=1e-9)
    np.testing.assert_allclose(
        ctrl.GetOutputPort("actuation_clipped").Eval(ctx),
        (np.abs(terms.A @ (-40.0 * V_REGULAR) + terms.b + terms.g) > limits).astype(float),
    )
    np.testing.assert_allclose(
        ctrl.GetOutputPort("task_error").Eval(ctx)[3:],
        X_d.translation() - terms.X_WE.translation(),
        atol=1e-12,
    )
