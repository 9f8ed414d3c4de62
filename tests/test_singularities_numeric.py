"""Numeric singularity model (GenericSingularities, SVD of the Jacobian blocks): agreement
with the analytic PUMA model, derivatives against differences, the Type numbers against
the kinematic identities, the 3R arm's singularities and argument checks.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from _singular import analytic, central, generic, null_motion, rank

from drake_singular.singularities import (
    ROTATIONAL,
    TRANSLATIONAL,
)
from drake_singular.singularities.numeric import GenericSingularities

SEED = 1995


# ---------------------------------------------------------------- generic vs analytic
def _best(G, s):
    same = [g for g in G if g.kind == s.kind]
    return max(same, key=lambda g: abs(g.direction @ s.direction))


@pytest.mark.parametrize("name", ["elbow", "overhead", "wrist", "elbow+wrist", "overhead+wrist"])
def test_generic_agrees_with_analytic(puma, configs, name):
    q, locks = configs[name]
    S, G = analytic(puma, q), generic(puma, q)
    for lock in locks:
        g = _best(G, S[lock])
        assert abs(g.direction @ S[lock].direction) >= 0.999
        assert g.direction @ S[lock].direction > 0  # the same sign convention
        assert g.measure <= 1e-12 and g.active
        assert (g.type, g.kind) == (S[lock].type, S[lock].kind)
    assert sum(g.active for g in G) == len(locks)


@pytest.mark.parametrize("name", ["elbow+overhead", "all_three"])
def test_generic_agrees_on_the_translational_pair(puma, configs, name):
    """Elbow and overhead directions are not orthogonal there (u_e·z1 = d3/|p − o1| =
    0.171): the generic pair spans the same plane, trans0 is the elbow direction and
    trans1 is z1 made orthogonal to it (|cos| = 0.985)."""
    q, locks = configs[name]
    S, G = analytic(puma, q), {g.name: g for g in generic(puma, q)}
    ue, z1 = S["elbow"].axis, S["overhead"].axis
    Pa = np.linalg.qr(np.column_stack([ue, z1]))[0]
    Pg = np.column_stack([G["trans0"].axis, G["trans1"].axis])
    assert np.abs(Pa @ Pa.T - Pg @ Pg.T).max() <= 1e-9
    assert G["trans0"].axis @ ue >= 0.999999
    c = ue @ z1
    assert c == pytest.approx(0.1711, abs=1e-4)
    assert abs(G["trans1"].axis @ z1) == pytest.approx(math.sqrt(1 - c**2), abs=1e-9)
    assert (G["trans0"].type, G["trans1"].type) == (1, 2)
    if "wrist" in locks:
        assert G["rot0"].axis @ S["wrist"].axis >= 0.999 and G["rot0"].type == 2
        assert G["rot0"].measure <= 1e-12
    assert all(G[n].measure <= 1e-12 for n in ("trans0", "trans1"))


def test_generic_type_numbers_match_the_kinematic_identities(puma, configs, puma_dh):
    for name in ("elbow", "overhead"):
        q = np.array(configs[name][0])
        _, n = null_motion(puma, q, name)
        tc = puma.generic.type_coefficients(puma.plant, puma.set(q))["trans0"]
        m = puma.model
        if name == "elbow":
            R = np.linalg.norm(puma.X(q).translation() - np.array([0, 0, puma_dh.d1]))
            assert tc.c2 == pytest.approx(m.a2 * m.l3 * n[2] ** 2 / R, rel=1e-5)
            assert tc.c2_dimensionless > 2 * tc.turn and tc.type == 1
        else:
            assert tc.c2 == pytest.approx(m.d3 * n[0] ** 2, rel=1e-5)
            assert tc.turn > 5 * tc.c2_dimensionless and tc.type == 2


def test_generic_hold_space_is_the_wrist_at_exact_translational_locks(puma, configs):
    """At the exact elbow lock (q4 = 0.7) the exact null space of J_v is 4-D; the generic
    model keeps the limit from regular neighbours (the wrist joints): rot0 stays 0."""
    q = np.array(configs["elbow+wrist"][0])
    q[3] = 0.7
    G = {g.name: g for g in generic(puma, q)}
    assert G["trans0"].measure <= 1e-12 and G["rot0"].measure <= 1e-12
    assert G["rot0"].axis @ analytic(puma, q)["wrist"].axis >= 0.999999
    for dq3 in (1e-6, -1e-6):  # and the same just off the elbow lock
        q2 = q.copy()
        q2[2] += dq3
        assert {g.name: g for g in generic(puma, q2)}["rot0"].measure <= 1e-10


def test_generic_derivatives_match_differences_and_the_svd_formula(puma):
    rng = np.random.default_rng(SEED)
    h = 1e-5
    for _ in range(4):
        q, v = rng.uniform(-2.0, 2.0, 6), rng.normal(size=6)
        G = {g.name: g for g in generic(puma, q, v)}
        plus = [{g.name: g for g in generic(puma, q + h * e)} for e in np.eye(6)]
        minus = [{g.name: g for g in generic(puma, q - h * e)} for e in np.eye(6)]
        J = puma.J(q)
        dJ = [(puma.J(q + h * e) - puma.J(q - h * e)) / (2 * h) for e in np.eye(6)]
        for name, g in G.items():
            grad = central(plus, minus, name, "measure", h)
            djac = central(plus, minus, name, "axis", h).T
            assert np.abs(grad - g.gradient).max() <= 1e-6
            assert np.abs(djac - g.direction_jacobian).max() <= 1e-5
            hb = 1e-3
            fd = (
                {x.name: x for x in generic(puma, q + hb * v)}[name].measure
                + {x.name: x for x in generic(puma, q - hb * v)}[name].measure
                - 2 * g.measure
            ) / hb**2
            assert g.measure_bias == pytest.approx(fd, rel=1e-3, abs=1e-3)
            if g.kind == TRANSLATIONAL:  # standard formula ∂σ/∂q_j = uᵀ(∂J_v/∂q_j)w
                u = g.axis
                w = J[3:].T @ u / g.measure
                assert np.abs([u @ d[3:] @ w for d in dJ] - g.gradient).max() <= 1e-8


# --------------------------------------------------------------------------- 3R arm
@pytest.mark.parametrize("q2", [0.0, math.pi])
@pytest.mark.parametrize("q3", [-2.0, -0.5, 0.7, 2.5])
def test_generic_3r_straight_and_folded_rotational_singularity(planar_3r, q2, q3):
    """Joints 1-3 collinear: the lost wrench is a force along that line, seen at the tip
    as the rotation about z. Straight (q2 = 0, joint 3 on the outer circle of radius
    l1 + l2) it is Type 1; folded (q2 = π, joint 3 on the inner circle of radius
    |l1 − l2| = 0.1 m) the null motion turns the force line at ≈ 0.66 rad/rad against a
    reach of ≈ 0.03: Type 2, as the PUMA's overhead lock (the inner cylinder of radius
    d3). The z axis itself never turns in the plane (direction_turn = 0)."""
    q = np.array([0.3, q2, q3])
    G = {g.name: g for g in generic(planar_3r, q)}
    rot = G["rot0"]
    assert rot.measure <= 1e-12 and rot.active
    assert np.allclose(rot.direction, [0, 0, 1, 0, 0, 0])
    assert rot.type == (1 if q2 == 0.0 else 2) and rot.kind == ROTATIONAL
    tc = planar_3r.generic.type_coefficients(planar_3r.plant, planar_3r.set(q))["rot0"]
    assert tc.direction_turn == 0.0
    if q2 == 0.0:
        assert tc.c2_dimensionless > 5 * tc.turn
    else:
        assert tc.turn > 10 * tc.c2_dimensionless
    assert not G["trans0"].active  # the point itself can move in the plane
    assert rank(planar_3r.J(q))[0] == 2
    # det of the (ωz, vx, vy) Jacobian is l1·l2·sin q2: zero for any q3
    assert abs(np.linalg.det(planar_3r.J(q))) <= 1e-12


def test_generic_3r_rotational_type1_second_order_coefficient(planar_3r):
    """Follow the null-space curve that holds the tip (Newton back onto p0) and measure
    the tip angle's second derivative: it equals the model's c2; first order is 0."""
    q = np.array([0.3, 0.0, 0.7])
    tc = planar_3r.generic.type_coefficients(planar_3r.plant, planar_3r.set(q))["rot0"]
    p0 = planar_3r.X(q).translation()[:2]
    n = np.linalg.svd(planar_3r.J(q)[1:])[2][-1]

    def held(t):
        x = q + t * n
        for _ in range(20):
            dp = planar_3r.X(x).translation()[:2] - p0
            Jv = planar_3r.J(x)[1:]
            x = x - Jv.T @ np.linalg.solve(Jv @ Jv.T, dp)
        return x

    h = 1e-3
    phi = [held(t).sum() for t in (-h, 0.0, h)]  # tip angle = q1 + q2 + q3
    c2 = (phi[0] + phi[2] - 2 * phi[1]) / h**2
    assert abs(phi[2] - phi[0]) / (2 * h) <= 1e-6
    assert abs(c2) == pytest.approx(tc.c2, rel=1e-4)
    assert abs(c2) > 0.5  # 0.70 rad/rad²
    assert tc.direction_turn == 0.0 and tc.type == 1


def test_generic_3r_fully_stretched_radial_singularity(planar_3r):
    G = {g.name: g for g in generic(planar_3r, [0.4, 0.0, 0.0])}
    t = G["trans0"]
    assert t.measure <= 1e-12 and t.active and t.type == 1
    assert t.axis == pytest.approx([math.cos(0.4), math.sin(0.4), 0.0], abs=1e-12)  # outward
    regular = {g.name: g for g in generic(planar_3r, [0.4, 1.0, -0.6])}
    assert not any(g.active for g in regular.values())
    assert rank(planar_3r.J([0.4, 1.0, -0.6]))[0] == 3


# ------------------------------------------------------------------- construction errors
@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"epsilon_translational": 0.0}, "epsilon_translational"),
        ({"epsilon_rotational": -1}, "-1"),
        ({"epsilon_rotational": "big"}, "'big'"),
        ({"characteristic_length": 0.0}, "characteristic_length"),
        ({"task_rows": (2, 2, 3)}, "distinct"),
        ({"task_rows": (0, 7)}, "(0, 7)"),
        ({"num_rotational": 4}, "num_rotational"),
    ],
)
def test_generic_rejects_bad_arguments(puma, kwargs, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        GenericSingularities(puma.plant, puma.frame, **kwargs)


def test_generic_rejects_a_task_larger_than_the_arm(planar_3r):
    with pytest.raises(ValueError, match=r"\(2, 3, 4\)"):
        GenericSingularities(planar_3r.plant, planar_3r.frame)


@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, "x"])
def test_bad_generic_epsilons_are_rejected(puma_plant, value):
    with pytest.raises(ValueError, match="epsilon_translational"):
        GenericSingularities(
            puma_plant, puma_plant.GetFrameByName("link6"), epsilon_translational=value
        )


# ---------------------------------------------------------------- what the controller reads
def test_analysis_for_control_classifies_only_within_twice_the_neighbourhood(puma):
    """analyze_for_control = analyze on every field of a singularity with |σ| < 2ε (the
    controller's CONTROL_RADIUS); beyond, type 0 with the same measure, direction and
    gradient, no Type numbers, no direction Jacobian and a zero measure bias. Random PUMA
    states, moving."""
    from drake_singular.singularities import CONTROL_RADIUS

    assert CONTROL_RADIUS == 2.0
    rng = np.random.default_rng(SEED)
    model, plant = puma.generic, puma.plant
    near = far = 0
    for _ in range(40):
        q = rng.uniform(-1.5, 1.5, 6)
        q[4] = rng.choice([rng.uniform(-0.2, 0.2), rng.uniform(-1.5, 1.5)])
        v = rng.normal(0.0, 0.5, 6)
        ctx = puma.set(q)
        full = model.analyze(plant, ctx, v)
        ctrl = model.analyze_for_control(plant, ctx, v)
        for a, b in zip(full, ctrl, strict=True):
            assert a.name == b.name and a.measure == b.measure and a.epsilon == b.epsilon
            assert np.array_equal(a.direction, b.direction)
            assert np.array_equal(a.gradient, b.gradient)
            if a.measure < CONTROL_RADIUS * a.epsilon:
                near += 1
                assert np.array_equal(a.direction_jacobian, b.direction_jacobian)
                assert a.measure_bias == b.measure_bias
                assert b.type == a.type in (1, 2) and b.reach_sign == a.reach_sign
                for f in ("turn_axis", "coupling", "hold_jacobian"):
                    x, y = getattr(a, f), getattr(b, f)
                    assert (x is None) == (y is None) and (x is None or np.array_equal(x, y))
            else:
                far += 1
                assert b.type == 0 and a.type in (1, 2) and b.reach_sign == 0.0
                assert b.turn_axis is None and b.coupling is None and b.hold_jacobian is None
                assert b.direction_jacobian is None and b.measure_bias == 0.0
    assert near >= 10 and far >= 40, (near, far)
