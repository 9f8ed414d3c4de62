"""Singularities of the PUMA 560 and the 3R arm, in numbers (method.md, "Singularities").

PUMA 560 at the wrist centre (origin of ``link6``), full 6-D task, Drake rows [ω; v]:

- det J (toolbox rows [v; ω]) = a2·s_e·s_o·s_w, checked at 2000 random configurations;
- at exact locks (each, each pair, all three) the analytic directions are left null
  vectors of the blocks: translational of J_v, rotational of J_ω P_v, P_v the projector
  onto the null space of J_v at its generic rank 3 — the wrist joints, whose columns of
  J_v vanish identically;
- rank(J) = 6 − (number of exact locks) holds for single locks and for pairs with q4
  chosen so that the wrist direction is also orthogonal to the arm's null rotations;
  not for elbow + wrist at q4 = 0.7 (rank 5), and never with all three locks: there
  rank(J) = 4 for every q4 because the forearm offset a3 tilts z3 out of span(z0, z1).
  With a3 = 0 (a modified copy of the model) all three locks give rank 3 at q4 = 0;
- Type, from kinematics only: the elbow null motion moves the wrist centre along the
  elbow direction at second order, −a2·l3·n3²/|p − o1| m/rad², nothing at first order;
  the overhead null motion turns z1 at |n1| rad/rad and moves the point outward along
  z1 at second order by d3·n1² (the inner cylinder of radius d3), 8× smaller once
  divided by L; the wrist null motion moves nothing (1e-16 for 1e-3 rad) and turns the
  wrist direction at 1/√2 rad/rad;
- reduced Jacobian: full row rank (6…3 rows) at exact locks, and J_r A⁻¹ N_rᵀ Γ₀ = 0;
- the numeric GenericSingularities agrees with the analytic model.

3R arm (rows ωz, vx, vy at ``ee``): with q2 = 0 or π (any q3) the tip cannot turn while
it is held: the rotational direction ωz is singular, Type 1; fully stretched
(q2 = q3 = 0) the radial translation is.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from _robots import Arm
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from drake_singular import cli
from drake_singular.experiments.analysis import analyze_configuration, parse_q
from drake_singular.robots import model_path
from drake_singular.singularities import (
    ROTATIONAL,
    TRANSLATIONAL,
    Puma560Singularities,
    reduced_jacobian,
    reduced_opspace,
)
from drake_singular.singularities.numeric import GenericSingularities

SEED = 1995
WRIST = slice(3, 6)  # the wrist joints: null(J_v) at its generic rank


# ----------------------------------------------------------------------------- robots
def _puma_plant_without_a3():
    """A modified copy of the PUMA model with a3 = 0 (the forearm offset removed)."""
    plant = MultibodyPlant(0.0)
    text = model_path("puma560.urdf").read_text()
    joint4 = '<origin xyz="0.0203 0 0.15005" rpy="-1.5707963267948966 0 0"/>'
    assert text.count(joint4) == 1, "joint4's origin carries a3"
    text = text.replace(joint4, '<origin xyz="0 0 0.15005" rpy="-1.5707963267948966 0 0"/>')
    Parser(plant).AddModelsFromString(text, "urdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base"), RigidTransform())
    plant.Finalize()
    return plant


def analytic(arm, q):
    return {s.name: s for s in arm.model.analyze(arm.plant, arm.set(q), np.zeros(6))}


def generic(arm, q, v=None):
    v = np.zeros(arm.plant.num_velocities()) if v is None else v
    return arm.generic.analyze(arm.plant, arm.set(q), v)


def bisect(f, a, b, iters=200):
    fa = f(a)
    assert fa * f(b) < 0
    for _ in range(iters):
        c = 0.5 * (a + b)
        if fa * f(c) <= 0:
            b = c
        else:
            a, fa = c, f(c)
    return 0.5 * (a + b)


def angle(a, b):
    """Angle between unit vectors, accurate for small angles."""
    return math.atan2(np.linalg.norm(np.cross(a, b)), a @ b)


def central(plus, minus, name, attr, h):
    """Central differences of attribute ``attr`` of singularity ``name`` (rows: joints)."""
    return np.array(
        [(getattr(p[name], attr) - getattr(m[name], attr)) / (2 * h)
         for p, m in zip(plus, minus, strict=True)]
    )  # fmt: skip


def rank(J, rtol=1e-9):
    s = np.linalg.svd(J, compute_uv=False)
    return int(np.sum(s > rtol * s[0])), s


# ------------------------------------------------------------ exact PUMA configurations
def puma_configurations(m: Puma560Singularities, arm: Arm) -> dict:
    """name → (q, exact locks). q4 of the pairs is chosen so that rank(J) = 6 − #locks."""
    q3s = math.atan2(-m.d4, m.a3)  # elbow lock, stretched (−87.31°)

    def s_o(q2, q3):
        return m.a2 * np.cos(q2) + m.a3 * np.cos(q2 + q3) - m.d4 * np.sin(q2 + q3)

    q2o = bisect(lambda x: s_o(x, -0.5), 0.0, 2.0)

    # overhead + wrist: q4 with the wrist direction ⟂ the rotation of the arm's null motion
    def f(q4):
        q = np.array([0.1, q2o, -0.5, q4, 0.0, 0.2])
        J = arm.J(q)
        n_arm = np.linalg.svd(J[3:, :3])[2][-1]
        return analytic(arm, q)["wrist"].axis @ (J[:3, :3] @ n_arm)

    grid = np.linspace(-np.pi, np.pi, 73)
    vals = [f(x) for x in grid]
    k = next(i for i in range(len(grid) - 1) if vals[i] * vals[i + 1] < 0)
    q4ow = bisect(f, grid[k], grid[k + 1])
    return {
        "elbow": ((0.1, 0.3, q3s, 0.4, 0.6, 0.2), {"elbow"}),
        "overhead": ((0.1, q2o, -0.5, 0.4, 0.6, 0.2), {"overhead"}),
        "wrist": ((0.1, 0.3, -0.8, 0.4, 0.0, 0.2), {"wrist"}),
        # q4 = 0: z4 ∥ z1, the rotation axis of the elbow null motion
        "elbow+wrist": ((0.1, 0.3, q3s, 0.0, 0.0, 0.2), {"elbow", "wrist"}),
        "elbow+overhead": ((0.2, math.pi / 2, q3s, 0.3, 0.5, 0.1), {"elbow", "overhead"}),
        "overhead+wrist": ((0.1, q2o, -0.5, q4ow, 0.0, 0.2), {"overhead", "wrist"}),
        "all_three": ((0.2, math.pi / 2, q3s, 0.0, 0.0, 0.1), {"elbow", "overhead", "wrist"}),
    }


