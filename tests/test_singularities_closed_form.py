"""Closed-form derivatives of the numeric model: ∂J/∂q and d²J/dt² of a serial chain
against central differences of Drake's own Jacobian (PUMA 560, planar 3R, KUKA iiwa 14,
a chain with prismatic joints), the model's outputs against its finite-difference
fallback, and the fallback where the closed form does not apply.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from _singular import CONFIG_NAMES
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    JacobianWrtVariable,
    PrismaticJoint,
    RevoluteJoint,
    SpatialInertia,
    UniversalJoint,
)

import drake_singular.singularities.finite_differences as fdm
from drake_singular.errors import ConfigurationError
from drake_singular.experiments.bench.scaling import PLANAR_ROWS, planar_chain
from drake_singular.robots.registry import get_robot
from drake_singular.singularities.chain import (
    jacobian_derivatives,
    jacobian_second_derivative,
    serial_velocity_indices,
)
from drake_singular.singularities.numeric import GenericSingularities

SEED = 1995
MODELS = Path(__file__).resolve().parents[1] / "models"


def _iiwa14():
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(str(MODELS / "iiwa14.urdf"))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base"))
    plant.Finalize()
    return plant, plant.GetFrameByName("iiwa_link_7")


def _chain(joints: str):
    """A spatial chain from the world: 'R' revolute, 'P' prismatic, 'U' universal, axes
    and offsets varied so no two are parallel. Returns (plant, tip frame)."""
    plant = MultibodyPlant(0.0)
    M = SpatialInertia.SolidBoxWithMass(1.0, 0.1, 0.1, 0.1)
    axes = [(0, 0, 1), (0, 1, 0), (1, 0, 0), (0.6, 0.8, 0), (0, 0.6, 0.8), (0.8, 0, 0.6)]
    parent = plant.world_frame()
    for i, kind in enumerate(joints):
        body = plant.AddRigidBody(f"b{i}", M)
        X_PF = RigidTransform([0.1 * (i % 3), 0.3, 0.05 * i])
        frame = plant.AddFrame(FixedOffsetFrame(f"f{i}", parent, X_PF))
        axis = axes[i % len(axes)]
        if kind == "R":
            plant.AddJoint(RevoluteJoint(f"j{i}", frame, body.body_frame(), axis))
        elif kind == "P":
            plant.AddJoint(PrismaticJoint(f"j{i}", frame, body.body_frame(), axis))
        else:
            plant.AddJoint(UniversalJoint(f"j{i}", frame, body.body_frame()))
        parent = body.body_frame()
    plant.Finalize()
    return plant, parent


def _arms():
    out = {}
    for name in ("puma560", "planar_3r"):
        spec = get_robot(name)
        plant = spec.make_plant()
        out[name] = (plant, spec.operational_frame(plant), spec.task_rows)
    out["iiwa14"] = (*_iiwa14(), None)
    out["RPRRPR"] = (*_chain("RPRRPR"), None)
    return out


ARMS = _arms()


def _J(plant, ctx, frame, p, q):
    plant.SetPositions(ctx, q)
    W = plant.world_frame()
    return plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, frame, p, W, W)


def _second(plant, ctx, frame, p, q, v, h):
    """(J(q + h v) + J(q − h v) − 2 J(q)) / h²."""
    Jp, Jm = _J(plant, ctx, frame, p, q + h * v), _J(plant, ctx, frame, p, q - h * v)
    return (Jp + Jm - 2 * _J(plant, ctx, frame, p, q)) / h**2


@pytest.mark.parametrize("name", list(ARMS))
def test_jacobian_derivatives_match_drake(name):
    """∂J/∂q_j vs central differences (h = 1e-6) of Drake's Jacobian, and d²J/dt² along
    v vs a Richardson-extrapolated second difference, on random q."""
    plant, frame, _ = ARMS[name]
    chain = serial_velocity_indices(plant, frame)
    assert chain is not None and len(chain) == plant.num_velocities()
    ctx, rng, n = plant.CreateDefaultContext(), np.random.default_rng(SEED), plant.num_positions()
    p = np.array([0.02, -0.03, 0.05])
    for _ in range(10):
        q, v = rng.uniform(-np.pi, np.pi, n), rng.normal(0, 1, n)
        J0 = _J(plant, ctx, frame, p, q)
        h = 1e-6
        fd = np.array([(_J(plant, ctx, frame, p, q + h * e) - _J(plant, ctx, frame, p, q - h * e))
                       for e in np.eye(n)]) / (2 * h)  # fmt: skip
        dJ = jacobian_derivatives(J0, chain)
        assert np.abs(dJ - fd).max() <= 1e-8 * max(1.0, np.abs(fd).max())

        d2 = (
            4 * _second(plant, ctx, frame, p, q, v, 5e-4)
            - _second(plant, ctx, frame, p, q, v, 1e-3)
        ) / 3
        assert np.abs(jacobian_second_derivative(J0, chain, v) - d2).max() <= 1e-6
        # J̇ = Σ v_j ∂J/∂q_j: the first-order pieces agree with each other
        assert np.allclose(np.tensordot(v, dJ, axes=1), (_J(plant, ctx, frame, p, q + h * v)
                           - _J(plant, ctx, frame, p, q - h * v)) / (2 * h), atol=1e-8)  # fmt: skip


def _compare(a, b):
    """max |closed form − FD| of each output of two analyses."""
    out = {}
    for x, y in zip(a, b, strict=True):
        assert (x.name, x.type, x.kind) == (y.name, y.type, y.kind)
        assert x.reach_sign == y.reach_sign and (x.turn_axis is None) == (y.turn_axis is None)
        for key in ("measure", "gradient", "direction", "direction_jacobian", "measure_bias"):
            d = float(np.max(np.abs(np.asarray(getattr(x, key)) - np.asarray(getattr(y, key)))))
            out[key] = max(out.get(key, 0.0), d)
    return out


def _models(name, **kw):
    plant, frame, rows = ARMS[name]
    kw.setdefault("task_rows", rows)
    cf = GenericSingularities(plant, frame, **kw)
    fd = GenericSingularities(plant, frame, derivatives="finite_difference", **kw)
    assert cf.uses_closed_form and not fd.uses_closed_form
    return plant, cf, fd


#: FD accuracy (h = 1e-5 rad, h_b = 1e-4 rad), measured over 500 random states
#: (/work/notes/NUMERIC.md): gradient ≤ 6e-8, direction Jacobian ≤ 2e-6, bias ≤ 2e-4.
FD_TOL = {
    "measure": 1e-12,
    "gradient": 1e-7,
    "direction": 0.0,
    "direction_jacobian": 3e-6,
    "measure_bias": 3e-4,
}


@pytest.mark.parametrize("name", ["puma560", "planar_3r", "iiwa14", "RPRRPR"])
def test_closed_form_agrees_with_the_fd_fallback(name):
    plant, cf, fd = _models(name)
    ctx, rng, n = plant.CreateDefaultContext(), np.random.default_rng(SEED), plant.num_positions()
    for _ in range(25):
        plant.SetPositions(ctx, rng.uniform(-np.pi, np.pi, n))
        plant.SetVelocities(ctx, rng.normal(0, 0.5, n))
        diff = _compare(cf.analyze(plant, ctx), fd.analyze(plant, ctx))
        assert all(diff[k] <= FD_TOL[k] for k in diff), diff
        tc, tf = cf.type_coefficients(plant, ctx), fd.type_coefficients(plant, ctx)
        for k in tc:
            assert tc[k].turn == pytest.approx(tf[k].turn, abs=1e-6)
            assert tc[k].c2 == pytest.approx(tf[k].c2, abs=1e-9)


def _at_steps(model, plant, ctx, h, hb):
    old = (fdm.FD_STEP, fdm.FD_STEP_BIAS)
    fdm.FD_STEP, fdm.FD_STEP_BIAS = h, hb
    try:
        return model.analyze(plant, ctx)
    finally:
        fdm.FD_STEP, fdm.FD_STEP_BIAS = old


def test_closed_form_agrees_with_richardson_much_better():
    """Against Richardson-extrapolated differences (h = 1e-4/5e-5, h_b = 1e-3/5e-4) the
    closed form is ≥ 10× closer than the default FD's own error."""
    plant, cf, fd = _models("planar_3r")
    ctx, rng = plant.CreateDefaultContext(), np.random.default_rng(SEED)
    keys = ("gradient", "direction_jacobian", "measure_bias")
    worst_fd, worst_rich = dict.fromkeys(keys, 0.0), dict.fromkeys(keys, 0.0)
    for _ in range(20):
        plant.SetPositions(ctx, rng.uniform(-np.pi, np.pi, 3))
        plant.SetVelocities(ctx, rng.normal(0, 0.5, 3))
        a, b = cf.analyze(plant, ctx), fd.analyze(plant, ctx)
        c1, c2 = _at_steps(fd, plant, ctx, 1e-4, 1e-3), _at_steps(fd, plant, ctx, 5e-5, 5e-4)
        for x, y, r1, r2 in zip(a, b, c1, c2, strict=True):
            for k in keys:
                rich = (4 * np.asarray(getattr(r2, k)) - np.asarray(getattr(r1, k))) / 3
                xk = np.asarray(getattr(x, k))
                worst_rich[k] = max(worst_rich[k], float(np.max(np.abs(xk - rich))))
                worst_fd[k] = max(worst_fd[k], float(np.max(np.abs(xk - getattr(y, k)))))
    for k in keys:
        assert worst_rich[k] <= 0.1 * worst_fd[k], (k, worst_rich[k], worst_fd[k])


