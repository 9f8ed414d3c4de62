"""A desired point beyond full reach: the law tracks the reach sphere's nearest point.

Beyond the PUMA's full reach R the wrist centre can at best sit at p* = o1 + R n, n the
unit vector from the shoulder point o1 to the desired point p_d at D = |p_d − o1|. p*
moves tangentially at R/D times p_d's tangential velocity; tracking p_d's own led the hand
on the sphere by k_d/k_p times the difference (2.28 mm ⟂ error in puma_space's
elbow_overreach sample 0). ``singularities.frame.sphere_projection`` gives p*, n and
r/D; the law blends towards it by the elbow's weight, for tracking only.
"""

from __future__ import annotations

import numpy as np
import pytest
from _sweep_cases import sweep_case

from drake_singular.kernels.puma560 import elbow_reach
from drake_singular.kernels.puma560 import sphere_projection as sphere_projection_kernel
from drake_singular.laws.compiled import puma_constants
from drake_singular.laws.targets import reach_tracked
from drake_singular.scenarios.run import run_scenario
from drake_singular.singularities.frame import sphere_projection

C = np.array([0.1, -0.2, 0.6])
R = 0.87


def _point(rng):
    n = rng.normal(size=3)
    n /= np.linalg.norm(n)
    return C + rng.uniform(1.01, 1.5) * R * n


def test_the_projection_is_on_the_sphere_and_its_tangential_velocity_scales_by_r_over_d():
    rng = np.random.default_rng(0)
    h = 1e-6
    for _ in range(200):
        p, v = _point(rng), rng.normal(size=3)
        p_s, n, k = sphere_projection(p, C, R)
        assert np.linalg.norm(p_s - C) == pytest.approx(R, abs=1e-12)  # m
        assert np.allclose(np.cross(p_s - C, p - C), 0.0, atol=1e-12)  # on the line c→p
        assert k == pytest.approx(R / np.linalg.norm(p - C), rel=1e-12)
        # ṗ* by central differences along p + v t: k (I − n nᵀ) v
        d = (sphere_projection(p + v * h, C, R)[0] - sphere_projection(p - v * h, C, R)[0]) / (
            2 * h
        )
        np.testing.assert_allclose(d, k * (v - (n @ v) * n), rtol=1e-6, atol=1e-8)


def test_inside_or_on_the_sphere_there_is_none():
    assert sphere_projection(C + [0.5, 0, 0], C, R) is None
    assert sphere_projection(C + [R, 0, 0], C, R) is None
    out = np.full(7, 7.0)
    assert not sphere_projection_kernel(C + [0.5, 0, 0], C, R, out)
    assert np.all(out == 7.0)


def test_the_kernel_equals_numpy():
    rng = np.random.default_rng(1)
    out = np.empty(7)
    for _ in range(500):
        p = _point(rng)
        assert sphere_projection_kernel(p, C, R, out)
        p_s, n, k = sphere_projection(p, C, R)
        np.testing.assert_allclose(out, np.r_[p_s, n, k], rtol=1e-12, atol=1e-15)


def test_the_puma_elbow_reach(puma, puma_plant):
    model = puma.model
    o1, R_full = model.shoulder_point, model.full_reach
    far = o1 + np.array([0.0, 0.6, 0.9]) * 1.2 * R_full / np.linalg.norm([0.0, 0.6, 0.9])
    p_s, n, k = model.type1_reach("elbow", far)
    assert np.linalg.norm(p_s - o1) == pytest.approx(R_full, abs=1e-12)
    assert k == pytest.approx(1 / 1.2, rel=1e-12)
    assert model.type1_reach("elbow", o1 + [0.3, 0.0, 0.0]) is None  # within reach
    assert model.type1_reach("wrist", far) is None
    # the compiled tick's reach uses the same sphere
    pc, _ = puma_constants(model, puma_plant, puma_plant.GetFrameByName("link6"), np.zeros(3))
    out = np.empty(7)
    assert elbow_reach(pc, far, out)
    np.testing.assert_allclose(out, np.r_[p_s, n, k], atol=1e-12)


def test_reach_tracked_scales_the_tangential_parts_and_keeps_the_rest():
    n = np.array([0.0, 0.0, 1.0])
    reach = (np.array([0.0, 0.0, 0.8]), n, 0.8)
    p, V, A = np.array([0.0, 0.0, 1.0]), np.arange(6.0), np.arange(6.0) + 10
    p_t, V_t, A_t = reach_tracked(p, V, A, reach, 0.5)
    np.testing.assert_allclose(p_t, [0.0, 0.0, 0.9])  # halfway to p*
    f = 0.5 * (1 - 0.8)  # the tangential parts scaled by 1 − w(1 − r/D)
    np.testing.assert_allclose(V_t, [0, 1, 2, 3 * (1 - f), 4 * (1 - f), 5])
    np.testing.assert_allclose(A_t, [10, 11, 12, 13 * (1 - f), 14 * (1 - f), 15])
    same = reach_tracked(p, V, A, reach, 0.0)
    assert same[1].tolist() == V.tolist() and same[2].tolist() == A.tolist()
    np.testing.assert_allclose(same[0], p)


def test_an_over_reach_stays_on_the_reachable_point_within_a_millimetre():
    # puma_space elbow_overreach sample 0 (exactly at the elbow lock, 10 cm beyond reach
    # at 0.28 m/s and back): 2.28 mm ⟂ error when the desired point itself was tracked.
    case = sweep_case("elbow_overreach", 0, "up")
    m = run_scenario(case.scenario).metrics
    assert m["max_orthogonal_error_m"] <= 1e-3, m["max_orthogonal_error_m"]  # m
    # the error reported is the desired point's: 10 cm along the lost direction
    assert m["max_position_error_m"] > 0.09  # m
    assert m["final_position_error_m"] <= 1e-3  # m
    assert m["max_joint_speed_rad_s"] <= 3.0  # rad/s
    assert m["max_torque_step_ratio"] <= 0.05