@pytest.fixture(scope="module")
def configs(puma):
    return puma_configurations(puma.model, puma)


CONFIG_NAMES = [
    "elbow", "overhead", "wrist",
    "elbow+wrist", "elbow+overhead", "overhead+wrist", "all_three",
]  # fmt: skip
RANK_HOLDS = [n for n in CONFIG_NAMES if n != "all_three"]


# ------------------------------------------------------------------ det J factorization
def test_det_equals_product_of_factors_at_2000_configurations(puma):
    rng = np.random.default_rng(SEED)
    m = puma.model
    worst = 0.0
    for _ in range(2000):
        q = rng.uniform(-np.pi, np.pi, 6)
        J = puma.J(q)
        det = np.linalg.det(np.vstack([J[3:], J[:3]]))  # toolbox order [v; ω]
        s_e, s_o, s_w = m.factors(q).measure
        prod = m.a2 * s_e * s_o * s_w
        worst = max(worst, abs(det - prod) / abs(prod))
    assert worst <= 1e-9, f"worst relative error {worst:.2e}"
    # Drake's row order [ω; v] is an odd permutation (three row swaps): −det
    assert np.linalg.det(J) == pytest.approx(-det, rel=1e-12)


# -------------------------------------------------------------------- left null vectors
def test_wrist_joints_do_not_move_the_wrist_centre(puma):
    rng = np.random.default_rng(SEED)
    for _ in range(50):
        assert np.abs(puma.J(rng.uniform(-3, 3, 6))[3:, WRIST]).max() <= 1e-15


@pytest.mark.parametrize("name", CONFIG_NAMES)
def test_directions_are_left_null_vectors_at_exact_locks(puma, configs, name):
    q, locks = configs[name]
    J = puma.J(q)
    P_v = np.zeros((6, 6))
    P_v[WRIST, WRIST] = np.eye(3)
    S = analytic(puma, q)
    for lock in locks:
        s = S[lock]
        assert abs(s.measure) <= 1e-15 and s.active
        if s.kind == TRANSLATIONAL:
            assert np.linalg.norm(s.direction @ J) <= 1e-9
        else:
            assert np.linalg.norm(s.direction @ J @ P_v) <= 1e-9
    for other in set(S) - locks:
        assert not S[other].active, f"{other} is near-singular at {name}"