@pytest.mark.parametrize("name", CONFIG_NAMES)
def test_closed_form_at_the_exact_puma_locks(puma, configs, name):
    """Exact locks: the degenerate branch (σ = 0 continued through zero) in closed form
    agrees with the fallback; at an exact translational lock with rotational directions
    the model takes the fallback itself, so it is identical."""
    q = np.array(configs[name][0])
    plant, cf, fd = _models("puma560")
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    plant.SetVelocities(ctx, np.array([0.3, -0.2, 0.1, 0.4, -0.3, 0.2]))
    diff = _compare(cf.analyze(plant, ctx), fd.analyze(plant, ctx))
    assert all(diff[k] <= FD_TOL[k] for k in diff), diff
    if name != "wrist":  # a translational lock: the fallback
        assert max(diff.values()) == 0.0


@pytest.mark.parametrize("name", ["elbow", "overhead", "elbow+overhead"])
def test_closed_form_degenerate_translational_branch(configs, name):
    """A translational task only (no rotational block): exact translational locks stay
    in closed form, and the branch continued through zero agrees with the fallback."""
    plant, cf, fd = _models("puma560", task_rows=(3, 4, 5))
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, np.array(configs[name][0]))
    plant.SetVelocities(ctx, np.array([0.3, -0.2, 0.1, 0.4, -0.3, 0.2]))
    a, b = cf.analyze(plant, ctx), fd.analyze(plant, ctx)
    assert min(s.measure for s in a) <= 1e-12
    diff = _compare(a, b)
    assert all(diff[k] <= FD_TOL[k] for k in diff), diff


