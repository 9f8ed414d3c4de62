"""A translational Type 2 direction turning for the command picks the sense of its turn by
what the turn does to the point, not by which sense is a few degrees nearer.

At the PUMA's overhead lock (the wrist centre on the cylinder of radius d3 about axis 1 that
it cannot enter) a command nearly along the lost direction c has both senses of "turn c ⟂
to it" about 90° away. The nearer one carried the arm plane over the lock to the far side
(overhead_exit 44 and 45 of puma_space: q1 travelled 0.76 and 0.54 rad where staying on the
start's side needs 0.42 and 0.17, and the lag along c was still 3.6 mm on leaving). Now the
sense is the one whose null motion moves the point along c with the demand
(``turn_twist`` with the translational rows), as the wrist's already was for its rotation.
"""

from __future__ import annotations

import numpy as np
import pytest
from _singular import analytic, hold_jacobian, null_motion_without_c
from _sweep_cases import sweep_case

from drake_singular.kernels import targets as kt
from drake_singular.laws.targets import turn_twist
from drake_singular.scenarios.run import run_scenario

Q = np.array([0.3, 0.6, -1.0, 0.5, 0.4, 0.2])  # rad; q2, q3 moved per test


def _overhead(puma, q):
    return analytic(puma, q)["overhead"]


def _near_overhead(puma, s_o):
    """A posture whose overhead measure is ``s_o`` (m): q3 fixed, q2 solved by bisection."""
    q = Q.copy()
    lo, hi = 0.0, 1.6
    f = lambda x: _overhead(puma, np.r_[q[0], x, q[2:]]).measure - s_o  # noqa: E731
    assert f(lo) * f(hi) < 0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(lo) * f(mid) > 0 else (lo, mid)
    q[1] = 0.5 * (lo + hi)
    return q


@pytest.mark.parametrize("s_o", [0.03, -0.03, 0.01])
def test_the_translational_twist_is_the_points_motion_along_c(puma, s_o):
    """Off the lock by s_o, move along the null motion n of J without its row along c
    (central differences): c turns by δc and the point moves along c by k·δc (m/rad),
    and by nothing else; |k| is the measure, to first order."""
    q = _near_overhead(puma, s_o)
    s = _overhead(puma, q)
    assert s.measure == pytest.approx(s_o, abs=1e-9)
    c, J = s.axis, puma.J(q)
    k = turn_twist(c, hold_jacobian(s), J, offset=3)
    n = null_motion_without_c(J, c, offset=3)
    h = 1e-6
    cp, cm = _overhead(puma, q + h * n).axis, _overhead(puma, q - h * n).axis
    cp, cm = (cp if cp @ c > 0 else -cp), (cm if cm @ c > 0 else -cm)
    dc = (cp - cm) / (2 * h)
    dp = (puma.X(q + h * n).translation() - puma.X(q - h * n).translation()) / (2 * h)
    assert abs(k @ c) <= 1e-12
    assert k @ dc == pytest.approx(c @ dp, rel=1e-5, abs=1e-9)
    assert np.linalg.norm(J @ n - np.r_[0, 0, 0, (c @ (J[3:] @ n)) * c]) <= 1e-10
    assert np.linalg.norm(k) == pytest.approx(abs(s_o), rel=0.05)


def test_the_translational_twist_kernel_equals_numpy(puma):
    rng = np.random.default_rng(5)
    for _ in range(30):
        q = _near_overhead(puma, rng.choice([1e-4, 1e-2, 0.03]) * rng.choice([-1.0, 1.0]))
        q[[0, 3, 4, 5]] = rng.uniform(-2.5, 2.5, 4)
        s = _overhead(puma, q)
        J = puma.J(q)
        Jc = np.ascontiguousarray(hold_jacobian(s))
        expected = turn_twist(s.axis, Jc, J, offset=3)
        out = np.zeros(3)
        kt.turn_twist(s.axis.copy(), Jc, np.ascontiguousarray(J), 3, out)
        assert np.allclose(out, expected, rtol=1e-9, atol=1e-13), (q, out, expected)


@pytest.mark.parametrize("posture", ["up", "down"])
def test_an_exit_nearly_along_c_leaves_on_its_own_side(posture):
    case = sweep_case("overhead_exit", 44, posture)
    r = run_scenario(case.scenario)
    m = r.metrics
    assert r.passed, r.failures
    assert m["max_orthogonal_error_m"] <= 1e-3  # m (3.6 mm with the nearer sense)
    s_o = np.asarray(r.log["measures"])[:, 1]
    assert s_o[0] > 0 and s_o[-1] > 0  # the start's side (it crossed to −0.11 m before)
    q1 = np.asarray(r.log["q"])[:, 0]
    assert abs(q1[-1] - q1[0]) < 0.6  # rad (0.76 rad over the lock)