def test_folded_elbow_is_always_near_the_overhead_lock(puma):
    """Folded (q3 = 92.69°) the wrist centre is |a2 − l3| = 0.48 mm from the shoulder in
    the arm plane, so |s_o| ≤ 0.48 mm for every q2: elbow and overhead come together."""
    m = puma.model
    q3f = math.atan2(-m.d4, m.a3) + math.pi
    for q2 in np.linspace(-np.pi, np.pi, 37):
        f = m.factors(np.array([0.0, q2, q3f, 0.0, 0.5, 0.0]))
        assert abs(f.measure_of("elbow")) < 1e-15
        assert abs(f.measure_of("overhead")) <= abs(m.l3 - m.a2) + 1e-15 < 5e-4


@pytest.mark.parametrize("name", RANK_HOLDS)
def test_rank_is_six_minus_exact_locks(puma, configs, name):
    q, locks = configs[name]
    r, s = rank(puma.J(q))
    assert r == 6 - len(locks)
    assert s[r - 1] > 1e-3  # a clear gap, not a tolerance artefact


def test_rank_counterexample_elbow_wrist_q4_07(puma, configs):
    """Two exact locks but rank 5: at q4 = 0.7 the elbow null motion rotates about z1,
    which is not in span(z3, z4), so only one (mixed) direction is lost."""
    q = np.array(configs["elbow+wrist"][0])
    q[3] = 0.7
    S = analytic(puma, q)
    assert abs(S["elbow"].measure) <= 1e-15 and abs(S["wrist"].measure) <= 1e-15
    J = puma.J(q)
    r, s = rank(J)
    assert r == 5 and s[4] > 0.05
    # the exact null space of J_v there contains the elbow null motion; the wrist
    # direction is a left null vector of J_ω on the wrist joints only
    N = np.linalg.svd(J[3:])[2][2:].T  # 4-D: exact null(J_v) at the elbow lock
    u = S["wrist"].direction[:3]
    assert np.linalg.norm(u @ J[:3, WRIST]) <= 1e-12
    assert np.linalg.norm(u @ J[:3] @ N) > 0.2  # 0.288


def test_all_three_locks_rank_four_for_every_q4_and_three_without_a3(puma, configs, puma_dh):
    """method.md's "minimum rank 3 above the base" needs a3 = 0. With the toolbox's
    a3 = 20.3 mm no q4 reaches it: σ4 ≥ 0.035 at all three exact locks."""
    q0 = np.array(configs["all_three"][0])
    assert all(s.active and abs(s.measure) < 1e-15 for s in analytic(puma, q0).values())
    sigma4 = []
    for q4 in np.linspace(-np.pi, np.pi, 181):
        q = q0.copy()
        q[3] = q4
        r, s = rank(puma.J(q))
        assert r == 4
        sigma4.append(s[3])
    assert min(sigma4) > 0.035

    # the same arm with a3 = 0: search q4 for the rank-3 configuration
    arm0 = Arm(_puma_plant_without_a3(), "link6")
    arm0.model = Puma560Singularities(arm0.plant)
    assert arm0.model.a3 == 0.0
    q3s = math.atan2(-arm0.model.d4, 0.0)  # −π/2: forearm along the upper arm
    grid = np.linspace(-np.pi, np.pi, 361)

    def q_of(q4):
        return np.array([0.2, math.pi / 2, q3s, q4, 0.0, 0.1])

    sig = [np.linalg.svd(arm0.J(q_of(x)), compute_uv=False)[3] for x in grid]
    q4_best = grid[int(np.argmin(sig))]
    # q4 = 0 or ±π (σ4 is 1e-16 at both): z4 ∥ z1 and z3 ∥ z0
    assert min(abs(q4_best), abs(math.pi - abs(q4_best))) < 1e-12
    r, s = rank(arm0.J(q_of(q4_best)))
    assert r == 3 and s[2] > 0.1
    S = analytic(arm0, q_of(q4_best))
    assert all(s.active and abs(s.measure) < 1e-15 for s in S.values())
    # the wrist centre is then the highest point, at d3 from axis 1
    p = arm0.X(q_of(q4_best)).translation()
    assert np.hypot(p[0], p[1]) == pytest.approx(arm0.model.d3, abs=1e-12)
    assert p[2] == pytest.approx(puma_dh.d1 + arm0.model.a2 + arm0.model.d4, abs=1e-12)


