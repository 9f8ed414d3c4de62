"""The numeric model's lost wrench (blocks.lost_wrench) and what it feeds: the Type test,
``coupling`` and ``hold_jacobian``.

A rotational direction u of the numeric model whose lost wrench is a force off the
operational point Ep (an offset wrist: the UR-type shoulder seen at the flange) loses
only the combination u·ω + k·v, k = −(J_v⁺)ᵀJ_ωᵀu; its reach and turn are those of the
wrench, so one singularity has one Type wherever Ep is.
"""

from __future__ import annotations

import numpy as np
import pytest
from _ur5e import ELBOW_LINE, SHOULDER_LINE, WRIST_LINE, make_ur5e

from drake_singular.robots import get_robot
from drake_singular.singularities import TRANSLATIONAL, reduced_jacobian
from drake_singular.singularities.blocks import tapered_inverse_gains
from drake_singular.singularities.numeric import GenericSingularities

L_UR = 0.85  # m, one characteristic length for every point of the UR-like arm
OFF = 1e-3 * np.array([1.0, -1.0, 1.0, 1.0, -1.0, 1.0])  # rad, just off the exact lock


@pytest.fixture(scope="module")
def ur():
    return make_ur5e()


def _model(plant, frame, p=(0.0, 0.0, 0.0), L=L_UR):
    return GenericSingularities(
        plant, plant.GetFrameByName(frame), p_EoEp_E=p, characteristic_length=L
    )


def _coefficients(model, plant, q):
    """name → TypeCoefficients of the singularity closest to its neighbourhood's centre
    (the smallest σ/ε), as a one-entry dict."""
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, np.asarray(q, float))
    tc = model.type_coefficients(plant, ctx)
    name = min(tc, key=lambda n: tc[n].measure / model.epsilons[n])
    assert tc[name].measure < 0.1 * model.epsilons[name]
    return {name: tc[name]}


def _analysis(model, plant, q, v=None):
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, np.asarray(q, float))
    v = np.zeros(plant.num_velocities()) if v is None else v
    return {s.name: s for s in model.analyze(plant, ctx, v)}, ctx


def _J(model, plant, ctx):
    from pydrake.multibody.tree import JacobianWrtVariable

    W = plant.world_frame()
    return plant.CalcJacobianSpatialVelocity(
        ctx, JacobianWrtVariable.kV, model._frame_E, model._p, W, W
    )


# ------------------------------------------------------------- the Type, point-invariant
def test_ur_shoulder_is_type_2_at_the_flange_as_at_the_wrist_point(ur):
    """The shoulder lock (wrist point on the plane of axes 1 and 2) is a force along axis
    2's direction through the wrist point. At the wrist point the model sees it
    translational, at the flange (0.1 m further) rotational; both are Type 2 with the same
    turn (0.67 rad/rad) and reach (0.075), as the PUMA's overhead lock. The rotational
    direction's own numbers (turn 0.34, c2 0.67 rad/rad²) made it Type 1 before."""
    q = SHOULDER_LINE(1.2)[0] + OFF
    at_p5 = _coefficients(_model(ur, "wrist_3_link"), ur, q)
    at_flange = _coefficients(_model(ur, "tool0"), ur, q)
    beyond = _coefficients(_model(ur, "tool0", p=(0.0, 0.0, 0.15)), ur, q)
    (t5,) = at_p5.values()
    (tf,) = at_flange.values()
    (tb,) = beyond.values()
    assert t5.kind == TRANSLATIONAL and tf.kind != TRANSLATIONAL
    assert t5.type == tf.type == tb.type == 2
    for t in (tf, tb):
        assert t.turn == pytest.approx(t5.turn, rel=0.05)
        assert t.c2_dimensionless == pytest.approx(t5.c2_dimensionless, rel=0.05)
        assert t.force_share > 0.9  # a force: k·L ≫ 1
    assert tf.direction_turn < tf.turn and tf.c2 > tf.turn  # the old test's numbers


@pytest.mark.parametrize("line, type_", [(ELBOW_LINE, 1), (WRIST_LINE, 2)])
def test_ur_elbow_and_wrist_types_at_the_flange(ur, line, type_):
    (t,) = _coefficients(_model(ur, "tool0"), ur, line(1.2)[0] + OFF).values()
    assert t.type == type_


