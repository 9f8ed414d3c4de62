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
- the bad εᵢ are rejected naming the value.

The reduced Jacobian is tested in test_singularities_frame.py, the numeric model (and
the 3R arm) in test_singularities_numeric.py; the helpers are in _singular.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from _robots import Arm
from _singular import CONFIG_NAMES, analytic, angle, central, null_motion, rank
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from drake_singular.robots import model_path
from drake_singular.singularities import (
    TRANSLATIONAL,
    Puma560Singularities,
)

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


def test_type1_elbow_null_motion_moves_along_the_direction_at_second_order(puma, configs, puma_dh):
    q = np.array(configs["elbow"][0])
    s, n = null_motion(puma, q, "elbow")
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
    s, n = null_motion(puma, q, "overhead")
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
    s, n = null_motion(puma, q, "wrist")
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


# --------------------------------------------------------------------------- epsilons
@pytest.mark.parametrize(
    "epsilons, message",
    [
        ({"elbow": 0.0}, "epsilon for 'elbow' must be finite and > 0, got 0.0"),
        ({"wrist": -0.1}, "epsilon for 'wrist' must be finite and > 0, got -0.1"),
        ({"overhead": math.nan}, "epsilon for 'overhead' must be finite and > 0, got nan"),
        ({"elbow": "wide"}, "epsilon for 'elbow' must be a number > 0, got 'wide'"),
        ({"elbo": 0.04}, "unknown singularity 'elbo'"),
    ],
)
def test_bad_epsilons_are_rejected(puma_plant, epsilons, message):
    with pytest.raises(ValueError, match=message):
        Puma560Singularities(puma_plant, epsilons=epsilons)