# ----------------------------------------------------------------------- Type, in numbers
def _null_motion(puma, q, name):
    S = analytic(puma, q)
    J = puma.J(q)
    J_r, _, _ = reduced_jacobian(J, [S[name].direction], [S[name].kind])
    n = np.linalg.svd(J_r)[2][-1]
    assert np.linalg.norm(J_r @ n) <= 1e-12
    return S[name], n


def test_type1_elbow_null_motion_moves_along_the_direction_at_second_order(puma, configs, puma_dh):
    q = np.array(configs["elbow"][0])
    s, n = _null_motion(puma, q, "elbow")
    m = puma.model
    p0 = puma.X(q).translation()
    R = np.linalg.norm(p0 - np.array([0, 0, puma_dh.d1]))  # |p − o1|
    expected = -m.a2 * m.l3 * n[2] ** 2 / R  # d²|p − o1|/dt² along n
    for h in (1e-2, 1e-3):
        pp, pm = puma.X(q + h * n).translation(), puma.X(q - h * n).translation()
        c2 = s.axis @ (pp + pm - 2 * p0) / h**2
        first = np.linalg.norm(pp - pm) / (2 * h)
        assert c2 == pytest.approx(expected, rel=1e-4)  # −0.128 m/rad², inward
        assert first <= 2e-5 * h**2  # no first-order motion: the central difference is O(h²)
    assert expected == pytest.approx(-0.12807, abs=1e-5)
    # the elbow direction does not turn at first order either: angle ∝ h²
    ang = [angle(analytic(puma, q + h * n)["elbow"].axis, s.axis) for h in (1e-2, 1e-3)]
    assert ang[0] < 2e-6 and ang[1] == pytest.approx(ang[0] / 100, rel=0.05)


def test_type2_overhead_turns_z1_first_order_and_moves_outward_second(puma, configs):
    q = np.array(configs["overhead"][0])
    s, n = _null_motion(puma, q, "overhead")
    m = puma.model
    p0 = puma.X(q).translation()
    h = 1e-3
    pp, pm = puma.X(q + h * n).translation(), puma.X(q - h * n).translation()
    c2 = s.axis @ (pp + pm - 2 * p0) / h**2
    assert c2 == pytest.approx(m.d3 * n[0] ** 2, rel=1e-5)  # +0.0393 m/rad², outward
    assert np.linalg.norm(pp - pm) / (2 * h) < 1e-7
    turn = angle(analytic(puma, q + h * n)["overhead"].axis, s.axis) / h
    assert turn == pytest.approx(abs(n[0]), rel=1e-6)  # z1 turns with joint 1: 0.512
    L = puma.generic.characteristic_length
    assert c2 / L < turn / 8  # dimensionless: 0.063 vs 0.512 → Type 2
    assert s.type == 2


def test_type2_wrist_null_motion_turns_the_direction_and_moves_nothing(puma, configs):
    q = np.array(configs["wrist"][0])
    s, n = _null_motion(puma, q, "wrist")
    X0 = puma.X(q)
    for t in (1e-3, 1e-2):
        X = puma.X(q + t * n)
        assert np.linalg.norm(X.translation() - X0.translation()) <= 1e-6 * t / 1e-3
        dR = X0.rotation().inverse().multiply(X.rotation()).ToAngleAxis().angle()
        assert dR <= 1e-6 * t / 1e-3
        turned = angle(analytic(puma, q + t * n)["wrist"].axis, s.axis)
        assert turned / t == pytest.approx(1 / math.sqrt(2), rel=1e-4)  # ∝ motion
    assert s.type == 2


# ---------------------------------------------------- analytic gradients vs differences
def test_analytic_gradients_direction_jacobians_and_bias_match_differences(puma):
    rng = np.random.default_rng(SEED)
    h = 1e-6
    for _ in range(10):
        q, v = rng.uniform(-2.5, 2.5, 6), rng.normal(size=6)
        S = {s.name: s for s in puma.model.analyze(puma.plant, puma.set(q), v)}
        plus = [analytic(puma, q + h * e) for e in np.eye(6)]
        minus = [analytic(puma, q - h * e) for e in np.eye(6)]
        for name, s in S.items():
            grad = central(plus, minus, name, "measure", h)
            djac = central(plus, minus, name, "axis", h).T
            assert np.abs(grad - s.gradient).max() <= 1e-7
            assert np.abs(djac - s.direction_jacobian).max() <= 1e-7
            # vᵀ∇²s v = d/dt (∇s·v) along v
            gp = analytic(puma, q + h * v)[name].gradient @ v
            gm = analytic(puma, q - h * v)[name].gradient @ v
            assert s.measure_bias == pytest.approx((gp - gm) / (2 * h), abs=1e-7)