def test_closed_form_on_the_stretched_planar_chain():
    """The planar 6-chain at rest-stretched and folded configurations (rotational
    and translational degeneracies), v ≠ 0."""
    plant, ee = planar_chain(6)
    cf = GenericSingularities(plant, ee, task_rows=PLANAR_ROWS)
    fd = GenericSingularities(plant, ee, task_rows=PLANAR_ROWS, derivatives="finite_difference")
    ctx = plant.CreateDefaultContext()
    for q in ([0, 0, 0, 0, 0, 0.5], [0.3, 0, 0, 0, 0, 0], [0.2, 0.4, -0.3, 0.5, 0.0, 0.0]):
        plant.SetPositions(ctx, np.array(q, float))
        plant.SetVelocities(ctx, np.linspace(-0.5, 0.5, 6))
        diff = _compare(cf.analyze(plant, ctx), fd.analyze(plant, ctx))
        assert all(diff[k] <= FD_TOL[k] for k in diff), (q, diff)


def test_fallback_for_a_joint_that_is_not_revolute_or_prismatic():
    plant, tip = _chain("RURRR")
    assert serial_velocity_indices(plant, tip) is None
    model = GenericSingularities(plant, tip)
    assert not model.uses_closed_form
    forced = GenericSingularities(plant, tip, derivatives="finite_difference")
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, np.array([0.1, 0.2, -0.3, 0.4, 0.5, -0.6]))
    plant.SetVelocities(ctx, np.full(6, 0.2))
    assert _compare(model.analyze(plant, ctx), forced.analyze(plant, ctx))["gradient"] == 0.0
    assert all(np.all(np.isfinite(s.gradient)) for s in model.analyze(plant, ctx))


def test_the_derivatives_argument_is_checked(puma):
    with pytest.raises(ConfigurationError, match="derivatives"):
        GenericSingularities(puma.plant, puma.frame, derivatives="complex_step")
