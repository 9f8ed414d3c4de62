"""Helpers of the baseline-controller tests (systems.osc, systems.diffik): the controller of
a kind on the Fig. 4 scenario, Contexts with fixed inputs, plant terms at a state and a
desired motion near a pose.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix

from drake_singular.opspace import eval_opspace_terms
from drake_singular.scenarios.controllers import CONTROLLERS

# Regular: s_e = 0.35 m, s_o = 0.44 m, s_w = 0.78, far outside every ε; the smallest
# singular value of the scaled mass-weighted Jacobian is 0.143 kg^-½, above the
# adaptive band (0.08) and the truncation threshold (0.03).
Q_REGULAR = np.array([0.2, 0.5, -0.6, 0.3, 0.9, 0.2])


V_REGULAR = np.array([0.1, -0.2, 0.15, 0.3, -0.1, 0.2])


def make(kind, baseline_setup):
    scenario, plant, frame, limits = baseline_setup
    return CONTROLLERS[kind](plant, frame, scenario, limits)


def fixed_context(ctrl, x, X_d, V_d, A_d):
    ctx = ctrl.CreateDefaultContext()
    ctrl.GetInputPort("estimated_state").FixValue(ctx, x)
    ctrl.GetInputPort("X_WE_desired").FixValue(ctx, AbstractValue.Make(X_d))
    ctrl.GetInputPort("V_WE_desired").FixValue(ctx, V_d)
    ctrl.GetInputPort("A_WE_desired").FixValue(ctx, A_d)
    return ctx


def terms_at(plant, frame, q, v):
    pc = plant.CreateDefaultContext()
    plant.SetPositions(pc, q)
    plant.SetVelocities(pc, v)
    return eval_opspace_terms(plant, pc, frame)


def desired_near(X):
    """A desired pose 4 mm and 0.02 rad from X, and a small desired twist/acceleration:
    the velocity saturation of F* stays inactive (10·|e| < 0.25 m/s, 1 rad/s)."""
    R = RotationMatrix(AngleAxis(0.02, [0.6, 0.0, 0.8])) @ X.rotation()
    X_d = RigidTransform(R, X.translation() + [0.002, -0.003, 0.0015])
    return (
        X_d,
        np.array([0.05, -0.02, 0.03, 0.02, 0.01, -0.03]),
        np.array([0.1, 0.2, -0.1, 0.3, -0.2, 0.1]),
    )