# --------------------------------------------------------------------- reduced Jacobian
@pytest.mark.parametrize("name", ["regular"] + CONFIG_NAMES)
def test_reduced_jacobian_full_row_rank_and_dynamically_consistent(puma, configs, name):
    q = (0.1, 0.3, -0.8, 0.4, 0.6, 0.2) if name == "regular" else configs[name][0]
    locks = set() if name == "regular" else configs[name][1]
    J = puma.J(q)
    A = puma.plant.CalcMassMatrix(puma.set(q))
    S = puma.model.analyze(puma.plant, puma.ctx, np.zeros(6))
    red = reduced_opspace(J, A, S)
    J_r = red.J_r
    assert J_r.shape == (6 - len(locks), 6)
    assert rank(J_r)[0] == J_r.shape[0]
    rng = np.random.default_rng(SEED)
    for _ in range(5):
        G0 = rng.normal(size=6) * 10
        acc = J_r @ np.linalg.solve(A, red.N_rT @ G0)
        scale = np.linalg.norm(J_r @ np.linalg.inv(A), 2) * np.linalg.norm(G0)
        assert np.linalg.norm(acc) <= 1e-9 * scale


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
        _, n = _null_motion(puma, q, name)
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
    q = np.array([0.3, q2, q3])
    G = {g.name: g for g in generic(planar_3r, q)}
    rot = G["rot0"]
    assert rot.measure <= 1e-12 and rot.active
    assert np.allclose(rot.direction, [0, 0, 1, 0, 0, 0])
    assert rot.type == 1 and rot.kind == ROTATIONAL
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
    assert tc.turn == 0.0 and tc.type == 1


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


# --------------------------------------------------------------------------------- CLI
def test_analyze_cli_prints_and_writes_json(tmp_path, capsys, configs):
    q = configs["elbow+wrist"][0]
    path = tmp_path / "analysis.json"
    argv = ["analyze", "--q=" + ",".join(repr(x) for x in q), "--json", str(path)]
    assert cli.main(argv) == 0
    out = capsys.readouterr().out
    assert "rank J = 4 of 6" in out and "elbow" in out and "L*w" in out
    data = json.loads(path.read_text())
    assert data["rank"] == 4 and len(data["singular_values"]) == 6
    assert data["singular_values"][4] < 1e-12 < data["singular_values"][3]
    names = {s["name"]: s for s in data["singularities"]}
    assert names["elbow"]["active"] and names["wrist"]["active"] and not names["overhead"]["active"]
    assert names["elbow"]["type"] == 1 and names["wrist"]["kind"] == "rotational"

    assert cli.main(["analyze", "--robot", "planar_3r", "--q", "0.3,0,0.7"]) == 0
    out = capsys.readouterr().out
    assert "rank J = 2 of 3" in out and "rot0" in out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["analyze", "--q", "0,0.3,abc,0,0,0"], "q[2] = 'abc' is not a number"),
        (["analyze", "--q", "0,0.3,0"], "puma560 has 6 joints"),
        (["analyze", "--robot", "planar_3r", "--q", "0,0.3,0,1"], "planar_3r has 3 joints"),
        (["analyze", "--robot", "ur5", "--q", "0"], "unknown robot 'ur5'"),
        (["analyze", "--q", "0,0,nan,0,0,0"], "q[2] = 'nan' is not a finite number"),
    ],
)
def test_analyze_cli_errors_exit_2(argv, message, capsys):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_analyze_configuration_value_errors():
    with pytest.raises(ValueError, match=r"q\[1\] = None is not a number"):
        parse_q("puma560", [0, None, 0, 0, 0, 0])
    with pytest.raises(ValueError, match="has 3 joints"):
        analyze_configuration("planar_3r", [0.0, 1.0])
    result = analyze_configuration("planar_3r", [0.3, 1.0, -0.6])
    assert result["rank"] == 3 and result["characteristic_length_m"] == pytest.approx(1.5)