@pytest.mark.parametrize("offset", [0.0, -0.05, -0.2])
def test_iiwa_elbow_is_type_1_wherever_the_point_is(offset):
    """q4 = 0 (the elbow stretched): Type 1 at the wrist centre (translational, 0.126 m
    before the flange) and at points along the flange axis, where it is rotational and
    the moment direction turns with the lever (0.5-0.8 rad/rad) while the force does not."""
    spec = get_robot("iiwa14")
    plant = spec.make_plant()
    q = (0.3, 0.8, 0.2, 0.0, 0.4, 0.9, 0.1)
    centre = _coefficients(_model(plant, "ee", p=(0, 0, -0.126), L=0.946), plant, q)
    here = _coefficients(_model(plant, "ee", p=(0, 0, offset), L=0.946), plant, q)
    (tc,) = centre.values()
    (th,) = here.values()
    assert tc.kind == TRANSLATIONAL and th.kind != TRANSLATIONAL
    assert tc.type == th.type == 1
    assert th.c2_dimensionless == pytest.approx(tc.c2_dimensionless, rel=0.02)
    assert th.turn < 0.5 * th.c2_dimensionless < th.direction_turn


@pytest.mark.parametrize("name, type_", [("elbow", 1), ("overhead", 2), ("wrist", 2)])
def test_puma_types_with_a_tool_offset_are_the_wrist_centre_ones(puma, configs, name, type_):
    """10 cm beyond the wrist centre every PUMA lock is rotational for the numeric model;
    the Types are the analytic ones (at the wrist centre they were already)."""
    q = configs[name][0]
    plant = puma.plant
    for p in ((0.0, 0.0, 0.0), (0.0, 0.0, 0.1)):
        (t,) = _coefficients(_model(plant, "link6", p=p, L=0.625), plant, q).values()
        assert t.type == type_


# ------------------------------------------------------------------- lost_wrench itself
def test_the_coupled_combination_is_what_the_arm_loses(ur):
    """[axis; coupling]ᵀ J = σ wᵀ: its norm is the measure, on and off the lock; the
    rotation about the axis alone is not lost (|axisᵀ J_ω| ≫ σ)."""
    model = _model(ur, "tool0")
    for dq in (0.0, 0.01, 0.04):
        q = SHOULDER_LINE(1.2)[0] + dq * np.array([0, 1.0, 0, 0, 0, 0])
        S, ctx = _analysis(model, ur, q)
        s = S["rot0"]
        J = _J(model, ur, ctx)
        y = np.concatenate([s.axis, s.coupling])
        assert np.linalg.norm(y @ J) == pytest.approx(s.measure, abs=1e-10)
        assert np.linalg.norm(s.axis @ J[:3]) > 0.5
        # the force is along axis 2 (z of upper_arm_link), 1/|k| ≈ 0.1 m from the flange
        z1 = ur.GetFrameByName("upper_arm_link").CalcPoseInWorld(ctx).rotation().matrix()[:, 2]
        assert abs(s.coupling @ z1) / np.linalg.norm(s.coupling) > 0.999
        assert 1.0 / np.linalg.norm(s.coupling) == pytest.approx(0.096, abs=0.01)


def test_the_force_jacobian_matches_differences(ur, monkeypatch):
    """∂k/∂q in closed form (from dJ and the direction's ∂u/∂q) against central
    differences of k = −(J_v⁺)ᵀJ_ωᵀu, inside the shoulder's neighbourhood."""
    from drake_singular.singularities import blocks

    model = _model(ur, "tool0")
    q0 = SHOULDER_LINE(1.16)[0]
    seen = {}
    real = blocks.lost_wrench

    def spy(J, dJ, c, *args):
        out = real(J, dJ, c, *args)
        seen.setdefault(c.name, out)
        return out

    monkeypatch.setattr(blocks, "lost_wrench", spy)
    _analysis(model, ur, q0)
    monkeypatch.undo()
    lw = seen["rot0"]
    assert lw.exact and lw.force_jacobian is not None
    h = 1e-6
    fd = np.zeros_like(lw.force_jacobian)
    for j in range(6):
        ks = []
        for sign in (1.0, -1.0):
            q = q0.copy()
            q[j] += sign * h
            S, ctx = _analysis(model, ur, q)
            J = _J(model, ur, ctx)
            ks.append(-np.linalg.pinv(J[3:]).T @ (J[:3].T @ S["rot0"].axis))
        fd[:, j] = (ks[0] - ks[1]) / (2 * h)
    assert np.abs(fd - lw.force_jacobian).max() <= 1e-6 * np.abs(fd).max()
    S, ctx = _analysis(model, ur, q0)
    J = _J(model, ur, ctx)
    k = -np.linalg.pinv(J[3:]).T @ (J[:3].T @ S["rot0"].axis)
    np.testing.assert_allclose(lw.force, k, atol=1e-10)
    np.testing.assert_allclose(S["rot0"].coupling, k, atol=1e-10)  # J_v well conditioned


def test_tapered_gains_are_the_inverse_above_epsilon_and_c1():
    eps = 0.04
    s = np.array([0.0, 0.01, 0.02, eps, 0.05, 0.3])
    g = tapered_inverse_gains(s, eps)
    assert g[0] == 0.0 and np.all(np.isfinite(g))
    np.testing.assert_allclose(g[3:], 1.0 / s[3:], rtol=1e-15)
    h = 1e-7
    for x in (eps - h, eps + h):  # value and slope continuous at ε
        assert tapered_inverse_gains(np.array([x]), eps)[0] == pytest.approx(1 / x, rel=1e-6)
    left = (tapered_inverse_gains(np.array([eps]), eps) - tapered_inverse_gains(
        np.array([eps - h]), eps)) / h  # fmt: skip
    assert left[0] == pytest.approx(-1 / eps**2, rel=1e-4)


def test_no_coupling_for_translational_directions_or_without_translational_rows(
    puma, configs, planar_3r
):
    S, _ = _analysis(puma.generic, puma.plant, configs["elbow"][0])
    assert S["trans0"].coupling is None
    q = np.array([0.3, 0.0, 0.7])
    G = {g.name: g for g in planar_3r.generic.analyze(planar_3r.plant, planar_3r.set(q))}
    assert G["rot0"].coupling is not None  # the planar task has v rows: a force line
    assert G["rot0"].coupling.shape == (3,) and G["rot0"].coupling[2] == 0.0


def test_lost_wrench_near_a_translational_lock_is_continuous_and_not_exact(puma, configs):
    """PUMA elbow + wrist: the wrist's coupling through the elbow direction is tapered
    off inside the elbow's neighbourhood (no 1/σ blow-up), and the Type test falls back
    to the direction's own numbers there."""
    q = np.array(configs["elbow+wrist"][0])
    norms = []
    for dq3 in (0.0, 1e-6, 1e-3, 0.01):
        q2 = q.copy()
        q2[2] += dq3
        S, _ = _analysis(puma.generic, puma.plant, q2)
        norms.append(np.linalg.norm(S["rot0"].coupling))
        ctx = puma.set(q2)
        tc = puma.generic.type_coefficients(puma.plant, ctx)["rot0"]
        assert tc.force_share == 0.0 and tc.turn == tc.direction_turn
    assert np.all(np.isfinite(norms)) and max(norms) < 20.0  # 1/m
    assert np.all(np.abs(np.diff(norms)) < 2.0)


# ------------------------------------------------------------------------ hold_jacobian
def test_hold_jacobian_is_the_internal_part_of_the_direction_jacobian(ur):
    model = _model(ur, "tool0")
    q = SHOULDER_LINE(1.19)[0]
    S, ctx = _analysis(model, ur, q)
    s = S["rot0"]
    assert s.type == 2 and s.active and s.hold_jacobian is not None
    J = _J(model, ur, ctx)
    active = [x for x in S.values() if x.active]
    Jr, _, _ = reduced_jacobian(J, [x.direction for x in active], [x.kind for x in active])
    _, _, Vt = np.linalg.svd(Jr)
    N = Vt[Jr.shape[0] :].T
    R = Vt[: Jr.shape[0]].T  # the row space of J_r: motions the reduced task makes
    assert np.abs(s.hold_jacobian @ R).max() <= 1e-9
    np.testing.assert_allclose(s.hold_jacobian @ N, s.direction_jacobian @ N, atol=1e-9)
    # and the task's own motion turns this direction a lot (the lever, ~1 rad/s here)
    v_path = SHOULDER_LINE(1.19)[1]
    assert np.linalg.norm(s.direction_jacobian @ v_path) > 0.5
    assert np.linalg.norm(s.hold_jacobian @ v_path) < 0.2 * np.linalg.norm(
        s.direction_jacobian @ v_path
    )


def test_type_1_directions_have_no_hold_jacobian(ur):
    S, _ = _analysis(_model(ur, "tool0"), ur, ELBOW_LINE(1.2)[0] + OFF)
    assert S["rot0"].type == 1 and S["rot0"].hold_jacobian is None
